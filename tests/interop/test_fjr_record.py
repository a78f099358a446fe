"""`fjr record`: the native Rust recorder writes a Jazzy rosbag2 MCAP bag of the lockstep compliance
scenario, read back with code that shares nothing with fjr (rosbags, mcap, rclpy).

Checked: metadata.yaml (version 9, mcap, counts, QoS, type hashes), the MCAP layout rosbag2 writes
(profile ros2, ros2msg schemas equal to rosbags' Jazzy definitions, cdr channels with
offered_qos_profiles and topic_type_hash, the rosbag2 metadata record), every message deserialises
as its standard Jazzy type, and the bytes: identical to what rclpy received raw from the wire for
the same messages, identical to rosbags' serializer, and to rclpy's own serializer up to the
padding bytes Fast CDR leaves uninitialised.
"""
import os
import signal
import subprocess
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from conftest import BIN_DIR, MODE_CODES, Proc, jazzy_typestore, parse_state

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

TYPES = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/motor_states": "sensor_msgs/msg/JointState",
    "/fjr/wrench": "geometry_msgs/msg/WrenchStamped",
    "/fjr/wrench_cmd": "geometry_msgs/msg/WrenchStamped",
    "/fjr/torque_cmd": "sensor_msgs/msg/JointState",
    "/fjr/controller/mode": "std_msgs/msg/String",
    "/fjr/controller/state": "std_msgs/msg/Float64MultiArray",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/dynamic_joint_states": "control_msgs/msg/DynamicJointState",
}
# rclpy's classes; control_msgs is not installed here (see conftest.CONTROL_MSGS): rosbags checks it.
CLASSES = {
    "sensor_msgs/msg/JointState": JointState,
    "geometry_msgs/msg/WrenchStamped": WrenchStamped,
    "std_msgs/msg/String": String,
    "std_msgs/msg/Float64MultiArray": Float64MultiArray,
    "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray,
    "rosgraph_msgs/msg/Clock": Clock,
}
# Nothing publishes the external wrench command in this scenario.
SILENT = {"/fjr/wrench_cmd"}
STOP_AT = 12.5  # s of sim time: the 12 s compliance scenario, plus a margin


def fjr_binary():
    p = BIN_DIR / "fjr"
    if not p.is_file() or not os.access(p, os.X_OK):
        pytest.fail(f"{p} not found: build it with `cargo build --release --bin fjr` or set FJR_BIN_DIR",
                    pytrace=False)
    return p


def start_recorder(launch, ros_env, tmp_path, *args, name="fjr_record"):
    """`fjr record ...` as a launched process (stopped with SIGTERM at teardown, must exit 0)."""
    p = Proc(name, [str(fjr_binary()), "record", *args], dict(ros_env), tmp_path)
    launch.procs.append(p)
    return p


def read_metadata(bag):
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def printed_counts(stdout):
    """{topic: count} from the recorder's summary lines `  /topic  N  type`."""
    out = {}
    for line in stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].startswith("/") and parts[1].isdigit():
            out[parts[0]] = int(parts[1])
    return out


def pad4(b):
    """CDR bytes followed by zeros up to a multiple of 4, as the DDS wire carries them."""
    b = bytes(b)
    return b + b"\0" * (-len(b) % 4)


def differs_only_in_padding(ours, theirs):
    """Wherever the bytes differ, ours is a zero (padding) byte; theirs may run on by up to 8 bytes.

    Fast CDR's serialize_message leaves alignment padding uninitialised, and for a JointState with
    empty float64 sequences (a torque command) reports 8 bytes past the end of the message
    (leftover buffer; rosbags refuses such bytes as a size mismatch)."""
    return (0 <= len(theirs) - len(ours) <= 8
            and all(a == 0 for a, b in zip(ours, theirs[:len(ours)]) if a != b))


