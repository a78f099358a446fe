"""Record: examples/record_bag.py records the lockstep compliance scenario into a Jazzy MCAP bag,
read back with rosbags and, independently, with mcap."""
import json
import math
from pathlib import Path

import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from conftest import EXAMPLES, MODE_CODES

TYPES = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/motor_states": "sensor_msgs/msg/JointState",
    "/fjr/wrench": "geometry_msgs/msg/WrenchStamped",
    "/fjr/torque_cmd": "sensor_msgs/msg/JointState",
    "/fjr/controller/mode": "std_msgs/msg/String",
    "/fjr/controller/state": "std_msgs/msg/Float64MultiArray",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/clock": "rosgraph_msgs/msg/Clock",
}


def events(proc):
    return [json.loads(l) for l in proc.stdout().splitlines() if l.startswith("{")]


def stamp(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def state_fields(msg):
    out, off = {}, msg.layout.data_offset
    for d in msg.layout.dim:
        out[d.label] = list(msg.data[off:off + d.size])
        off += d.size
    return out


def test_record_compliance_scenario_lockstep(launch, ros, tmp_path):
    bag = tmp_path / "fjr_bag"
    # A reader history deeper than the run: this recorder is Python, much slower than rosbag2's, and
    # the lockstep pair (about 9x real time) runs ahead of it; with keep-last 10 (rosbag2's default)
    # it would drop states, with this it falls behind and catches up (record_bag.py then times its
    # duration on the /clock it records, in order with the rest, not on its node's clock).
    rec = launch.script("record_bag", EXAMPLES / "record_bag.py", str(bag), "--duration", "12.5",
                        "--use-sim-time", "--timeout", "90", "--depth", "20000")
    lock = {"clock_mode": "lockstep"}
    plant = launch("plant", params=lock)
    plant_topics = {"/joint_states", "/motor_states", "/fjr/wrench", "/clock", "/diagnostics"}
    ros.wait_for(lambda: plant_topics <= {e.get("matched") for e in events(rec)}, 30,
                 "the recorder to match the plant's topics", procs=[rec, plant])
    ctrl = launch("controller", params=lock)
    ros.wait_for(lambda: any("done" in e for e in events(rec)), 90, "the recorder to finish", procs=[plant, ctrl])
    assert rec.wait(10) == 0, rec.stderr()
    ev = events(rec)
    print("recorder:", ev[-1])
    qos = {e["subscribed"]: e["qos"] for e in ev if "subscribed" in e}
    assert qos["/fjr/controller/mode"]["durability"] == "transient_local"
    assert all(q["reliability"] == "reliable" for q in qos.values()), qos
    assert all(q["durability"] == "volatile" for t, q in qos.items() if t != "/fjr/controller/mode"), qos

    # metadata.yaml: rosbag2 version 9, mcap, the QoS the publishers offered.
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    md_topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]}
    assert {t: m["type"] for t, m in md_topics.items()} == TYPES
    for t, m in md_topics.items():
        assert m["serialization_format"] == "cdr"
        offered = m["offered_qos_profiles"]
        if isinstance(offered, str):
            offered = yaml.safe_load(offered)
        assert offered, t
        want_durability = 1 if t == "/fjr/controller/mode" else 2  # transient_local / volatile (rmw enum)
        for o in offered:
            d = o["durability"]
            assert d == want_durability or str(d).lower() in ({"transient_local"} if want_durability == 1 else {"volatile"}), (t, o)

    # rosbags, high level: every message deserialises as its standard type.
    typestore = get_typestore(Stores.ROS2_JAZZY)
    msgs = {t: [] for t in TYPES}  # topic -> [(bag time, msg)]
    with AnyReader([bag], default_typestore=typestore) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TYPES
        for conn, t, raw in reader.messages():
            msgs[conn.topic].append((t, reader.deserialize(raw, conn.msgtype)))
    assert all(msgs[t] for t in TYPES), {t: len(v) for t, v in msgs.items()}

    # rosbags rosbag2 Reader + Jazzy deserialize_cdr, counted against the high-level pass.
    n2 = {}
    with Reader(bag) as r2:
        for conn, _, raw in r2.messages():
            typestore.deserialize_cdr(raw, conn.msgtype)
            n2[conn.topic] = n2.get(conn.topic, 0) + 1
    assert n2 == {t: len(v) for t, v in msgs.items()}

    # mcap, independently: schemas as ros2msg text, cdr messages, same counts, decodable.
    mcaps = list(bag.glob("*.mcap"))
    assert len(mcaps) == 1
    n3 = {}
    with open(mcaps[0], "rb") as f:
        mr = make_reader(f)
        summary = mr.get_summary()
        chans = {c.topic: c for c in summary.channels.values()}
        assert set(chans) == set(TYPES)
        for topic, c in chans.items():
            assert c.message_encoding == "cdr", topic
            s = summary.schemas[c.schema_id]
            assert s.encoding == "ros2msg" and s.name == TYPES[topic], (topic, s.encoding, s.name)
            assert s.data, topic
        for schema, channel, message in mr.iter_messages():
            typestore.deserialize_cdr(message.data, schema.name)
            n3[channel.topic] = n3.get(channel.topic, 0) + 1
    assert n3 == n2

    # Contents: joint names, mode sequence, and the sim-time stamps of the mode changes.
    for _, m in msgs["/joint_states"][:100]:
        assert list(m.name) == ["joint1", "joint2"]
    modes = [m.data for _, m in msgs["/fjr/controller/mode"]]
    compact = [x for i, x in enumerate(modes) if i == 0 or modes[i - 1] != x]
    assert compact[0] == "vibration_suppression", compact
    i = compact.index("compliance")
    assert "vibration_suppression" in compact[i:], compact

    states = [state_fields(m) for _, m in msgs["/fjr/controller/state"]]
    seq = [(f["stamp"][0], MODE_CODES[int(f["mode"][0])]) for f in states]
    seq.sort()
    # The lockstep pair runs at about 9x real time, faster than this Python recorder can take the
    # 1 kHz-of-sim-time controller states (it drops some on the way: they are not in its bag); so
    # the states' modes are checked as far as recorded: never compliant before the push (7.0 s),
    # compliant only while it lasts (ω fully back soon after 8.5 s), the stamps sim time.
    assert len(seq) >= 1000, f"only {len(seq)} controller states recorded"
    assert seq[0][0] >= 0.0, seq[0]
    compliant = [t for t, md in seq if md == "compliance"]
    assert all(7.0 <= t <= 8.7 for t in compliant), (compliant[:3], compliant[-3:])
    assert all(md == "vibration_suppression" for t, md in seq if t < 7.0 or t > 8.7), "wrong mode outside the push"
    to_c = compliant[0] if compliant else 7.03
    js_stamps = [stamp(m.header) for _, m in msgs["/joint_states"]]
    # Sim-time stamps in order; how far this Python recorder got depends on how far it fell behind.
    assert max(js_stamps) >= 2.0 and js_stamps == sorted(js_stamps)
    # (The bag times are this recorder's receive times on its node's clock, which follows the
    # newest /clock: with the pair ahead of the recorder they run ahead of the stamps.)
    print("controller states recorded:", len(seq), "compliant from", to_c, "modes", compact)
