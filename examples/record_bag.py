#!/usr/bin/env python3
"""Record the fjr topics into a rosbag2 MCAP bag (Jazzy format), from rclpy alone.

Subscribes like `ros2 bag record` does: for each topic it waits until a publisher of the topic's
standard type is in the ROS graph, then subscribes with QoS adapted to the publishers it found
(reliable only if every publisher is reliable, transient-local only if every publisher is
transient-local, so the latched fjr/controller/mode topic is recorded from its last value), and
takes the messages as raw CDR bytes (`raw=True`), written unchanged into the bag with the receive
time on the node's clock. The bag is a folder with one .mcap file and metadata.yaml (rosbag2
bagfile version 9, storage mcap), written with `rosbags`; `ros2 bag info/play` read it.

    python3 examples/record_bag.py fjr_bag --duration 12.5 --use-sim-time
    python3 examples/record_bag.py fjr_bag --duration 5 --namespace /robot1

--duration runs on the node's clock: wall time, or /clock time with --use-sim-time (then a
lockstep simulation records exactly its first seconds, however fast it runs).
Prints one JSON line per event on stdout: {"subscribed": topic, "qos": {...}} and {"matched": topic}
per topic, {"ready": true} once every --require'd topic is subscribed and matched, {"done": {...counts}}.
Exit 0 when done, 1 on --timeout (wall) before the duration elapsed (the bag is still closed).
"""
import argparse
import json
import sys
import time
from pathlib import Path

import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

# The fjr interface: topic (relative to the nodes' namespace unless absolute) -> message class.
FJR_TOPICS = {
    "joint_states": JointState,
    "motor_states": JointState,
    "fjr/wrench": WrenchStamped,
    "fjr/wrench_cmd": WrenchStamped,
    "fjr/torque_cmd": JointState,
    "fjr/controller/mode": String,
    "fjr/controller/state": Float64MultiArray,
    "/diagnostics": DiagnosticArray,
    "/clock": Clock,
}
DEFAULT_REQUIRED = ["joint_states", "motor_states", "fjr/wrench", "fjr/torque_cmd", "fjr/controller/mode",
                    "fjr/controller/state", "/diagnostics"]


def type_name(cls):
    """'sensor_msgs/msg/JointState' for the rclpy message class."""
    pkg = cls.__module__.split(".")[0]
    return f"{pkg}/msg/{cls.__name__}"


def resolve(ns, name):
    if name.startswith("/"):
        return name
    ns = "/" + ns.strip("/") if ns.strip("/") else ""
    return f"{ns}/{name}"


def adapt_request_to_offers(offers, depth):
    """rosbag2's rule: reliable / transient-local only when every publisher offers it."""
    reliable = all(o.qos_profile.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = all(o.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _qtime(d):
    sec, nsec = divmod(int(d.nanoseconds), 10**9)
    return QosTime(sec, nsec)


def to_bag_qos(p):
    """An rclpy QoSProfile as the rosbags Qos stored in metadata.yaml (offered_qos_profiles)."""
    return Qos(
        history=QosHistory(int(p.history)), depth=int(p.depth),
        reliability=QosReliability(int(p.reliability)), durability=QosDurability(int(p.durability)),
        deadline=_qtime(p.deadline), lifespan=_qtime(p.lifespan), liveliness=QosLiveliness(int(p.liveliness)),
        liveliness_lease_duration=_qtime(p.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(p.avoid_ros_namespace_conventions))


def qos_json(p):
    return {"reliability": p.reliability.name.lower(), "durability": p.durability.name.lower(), "depth": p.depth}


def emit(obj):
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("output", type=Path, help="bag folder to create (must not exist)")
    p.add_argument("--duration", type=float, required=True, help="how long to record, on the node's clock [s]")
    p.add_argument("--use-sim-time", action="store_true", help="the node's clock follows /clock")
    p.add_argument("--namespace", default="/", help="namespace of the fjr nodes (default /)")
    p.add_argument("--topics", nargs="+", default=list(FJR_TOPICS), choices=list(FJR_TOPICS),
                   help="fjr topics to record (default: all)")
    p.add_argument("--require", nargs="*", default=None,
                   help="topics that must be subscribed before recording time starts (default: the node outputs)")
    p.add_argument("--depth", type=int, default=10, help="subscription history depth (default 10, as rosbag2)")
    p.add_argument("--timeout", type=float, default=120.0, help="give up after this much wall time [s]")
    return p.parse_args(argv)


def main(argv=None):
    a = parse_args(argv)
    required = [t for t in (a.require if a.require is not None else DEFAULT_REQUIRED) if t in a.topics]
    rclpy.init()
    overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if a.use_sim_time else []
    node = rclpy.create_node("fjr_record_bag", parameter_overrides=overrides)
    clock = node.get_clock()
    typestore = get_typestore(Stores.ROS2_JAZZY)
    writer = Writer(a.output, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    subs, counts, matched = {}, {}, set()
    recorded_clock = [0]
    wall_start = time.monotonic()
    ready_at = None
    rc = 0
    try:
        while True:
            rclpy.spin_once(node, timeout_sec=0.005)
            for rel in a.topics:
                if rel in subs:
                    continue
                cls = FJR_TOPICS[rel]
                topic = resolve(a.namespace, rel)
                offers = [o for o in node.get_publishers_info_by_topic(topic) if o.topic_type == type_name(cls)]
                if not offers:
                    continue
                qos = adapt_request_to_offers(offers, a.depth)
                conn = writer.add_connection(topic, type_name(cls), typestore=typestore, serialization_format="cdr",
                                             offered_qos_profiles=[to_bag_qos(o.qos_profile) for o in offers])
                counts[topic] = 0

                def on_msg(data, conn=conn, topic=topic):
                    writer.write(conn, clock.now().nanoseconds, bytes(data))
                    counts[topic] += 1
                    if topic == "/clock":
                        c = typestore.deserialize_cdr(bytes(data), "rosgraph_msgs/msg/Clock").clock
                        recorded_clock[0] = c.sec * 10**9 + c.nanosec

                subs[rel] = node.create_subscription(cls, topic, on_msg, qos, raw=True)
                emit({"subscribed": topic, "type": type_name(cls), "qos": qos_json(qos), "publishers": len(offers)})
            for rel, s in subs.items():
                if rel not in matched and s.get_publisher_count() > 0:
                    matched.add(rel)
                    emit({"matched": resolve(a.namespace, rel)})
            # On sim time the duration runs on the /clock this recorder has written, in order with the
            # other topics (its node's clock jumps to the newest /clock while a backlog of other
            # samples still waits in its queues).
            now = recorded_clock[0] if a.use_sim_time and "/clock" in counts else clock.now().nanoseconds
            if ready_at is None and all(r in subs and subs[r].get_publisher_count() > 0 for r in required):
                ready_at = now
                emit({"ready": True, "clock_ns": ready_at})
            if ready_at is not None and now - ready_at >= a.duration * 1e9:
                break
            if time.monotonic() - wall_start > a.timeout:
                missing = [r for r in required if r not in subs]
                sys.stderr.write(f"record_bag: timeout after {a.timeout} s (not subscribed: {missing})\n")
                rc = 1
                break
    finally:
        for s in subs.values():
            node.destroy_subscription(s)
        writer.close()
        node.destroy_node()
        rclpy.shutdown()
    emit({"done": counts})
    return rc


if __name__ == "__main__":
    sys.exit(main())