def check_bag_format(bag, typestore):
    """metadata.yaml, MCAP layout and counts; returns (metadata, {topic: [(log_time, raw)]})."""
    meta = read_metadata(bag)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy"
    assert meta["compression_format"] == "" and meta["compression_mode"] == ""
    assert meta["custom_data"] in ({}, None)
    mcap_name = f"{bag.name}_0.mcap"
    assert meta["relative_file_paths"] == [mcap_name]
    assert sorted(p.name for p in bag.iterdir()) == sorted([mcap_name, "metadata.yaml"])
    md = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    counts = {t: m["message_count"] for t, m in md.items()}
    assert meta["message_count"] == sum(counts.values())
    (f,) = meta["files"]
    assert f["path"] == mcap_name and f["message_count"] == meta["message_count"]
    assert f["starting_time"] == meta["starting_time"] and f["duration"] == meta["duration"]
    for t, m in md.items():
        tm = m["topic_metadata"]
        assert tm["serialization_format"] == "cdr", t
        assert tm["type_description_hash"] == typestore.hash_rihs01(tm["type"]), t
        (qos,) = tm["offered_qos_profiles"]
        assert qos["reliability"] == "reliable", (t, qos)
        assert qos["durability"] == ("transient_local" if t.endswith("/fjr/controller/mode") else "volatile"), (t, qos)
        assert qos["history"] == "keep_last" and qos["depth"] >= 1, (t, qos)

    # mcap, independently of rosbags.
    raws = {t: [] for t in md}
    with open(bag / mcap_name, "rb") as fh:
        mr = make_reader(fh)
        assert mr.get_header().profile == "ros2"
        summary = mr.get_summary()
        chans = {c.topic: c for c in summary.channels.values()}
        assert set(chans) == set(md)
        for topic, c in chans.items():
            ty = md[topic]["topic_metadata"]["type"]
            assert c.message_encoding == "cdr", topic
            s = summary.schemas[c.schema_id]
            assert s.name == ty and s.encoding == "ros2msg", (topic, s.name, s.encoding)
            # The schema text is exactly the Jazzy definition rosbags generates (deps and separators).
            assert s.data.decode() == typestore.generate_msgdef(ty, ros_version=2)[0], topic
            assert set(c.metadata) == {"offered_qos_profiles", "topic_type_hash"}, c.metadata
            assert c.metadata["topic_type_hash"] == typestore.hash_rihs01(ty)
            assert yaml.safe_load(c.metadata["offered_qos_profiles"]) == md[topic]["topic_metadata"]["offered_qos_profiles"]
        assert len({s.name for s in summary.schemas.values()}) == len(summary.schemas)  # one schema per type
        for _, channel, message in mr.iter_messages(log_time_order=False):
            assert message.log_time == message.publish_time
            raws[channel.topic].append((message.log_time, message.data))
        (rec,) = [m for m in mr.iter_metadata() if m.name == "rosbag2"]
        assert yaml.safe_load(rec.metadata["serialized_metadata"]) == meta
    assert {t: len(v) for t, v in raws.items()} == counts
    times = [t for v in raws.values() for t, _ in v]
    if times:
        assert meta["starting_time"]["nanoseconds_since_epoch"] == min(times)
        assert meta["duration"]["nanoseconds"] == max(times) - min(times)

    # rosbags' rosbag2 Reader reads the same counts and QoS.
    with Reader(bag) as r:
        assert {c.topic: c.msgcount for c in r.connections} == counts
        assert {c.topic: c.msgtype for c in r.connections} == {t: m["topic_metadata"]["type"] for t, m in md.items()}
    return meta, raws


