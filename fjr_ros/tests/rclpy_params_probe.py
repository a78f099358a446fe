"""rclpy side of the parameter test in fjr_ros/tests/rclpy_params.rs.

Talks to the Rust node /fjr_params/param_node through the standard parameter services, as
`ros2 param` does, and prints one JSON object with what each call returned.
"""
import json
import sys
import time

import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

TARGET = "/fjr_params/param_node"


def call(node, future, timeout=10.0):
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise RuntimeError("service call timed out")
    return future.result()


def main():
    rclpy.init()
    node = rclpy.create_node("params_probe")
    client = AsyncParameterClient(node, TARGET)
    if not client.wait_for_services(timeout_sec=20.0):
        sys.stderr.write("parameter services of %s not found\n" % TARGET)
        return 1
    time.sleep(0.3)  # first request right after matching can be lost (see ros2-client-facts.md)
    out = {}

    def set_one(key, param):
        r = call(node, client.set_parameters([param])).results[0]
        out[key] = {"successful": r.successful, "reason": r.reason}

    set_one("set_ok", Parameter("gain", Parameter.Type.DOUBLE, 2.5))
    set_one("set_bad_value", Parameter("gain", Parameter.Type.DOUBLE, -1.0))
    set_one("set_wrong_type", Parameter("gain", Parameter.Type.INTEGER, 10))
    set_one("set_undeclared", Parameter("nope", Parameter.Type.DOUBLE, 1.0))
    set_one("set_read_only", Parameter("robot.joints", Parameter.Type.INTEGER, 3))
    got = call(node, client.get_parameters(["gain", "robot.joints", "mode"])).values
    out["get"] = [
        {"type": v.type, "double": v.double_value, "integer": v.integer_value, "string": v.string_value}
        for v in got
    ]
    names = call(node, client.list_parameters([], 0)).result.names
    out["list"] = sorted(names)
    d = call(node, client.describe_parameters(["gain"])).descriptors[0]
    out["describe_gain"] = {"description": d.description, "read_only": d.read_only, "type": d.type}
    print(json.dumps(out))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
