"""rclpy side of fjr_ros/tests/rclpy_wire.rs: checks our wire format against real ROS 2 Jazzy.

Run by the Rust test (inside a loopback-only network namespace) with ROS_DOMAIN_ID set.
Subscribes with rclpy's DEFAULT QoS (reliable, keep-last 10, volatile; transient-local depth 1
for the latched topic) to what the Rust node publishes, prints each first received message as
one JSON line {"topic": ..., "msg": ...} on stdout, with every float64 as its IEEE-754 bit
pattern (an int) so the comparison is exact (NaN, -0.0 included) and `byte` fields as ints.
Meanwhile it publishes a WrenchStamped and a JointState with fixed values for the Rust side.
It also runs with use_sim_time:=true and reports when its clock shows the time published on
/clock (rosgraph_msgs/Clock). Exits 0 when everything arrived and the Rust side said "done",
1 on timeout (listing what is missing on stderr).
"""
import array
import json
import struct
import sys
import time

import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

NS = "/fjr_wire"
EXPECTED_CLOCK_NS = 1234 * 10**9 + 567_000_000
TIMEOUT_S = 60.0


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def to_json(v):
    """A message as plain JSON: fields by name, floats as bit patterns, bytes as ints."""
    if hasattr(v, "get_fields_and_field_types"):
        return {name: to_json(getattr(v, name)) for name in v.get_fields_and_field_types()}
    if isinstance(v, float):
        return {"f64": bits(v)}
    if isinstance(v, (bytes, bytearray)):
        return v[0] if len(v) == 1 else list(v)
    if isinstance(v, (list, tuple, array.array)):
        return [to_json(x) for x in v]
    if hasattr(v, "tolist"):
        return [to_json(x) for x in v.tolist()]
    return v


def emit(obj):
    sys.stdout.write(json.dumps(obj, ensure_ascii=False) + "\n")
    sys.stdout.flush()


def main():
    rclpy.init()
    node = rclpy.create_node(
        "rclpy_probe", parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)]
    )
    got = {}
    rust_done = [False]
    clock_ok = [False]

    def on(topic):
        def cb(msg):
            if topic not in got:
                got[topic] = True
                emit({"topic": topic, "msg": to_json(msg)})
        return cb

    default = QoSProfile(depth=10)  # rclpy's default: reliable, volatile, keep-last 10
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    subs = [
        node.create_subscription(JointState, NS + "/joint_states", on("joint_states"), default),
        node.create_subscription(WrenchStamped, NS + "/wrench", on("wrench"), default),
        node.create_subscription(String, NS + "/mode", on("mode"), latched),
        node.create_subscription(Float64MultiArray, NS + "/terms", on("terms"), default),
        node.create_subscription(DiagnosticArray, "/diagnostics", on("diagnostics"), default),
        node.create_subscription(Clock, "/clock", on("clock"), default),
    ]

    def on_done(msg):
        if msg.data == "done":
            rust_done[0] = True

    subs.append(node.create_subscription(String, NS + "/rust_done", on_done, default))

    wrench_pub = node.create_publisher(WrenchStamped, NS + "/from_rclpy/wrench", default)
    js_pub = node.create_publisher(JointState, NS + "/from_rclpy/joint_states", default)

    w = WrenchStamped()
    w.header.stamp.sec = -7
    w.header.stamp.nanosec = 999_999_999
    w.header.frame_id = "tool0 ✓"
    w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = 1.5, -0.0, float("nan")
    w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = 1.7976931348623157e308, 5e-324, float("-inf")
    js = JointState()
    js.header.stamp.sec = 2_000_000_000
    js.header.stamp.nanosec = 1
    js.header.frame_id = ""
    js.name = ["joint_1", "gelenk_ü", ""]
    js.position = [0.1, -0.2, 0.3]
    js.velocity = []
    js.effort = [1e-300, float("inf"), 42.0]

    def publish():
        wrench_pub.publish(w)
        js_pub.publish(js)

    node.create_timer(0.05, publish)
    start = time.monotonic()
    wanted = ["joint_states", "wrench", "mode", "terms", "diagnostics", "clock"]
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.02)
        if not clock_ok[0] and node.get_clock().now().nanoseconds == EXPECTED_CLOCK_NS:
            clock_ok[0] = True
            emit({"sim_time_ns": EXPECTED_CLOCK_NS})
        if all(t in got for t in wanted) and clock_ok[0] and rust_done[0]:
            emit({"done": True})
            break
        if time.monotonic() - start > TIMEOUT_S:
            missing = [t for t in wanted if t not in got]
            sys.stderr.write(
                f"rclpy_probe timeout: missing {missing}, sim clock followed: {clock_ok[0]}, "
                f"rust done: {rust_done[0]}\n"
            )
            node.destroy_node()
            rclpy.shutdown()
            return 1
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
