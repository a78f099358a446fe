#!/usr/bin/env python3
"""Push the fjr robot's tip with an external force, from ROS 2 (rclpy).

Publishes geometry_msgs/msg/WrenchStamped (frame base_link) on <namespace>/fjr/wrench_cmd at
--rate Hz for --duration seconds, then stops. fjr_plant_node adds the force to its simulated tip
force and holds it until `wrench_cmd_timeout` (0.5 s by default) after the last message.
With |f| > force_region.radius (2 N in config/paper.yaml) fjr_controller_node switches to
compliance, and back to vibration_suppression once the force is gone.

    python3 examples/inject_wrench.py --fx 0 --fy -3 --duration 1.0
    python3 examples/inject_wrench.py --fy -3 --namespace /robot1

Honours ROS_DOMAIN_ID like any ROS 2 program. Waits (up to --wait seconds) for the plant to
subscribe before publishing, so no sample is lost to discovery. Exit 0 when done, 1 when no
subscriber was found.
"""
import argparse
import sys
import time

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import QoSProfile


def topic_name(namespace):
    ns = (namespace or "").strip().rstrip("/")
    if ns and not ns.startswith("/"):
        ns = "/" + ns
    return f"{ns}/fjr/wrench_cmd"


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fx", type=float, default=0.0, help="force along base_link x [N] (default 0)")
    p.add_argument("--fy", type=float, default=-3.0, help="force along base_link y [N] (default -3)")
    p.add_argument("--duration", type=float, default=1.0, help="how long to push [s] (default 1)")
    p.add_argument("--rate", type=float, default=100.0, help="publish rate [Hz] (default 100)")
    p.add_argument("--namespace", default="", help="namespace of the fjr nodes, e.g. /robot1 (default none)")
    p.add_argument("--frame-id", default="base_link", help="header.frame_id ('' or base_link)")
    p.add_argument("--wait", type=float, default=10.0, help="max time to wait for the plant to subscribe [s]")
    a = p.parse_args(argv)
    if a.rate <= 0 or a.duration < 0:
        p.error("--rate must be > 0 and --duration >= 0")
    return a


def main(argv=None):
    a = parse_args(argv)
    rclpy.init()
    try:
        node = rclpy.create_node("fjr_inject_wrench")
        topic = topic_name(a.namespace)
        pub = node.create_publisher(WrenchStamped, topic, QoSProfile(depth=10))
        deadline = time.monotonic() + a.wait
        while pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                print(f"no subscriber on {topic} after {a.wait} s", file=sys.stderr)
                return 1
            rclpy.spin_once(node, timeout_sec=0.05)
        msg = WrenchStamped()
        msg.header.frame_id = a.frame_id
        msg.wrench.force.x = a.fx
        msg.wrench.force.y = a.fy
        period = 1.0 / a.rate
        start = time.monotonic()
        n = 0
        print(f"pushing ({a.fx}, {a.fy}) N on {topic} for {a.duration} s at {a.rate} Hz", flush=True)
        while True:
            now = time.monotonic()
            if now - start >= a.duration and n > 0:
                break
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)
            n += 1
            next_t = start + n * period
            time.sleep(max(0.0, next_t - time.monotonic()))
        print(f"published {n} wrench commands; stopped", flush=True)
        node.destroy_node()
        return 0
    finally:
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
