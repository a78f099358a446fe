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
  {"k": "resubscribed", "topic": ..., "at": wall s, "n": attempt, "had": samples or status names}
                                                             a topic silent while the others flow,
                                                             subscribed anew (see below)

Usage: listen.py [--diag-sources N] TOPIC...   (absolute names; the types are fjr's)

A subscription that has received nothing RESUBSCRIBE_AFTER s after the first sample on any other
topic (for /diagnostics: statuses from fewer than N distinct names, default 1) is destroyed and
created again, at most RESUBSCRIBE_TRIES times, and the line above says so. A Fast DDS reader
created before the fjr nodes sometimes never gets the samples of one of their writers while every
other topic flows (README, Known limits: about one start in thirty on a loaded machine here); a new
reader is announced anew and matches. The test reports each one: it is a discovery fault, not one
of the endurance run's figures.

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


RESUBSCRIBE_AFTER = 5.0
RESUBSCRIBE_TRIES = 3


def main(topics, diag_sources):
    rclpy.init()
    node = rclpy.create_node("fjr_endurance_listener")
    counts = {t: 0 for t in topics}
    nonfinite = {t: 0 for t in topics}
    last_q = [None, 0]
    diag_names = set()
    first_sample = [None]  # wall time of the first sample on any topic
    subs, tries = {}, {t: 0 for t in topics}

    def on(topic, values):
        def cb(m):
            counts[topic] += 1
            if first_sample[0] is None:
                first_sample[0] = time.monotonic()
            if values is not None and not all(math.isfinite(x) for x in values(m)):
                nonfinite[topic] += 1
            if topic == "/joint_states":
                last_q[0], last_q[1] = list(m.position), ns(m.header.stamp)
            elif topic == "/diagnostics":
                diag_names.update(st.name for st in m.status)
                emit_diagnostics(m)
            elif topic == "/fjr/controller/mode":
                emit({"k": "mode", "mode": m.data, "at": time.time()})
        return cb

    def subscribe(t):
        ty, qos, values = TOPICS[t]
        subs[t] = node.create_subscription(ty, t, on(t, values), qos)

    def silent(t):
        return len(diag_names) < diag_sources if t == "/diagnostics" else counts[t] == 0

    def every_second():
        emit({"k": "second", "at": time.time(), "counts": counts, "nonfinite": nonfinite, "q": last_q[0],
              "q_stamp": last_q[1]})
        if first_sample[0] is None or time.monotonic() - first_sample[0] < RESUBSCRIBE_AFTER * (1 + max(tries.values())):
            return
        for t in topics:
            if silent(t) and tries[t] < RESUBSCRIBE_TRIES:
                tries[t] += 1
                node.destroy_subscription(subs[t])
                subscribe(t)
                emit({"k": "resubscribed", "topic": t, "at": time.time(), "n": tries[t],
                      "had": sorted(diag_names) if t == "/diagnostics" else counts[t]})

    for t in topics:
        subscribe(t)
    node.create_timer(1.0, every_second)
    spin(node)


if __name__ == "__main__":
    args, sources = sys.argv[1:], 1
    if args[:1] == ["--diag-sources"] and len(args) >= 2 and args[1].isdigit():
        sources, args = int(args[1]), args[2:]
    unknown = [t for t in args if t not in TOPICS]
    if unknown or not args:
        sys.exit(f"usage: listen.py [--diag-sources N] TOPIC... (of {sorted(TOPICS)}); unknown: {unknown}")
    main(args, sources)
