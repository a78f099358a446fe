"""A user's listener on fjr's topics, for the endurance tests (tests/interop/test_endurance.py).

An rclpy process (Fast DDS) that subscribes to the topics named on its command line with rclpy's
default QoS (reliable, volatile, keep-last 10; the mode topic transient-local), as `ros2 topic echo`
does, and prints JSON lines on stdout, flushed, for the test to read live:

  {"k": "ready"}
  {"k": "second", "at": wall s, "counts": {topic: n}, "nonfinite": {topic: n},
   "q": [q1, q2] or null, "q_stamp": ns}                   once a second: samples received so far
                                                             per topic, and the last joint_states q
  {"k": "diag", "name": ..., "level": 0..3, "msg": ..., "stamp": ns, "v": {key: value}}
                                                             every /diagnostics status
  {"k": "mode", "mode": ..., "at": wall s}                   every fjr/controller/mode sample

Usage: listen.py TOPIC...   (absolute names; the types are fjr's)

Not `dynamic_joint_states`: its type, control_msgs/DynamicJointState, has no rclpy wheel here (the
endurance test records it with `fjr record` instead).
"""
import math
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from jsonlines import emit, emit_diagnostics, ns, spin

DEFAULT = QoSProfile(depth=10)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def joint_values(m):
    return [*m.position, *m.velocity, *m.effort]


def wrench_values(m):
    f, t = m.wrench.force, m.wrench.torque
    return [f.x, f.y, f.z, t.x, t.y, t.z]


# topic -> (type, QoS, the numbers a sample carries or None)
TOPICS = {
    "/joint_states": (JointState, DEFAULT, joint_values),
    "/motor_states": (JointState, DEFAULT, joint_values),
    "/fjr/wrench": (WrenchStamped, DEFAULT, wrench_values),
    "/fjr/torque_cmd": (JointState, DEFAULT, joint_values),
    "/fjr/controller/state": (Float64MultiArray, DEFAULT, lambda m: list(m.data)),
    "/fjr/controller/mode": (String, LATCHED, None),
    "/diagnostics": (DiagnosticArray, DEFAULT, None),
    "/clock": (Clock, DEFAULT, None),
}


def main(topics):
    rclpy.init()
    node = rclpy.create_node("fjr_endurance_listener")
    counts = {t: 0 for t in topics}
    nonfinite = {t: 0 for t in topics}
    last_q = [None, 0]

    def on(topic, values):
        def cb(m):
            counts[topic] += 1
            if values is not None and not all(math.isfinite(x) for x in values(m)):
                nonfinite[topic] += 1
            if topic == "/joint_states":
                last_q[0], last_q[1] = list(m.position), ns(m.header.stamp)
            elif topic == "/diagnostics":
                emit_diagnostics(m)
            elif topic == "/fjr/controller/mode":
                emit({"k": "mode", "mode": m.data, "at": time.time()})
        return cb

    for t in topics:
        ty, qos, values = TOPICS[t]
        node.create_subscription(ty, t, on(t, values), qos)
    node.create_timer(1.0, lambda: emit({"k": "second", "at": time.time(), "counts": counts,
                                          "nonfinite": nonfinite, "q": last_q[0], "q_stamp": last_q[1]}))
    spin(node)


if __name__ == "__main__":
    unknown = [t for t in sys.argv[1:] if t not in TOPICS]
    if unknown or len(sys.argv) < 2:
        sys.exit(f"usage: listen.py TOPIC... (of {sorted(TOPICS)}); unknown: {unknown}")
    main(sys.argv[1:])