def test_fjr_record_compliance_scenario_lockstep(launch, ros, ros_env, tmp_path):
    bag = tmp_path / "fjr_bag"
    rec = start_recorder(launch, ros_env, tmp_path, "--output", str(bag), "--duration", "120")
    ros.wait_for(lambda: "fjr record: recording 10 topics" in rec.stdout(), 20, "the recorder to subscribe",
                 procs=[rec])

    # rclpy's own view of the same messages, as serialized bytes off the wire (raw=True).
    wire = {"/joint_states": [], "/fjr/controller/mode": [], "/diagnostics": [], "/clock": []}
    sim = {"t": 0.0}
    collecting = {"on": True}

    def keep(topic):
        def cb(data):
            if collecting["on"]:
                wire[topic].append(bytes(data))
        return cb

    def on_clock(data):
        keep("/clock")(data)
        c = deserialize_message(bytes(data), Clock).clock
        sim["t"] = c.sec + c.nanosec * 1e-9

    best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)  # never slows the plant
    n = ros.node
    n.create_subscription(Clock, "/clock", on_clock, QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
                          raw=True)
    n.create_subscription(JointState, "/joint_states", keep("/joint_states"), best_effort, raw=True)
    n.create_subscription(DiagnosticArray, "/diagnostics", keep("/diagnostics"), QoSProfile(depth=10), raw=True)
    n.create_subscription(String, "/fjr/controller/mode", keep("/fjr/controller/mode"),
                          QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL), raw=True)

    lock = {"clock_mode": "lockstep"}
    plant = launch("plant", params=lock)
    # In lockstep the plant re-sends state 0 until a controller answers: time stands still while the
    # recorder (and rclpy) discover it.
    ros.wait_for(lambda: wire["/joint_states"], 30, "the plant's first state", procs=[rec, plant])
    ros.spin_for(1.0)
    ctrl = launch("controller", params=lock)
    ros.wait_for(lambda: sim["t"] >= STOP_AT, 120, f"{STOP_AT} s of sim time", procs=[rec, plant, ctrl])
    # Stop collecting on the rclpy side while every writer lives, and let the writers repair what
    # the recorder lost before the controller goes (the run goes on meanwhile).
    collecting["on"] = False
    ros.let_writers_repair(procs=[rec, plant, ctrl])
    assert ctrl.stop() == 0
    rec.popen.send_signal(signal.SIGINT)  # Ctrl-C: the recorder closes the bag and exits 0
    assert rec.wait(30) == 0, rec.stderr()
    print(rec.stdout())

    typestore = jazzy_typestore()
    meta, raws = check_bag_format(bag, typestore)
    counts = {t: len(v) for t, v in raws.items()}
    assert set(counts) == set(TYPES)
    assert printed_counts(rec.stdout()) == counts
    assert "could not be read" not in rec.stdout()
    assert all(counts[t] > 0 for t in TYPES if t not in SILENT), counts
    assert all(counts[t] == 0 for t in SILENT), counts

    # rosbags, high level: every message deserialises as its standard Jazzy type.
    msgs = {t: [] for t in TYPES}
    with AnyReader([bag], default_typestore=typestore) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TYPES
        for conn, t, raw in reader.messages():
            msgs[conn.topic].append((t, reader.deserialize(raw, conn.msgtype)))
    assert {t: len(v) for t, v in msgs.items()} == counts

    # Bytes. (1) rosbags' independent serializer reproduces every message exactly (it leaves out
    # the final padding to 4 bytes that the wire and the bag carry).
    for topic, items in raws.items():
        for _, raw in items:
            assert raw[:4] == b"\x00\x01\x00\x00" and len(raw) % 4 == 0, topic
            again = typestore.serialize_cdr(typestore.deserialize_cdr(raw, TYPES[topic]), TYPES[topic])
            assert pad4(again) == raw, topic
    # (2) What rclpy received raw from the wire is in the bag byte for byte.
    for topic, got in wire.items():
        in_bag = {raw for _, raw in raws[topic]}
        assert got, topic
        missing = [g for g in got if g not in in_bag]
        assert not missing, (f"{topic}: {len(missing)} of {len(got)} wire messages not byte-identical in the bag: "
                             f"{[deserialize_message(m, CLASSES[TYPES[topic]]) for m in missing[:3]]}")
    # (3) rclpy decodes every message; its serializer gives the same bytes up to padding.
    identical = {}
    for topic, items in raws.items():
        if TYPES[topic] not in CLASSES:
            continue
        cls = CLASSES[TYPES[topic]]
        same = 0
        for _, raw in items:
            mine = deserialize_message(raw, cls)
            theirs = pad4(serialize_message(mine))
            assert differs_only_in_padding(raw, theirs), (topic, raw.hex(), theirs.hex())
            assert deserialize_message(theirs, cls) == mine, topic
            same += theirs == raw
        identical[topic] = f"{same}/{len(items)}"
    for topic in ("/clock", "/fjr/controller/mode"):  # no padding in these types
        same, total = identical[topic].split("/")
        assert same == total, identical
    print("rclpy serialize_message byte-identical:", identical)

    # Contents: the mode sequence and the sim-time stamps.
    modes = [m.data for _, m in msgs["/fjr/controller/mode"]]
    compact = [x for i, x in enumerate(modes) if i == 0 or modes[i - 1] != x]
    assert compact[0] == "vibration_suppression", compact
    i = compact.index("compliance")
    assert "vibration_suppression" in compact[i:], compact
    js = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in msgs["/joint_states"]]
    assert js == sorted(js), "joint_states stamps go back"
    assert js[0] < 0.01 and max(js) >= 12.0, (js[0], max(js))
    steps = len({round(t * 1000) for t in js})
    assert steps >= 0.99 * (round(max(js) * 1000) + 1), f"{steps} distinct joint_states stamps up to {max(js)} s"
    for _, m in msgs["/joint_states"][:50]:
        assert list(m.name) == ["joint1", "joint2"]
    # dynamic_joint_states carries, per stamp, what joint_states, motor_states and fjr/wrench carry.
    def by_stamp(topic):
        return {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in msgs[topic]}
    link, motor, wrench = by_stamp("/joint_states"), by_stamp("/motor_states"), by_stamp("/fjr/wrench")
    dyn = by_stamp("/dynamic_joint_states")
    common = sorted(dyn.keys() & link.keys() & motor.keys() & wrench.keys())
    # (At ~9x real time a reliable recorder can fall behind the 1 kHz-of-sim-time samples of the
    # largest type; what it did record must agree with the three topics.)
    assert len(common) >= 1000, (len(common), len(link))
    for k in common[::97]:
        d = dyn[k]
        assert list(d.joint_names) == ["joint1", "joint2", "tip_fts_sensor"] and d.header.frame_id == "base_link"
        for j in range(2):
            iv = dict(zip(d.interface_values[j].interface_names, d.interface_values[j].values))
            assert [iv["position"], iv["velocity"], iv["effort"]] == [
                link[k].position[j], link[k].velocity[j], link[k].effort[j]], k
            assert [iv["motor_position"], iv["motor_velocity"], iv["motor_effort"]] == [
                motor[k].position[j], motor[k].velocity[j], motor[k].effort[j]], k
        fts = dict(zip(d.interface_values[2].interface_names, d.interface_values[2].values))
        f = wrench[k].wrench
        assert [fts[n] for n in ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")] == [
            f.force.x, f.force.y, f.force.z, f.torque.x, f.torque.y, f.torque.z], k
    states = sorted((s["stamp"][0], MODE_CODES[int(s["mode"][0])])
                    for s in (parse_state(m) for _, m in msgs["/fjr/controller/state"]))
    to_c = next(t for t, md in states if md == "compliance")
    assert 7.0 <= to_c <= 7.1, f"compliance first seen in a state stamped {to_c:.3f} s"
    bag_times = [t for v in raws.values() for t, _ in v]
    print(f"bag: {sum(counts.values())} messages over {(max(bag_times) - min(bag_times)) * 1e-9:.2f} s wall, "
          f"{steps} joint_states steps, modes {compact}, compliance at {to_c:.3f} s")


