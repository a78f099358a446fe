"""rclpy side of the parameter test in fjr_ros/tests/rclpy_params.rs.

Talks to the Rust node /fjr_params/param_node through the standard parameter services, as
`ros2 param` does, listens to /parameter_events, and prints one JSON object with what each call
returned and which events arrived.
"""
import json
import sys
import time

import rclpy
from rcl_interfaces.msg import ParameterEvent
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy

TARGET = "/fjr_params/param_node"
D, I, S = Parameter.Type.DOUBLE, Parameter.Type.INTEGER, Parameter.Type.STRING


def call(node, future, timeout=10.0):
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise RuntimeError("service call timed out")
    return future.result()


def main():
    rclpy.init()
    node = rclpy.create_node("params_probe")
    events = []
    node.create_subscription(
        ParameterEvent, "/parameter_events",
        lambda e: events.append(e) if e.node == TARGET else None,
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    client = AsyncParameterClient(node, TARGET)
    if not client.wait_for_services(timeout_sec=20.0):
        sys.stderr.write("parameter services of %s not found\n" % TARGET)
        return 1
    time.sleep(0.3)  # first request right after matching can be lost (see ros2-client-facts.md)
    out = {}

    def result(r):
        return {"successful": r.successful, "reason": r.reason}

    def set_one(key, param):
        out[key] = result(call(node, client.set_parameters([param])).results[0])

    set_one("set_ok", Parameter("gain", D, 2.5))
    set_one("set_bad_value", Parameter("gain", D, -1.0))
    set_one("set_wrong_type", Parameter("gain", S, "high"))
    set_one("set_undeclared", Parameter("nope", D, 1.0))
    set_one("set_read_only", Parameter("robot.joints", I, 3))
    set_one("set_read_only_unchanged", Parameter("robot.joints", I, 2))
    out["set_mixed"] = [result(r) for r in call(node, client.set_parameters(
        [Parameter("gain", D, 4.0), Parameter("mode", S, "bogus")])).results]
    out["set_atomically_mixed"] = result(call(node, client.set_parameters_atomically(
        [Parameter("gain", D, 4.0), Parameter("robot.joints", I, 5)])).result)
    out["set_atomically_ok"] = result(call(node, client.set_parameters_atomically(
        [Parameter("gain", D, 3.0), Parameter("mode", S, "unified")])).result)
    got = call(node, client.get_parameters(["gain", "robot.joints", "mode", "nope"])).values
    out["get"] = [
        {"type": v.type, "double": v.double_value, "integer": v.integer_value, "string": v.string_value}
        for v in got
    ]
    out["list"] = sorted(call(node, client.list_parameters([], 0)).result.names)
    ds = call(node, client.describe_parameters(["gain", "robot.joints"])).descriptors
    out["describe"] = [
        {"name": d.name, "type": d.type, "description": d.description, "read_only": d.read_only,
         "additional_constraints": d.additional_constraints,
         "floating_point_range": [[r.from_value, r.to_value] for r in d.floating_point_range],
         "integer_range": [[r.from_value, r.to_value, r.step] for r in d.integer_range]}
        for d in ds
    ]
    # The two accepted requests were answered after their events were published; wait for both
    # events (reliable, in order) before reporting.
    deadline = time.monotonic() + 10.0
    while sum(1 for e in events if e.changed_parameters) < 2 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    out["events"] = [
        [(p.name, Parameter.from_parameter_msg(p).value) for p in e.changed_parameters]
        for e in events if e.changed_parameters
    ]
    print(json.dumps(out))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
