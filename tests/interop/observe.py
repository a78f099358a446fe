"""A bystander on the plant's host, for the two-host fault tests (tests/interop/test_two_hosts.py).

Runs as its own process inside the plant's network namespace (an rclpy node on Fast DDS, as a user's
script would be) and prints one JSON object per line on stdout, flushed, for the test to read live:

  {"k": "diag", "name": ..., "level": 0..3, "msg": ..., "stamp": ns, "v": {key: value}}
                                                                             every /diagnostics status
  {"k": "q", "stamp": ns, "q": [q1, q2]}                                     every /joint_states sample
  {"k": "tau", "stamp": ns, "tau": [t1, t2], "at": monotonic s}              every fjr/torque_cmd sample
  {"k": "applied", "stamp": ns, "tau": [t1, t2]}                            every motor_states sample (the
                                                                             torque the plant applied)
  {"k": "mode", "mode": ..., "at": monotonic s}                              every fjr/controller/mode

It reads what any user's script on the robot's host reads, with rclpy's default QoS (reliable,
keep-last) and a deep history so a slow moment loses nothing.
"""
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from jsonlines import emit, emit_diagnostics, ns, spin

DEEP = QoSProfile(depth=1000)
LATCHED = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def main():
    rclpy.init()
    node = rclpy.create_node("fjr_fault_observer")

    node.create_subscription(DiagnosticArray, "/diagnostics", emit_diagnostics, DEEP)
    node.create_subscription(
        JointState, "/joint_states",
        lambda m: emit({"k": "q", "stamp": ns(m.header.stamp), "q": list(m.position)}), DEEP)
    node.create_subscription(
        JointState, "/motor_states",
        lambda m: emit({"k": "applied", "stamp": ns(m.header.stamp), "tau": list(m.effort)}), DEEP)
    node.create_subscription(
        JointState, "/fjr/torque_cmd",
        lambda m: emit({"k": "tau", "stamp": ns(m.header.stamp), "tau": list(m.effort), "at": time.monotonic()}),
        DEEP)
    node.create_subscription(
        String, "/fjr/controller/mode", lambda m: emit({"k": "mode", "mode": m.data, "at": time.monotonic()}),
        LATCHED)
    spin(node)


if __name__ == "__main__":
    main()