def test_fjr_record_empty_bag_and_bad_args(launch, ros_env, tmp_path):
    # Nothing publishes: a valid, empty bag after --duration, all topics listed with 0 messages.
    bag = tmp_path / "empty_bag"
    rec = start_recorder(launch, ros_env, tmp_path, "-o", str(bag), "--duration", "1", "--namespace", "/robot1",
                         "--topics", "joint_states", "/diagnostics", "fjr/controller/mode")
    assert rec.wait(30) == 0, rec.stderr()
    typestore = jazzy_typestore()
    meta, raws = check_bag_format(bag, typestore)
    assert {t: len(v) for t, v in raws.items()} == {"/robot1/joint_states": 0, "/diagnostics": 0,
                                                    "/robot1/fjr/controller/mode": 0}
    assert meta["message_count"] == 0
    with AnyReader([bag], default_typestore=typestore) as reader:
        assert list(reader.messages()) == []

    # Bad arguments exit 2 with a message and create nothing.
    for args in (["-o", str(bag)],  # exists and is not empty
                 ["-o", str(tmp_path / "b1"), "--duration", "0"],
                 ["-o", str(tmp_path / "b2"), "--topics", "no_such_topic"],
                 ["-o", str(tmp_path / "b3"), "--namespace", "/9bad"],
                 ["--duration", "1"]):
        p = subprocess.run([str(fjr_binary()), "record", *args], env=ros_env, capture_output=True, text=True,
                           timeout=20)
        assert p.returncode == 2, (args, p.returncode, p.stderr)
        assert "error" in p.stderr and "panicked" not in p.stderr, p.stderr
    assert not any((tmp_path / b).exists() for b in ("b1", "b2", "b3"))
