"""fjr on rmw_zenoh, against an implementation fjr did not write: zenoh-ros2-sdk (ROBOTIS, pure
Python on eclipse-zenoh), which speaks rmw_zenoh's protocol (key expressions with REP-2016 type
hashes, liveliness tokens, attachments).

The nodes run as a Jazzy user on rmw_zenoh runs them: `RMW_IMPLEMENTATION=rmw_zenoh_cpp`, the
default session configuration, and a router on rmw_zenoh's default port (scripts/zenoh-router,
the eclipse-zenoh wheel in router mode), one for the session; each test has its own domain. The
SDK reads the `.msg` files the Jazzy message wheels ship (its default would clone them from git).
"""
import csv
import math
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import BIN_DIR, PAPER, PYTHON, Q_D, REGULATION, REPO, poll_until

ZENOH = {"RMW_IMPLEMENTATION": "rmw_zenoh_cpp"}
# Jazzy's REP-2016 type hashes (share/<pkg>/msg/<Type>.json of the message packages).
JOINT_STATE = "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
STRING = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"


@pytest.fixture(scope="session")
def zenoh_router():
    p = subprocess.Popen([PYTHON, str(REPO / "scripts" / "zenoh-router"), "--until-stdin-closes"],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()
    if not line.startswith("ready"):
        p.kill()
        pytest.fail(f"the Zenoh router did not start: {line}{p.stderr.read()}", pytrace=False)
    yield line.split()[1]
    p.stdin.close()
    p.wait(10)


@pytest.fixture
def sdk(zenoh_router, domain_id):
    """zenoh_ros2_sdk on the Jazzy wheels' message definitions, in this test's domain: its
    subscribers and publishers, closed at the end."""
    from zenoh_ros2_sdk import message_registry
    message_registry.get_registry(str(Path(sys.prefix) / "share"))
    import zenoh_ros2_sdk

    class Sdk:
        mod = zenoh_ros2_sdk
        ends = []

        def sub(self, topic, msg_type, cb, **kw):
            s = zenoh_ros2_sdk.ROS2Subscriber(topic=topic, msg_type=msg_type, callback=cb, domain_id=domain_id, **kw)
            self.ends.append(s)
            return s

        def pub(self, topic, msg_type, **kw):
            p = zenoh_ros2_sdk.ROS2Publisher(topic=topic, msg_type=msg_type, domain_id=domain_id, **kw)
            self.ends.append(p)
            return p

        def cls(self, msg_type):
            return zenoh_ros2_sdk.get_message_class(msg_type)

    s = Sdk()
    yield s
    for e in reversed(s.ends):
        e.close()


class Seen:
    """What the SDK's subscribers received, shared with their callback threads."""

    def __init__(self):
        self.lock = threading.Lock()
        self.modes = []  # mode strings, in order
        self.q = []  # (stamp ns, q1, q2, mode count at reception)

    def mode(self, m):
        with self.lock:
            self.modes.append(m.data)

    def joint(self, m):
        with self.lock:
            self.q.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, float(m.position[0]),
                           float(m.position[1]), len(self.modes)))


def wait_for(cond, timeout, what, procs):
    """conftest's poll_until with nothing to poll: the SDK's callback threads fill what `cond` reads."""
    poll_until(lambda: None, cond, timeout, what, procs)


LOCKSTEP_T = 9.0  # through the paper's push (7-8.5 s) and back to vibration suppression


def test_sdk_subscriber_follows_the_paper_scenario_in_lockstep(launch, sdk, tmp_path):
    """Plant and controller as two processes over Zenoh, in lockstep: every /joint_states sample
    the SDK's subscriber received equals the offline run's (`fjr sim`) at the same period, bit for
    bit, and /fjr/controller/mode went to compliance and back."""
    seen = Seen()
    sdk.sub("/fjr/controller/mode", "std_msgs/msg/String", seen.mode)
    sdk.sub("/joint_states", "sensor_msgs/msg/JointState", seen.joint)
    lockstep = {"clock_mode": "lockstep"}
    plant = launch("plant", params=lockstep, env=ZENOH)
    ctrl = launch("controller", params=lockstep, env=ZENOH)
    wait_for(lambda: seen.q and seen.q[-1][0] >= LOCKSTEP_T * 1e9, 120, f"lockstep to {LOCKSTEP_T} s",
             [plant, ctrl])
    csv_path = tmp_path / "offline.csv"
    r = subprocess.run([str(BIN_DIR / "fjr"), "sim", "--params-file", str(PAPER), "--duration", str(LOCKSTEP_T),
                        "--csv", str(csv_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with open(csv_path) as f:
        offline = [(float(row["q1"]), float(row["q2"])) for row in csv.DictReader(f)]
    with seen.lock:
        got = {round(stamp * 1e-6): (a, b) for stamp, a, b, _ in seen.q}
        modes = [m for m in seen.modes if m != "transition"]
    compared = [k for k in got if k < len(offline)]
    worst = max(max(abs(got[k][0] - offline[k][0]), abs(got[k][1] - offline[k][1])) for k in compared)
    print(f"zenoh lockstep: {len(compared)} periods compared, worst |Δq| {worst:.1e} rad, modes {modes}")
    assert len(compared) >= 0.9 * LOCKSTEP_T * 1000, len(compared)
    assert worst == 0.0, f"{worst:e}"
    assert modes[:3] == ["vibration_suppression", "compliance", "vibration_suppression"], seen.modes


def test_sdk_publisher_pushes_the_arm_into_compliance_and_back(launch, sdk):
    """An SDK publisher of geometry_msgs/WrenchStamped on fjr/wrench_cmd (1 s of 3 N at 100 Hz)
    sends the settled arm's controller to compliance, and it comes back."""
    files = (PAPER, REGULATION)
    seen = Seen()
    sdk.sub("/fjr/controller/mode", "std_msgs/msg/String", seen.mode)
    sdk.sub("/joint_states", "sensor_msgs/msg/JointState", seen.joint)
    plant = launch("plant", params_files=files, env=ZENOH)
    ctrl = launch("controller", params_files=files, env=ZENOH)
    err = lambda s: math.hypot(s[1] - Q_D[0], s[2] - Q_D[1])  # noqa: E731
    wait_for(lambda: seen.q and err(seen.q[-1]) < 0.01, 30, "the arm settled at q_d", [plant, ctrl])
    with seen.lock:
        n = len(seen.modes)
        assert seen.modes and seen.modes[-1] == "vibration_suppression", seen.modes
    pub = sdk.pub("/fjr/wrench_cmd", "geometry_msgs/msg/WrenchStamped")
    Header, Time = sdk.cls("std_msgs/msg/Header"), sdk.cls("builtin_interfaces/msg/Time")
    Wrench, Vector3 = sdk.cls("geometry_msgs/msg/Wrench"), sdk.cls("geometry_msgs/msg/Vector3")
    for _ in range(100):
        now = time.time_ns()
        pub.publish(header=Header(stamp=Time(sec=now // 10**9, nanosec=now % 10**9), frame_id="base_link"),
                    wrench=Wrench(force=Vector3(x=0.0, y=-3.0, z=0.0), torque=Vector3(x=0.0, y=0.0, z=0.0)))
        time.sleep(0.01)
    wait_for(lambda: "compliance" in seen.modes[n:], 15, "compliance after the push", [plant, ctrl])
    wait_for(lambda: "vibration_suppression" in seen.modes[seen.modes.index("compliance", n):], 15,
             "back to vibration_suppression", [plant, ctrl])
    with seen.lock:
        after = [err(s) for s in seen.q if s[3] > n]
    assert max(after) > 0.1, f"the push moved the links only {max(after):.3f} rad"


def test_fjr_nodes_in_the_sdks_graph_view(launch, sdk, domain_id):
    """The SDK's `ros2 topic info -v` and `ros2 service list` equivalents see fjr's nodes, in their
    namespace: the publishers under their node, with the Jazzy type hash, and the parameter services."""
    ns = "/robot1"
    plant = launch("plant", params_files=(PAPER, REGULATION), ns=ns, env=ZENOH)
    ctrl = launch("controller", params_files=(PAPER, REGULATION), ns=ns, env=ZENOH)
    z = sdk.mod
    info = {}

    def have():
        for t in ("joint_states", "fjr/torque_cmd", "fjr/controller/mode"):
            info[t] = z.get_topic_info(f"{ns}/{t}", domain_id=domain_id, verbose=True)
        return all(i and i.publishers for i in info.values())

    wait_for(have, 30, "fjr's publishers in the SDK's graph", [plant, ctrl])
    pubs = {t: [(p.node_namespace, p.node_name, p.topic_type, p.type_hash) for p in i.publishers]
            for t, i in info.items()}
    print("SDK graph:", pubs)
    assert pubs["joint_states"] == [(ns, "fjr_plant_node", "sensor_msgs/msg/JointState", JOINT_STATE)], pubs
    assert pubs["fjr/controller/mode"] == [(ns, "fjr_controller_node", "std_msgs/msg/String", STRING)], pubs
    assert pubs["fjr/torque_cmd"] == [(ns, "fjr_controller_node", "sensor_msgs/msg/JointState", JOINT_STATE)], pubs
    services = dict(z.get_service_names_and_types(domain_id=domain_id))
    for node in ("fjr_plant_node", "fjr_controller_node"):
        for s in ("get_parameters", "set_parameters", "list_parameters", "describe_parameters",
                  "get_parameter_types", "set_parameters_atomically"):
            ty = "rcl_interfaces/srv/" + "".join(w.title() for w in s.split("_"))
            assert services.get(f"{ns}/{node}/{s}") == [ty], (s, sorted(services))


def test_without_a_router_the_node_says_so_and_connects_when_one_comes(launch):
    """rmw_zenoh's default needs a router. Without one, the node starts (the plant brakes until a
    controller answers), says that no router is reachable and how to start one, and connects when a
    router appears on the configured endpoint."""
    port = 17447  # not the session router's: this node starts alone
    env = dict(ZENOH, ZENOH_CONFIG_OVERRIDE=f'connect/endpoints=["tcp/127.0.0.1:{port}"]')
    plant = launch("plant", params_files=(PAPER, REGULATION), env=env)
    wait_for(lambda: "no Zenoh router reachable" in plant.stderr(), 30, "the missing-router message", [plant])
    assert f'tcp/127.0.0.1:{port}' in plant.stderr() and "rmw_zenohd" in plant.stderr(), plant.stderr()
    router = launch.script("router", REPO / "scripts" / "zenoh-router", "--listen", f"tcp/127.0.0.1:{port}")
    wait_for(lambda: "connected to a Zenoh router" in plant.stderr(), 30, "the connection to the router",
             [plant, router])


def test_fjr_record_over_zenoh_bag_read_by_rosbags(launch, ros_env, sdk, tmp_path):
    """`fjr record` on Zenoh: the lockstep pair's bag, read by rosbags, holds /joint_states equal to
    the offline run bit for bit and the mode to compliance and back."""
    from rosbags.highlevel import AnyReader
    from conftest import jazzy_typestore, Proc
    bag = tmp_path / "bag"
    env = dict(ros_env, **ZENOH)
    rec = Proc("fjr_record", [str(BIN_DIR / "fjr"), "record", "-o", str(bag), "--topics", "joint_states",
                              "fjr/controller/mode"], env, tmp_path)
    launch.procs.append(rec)
    seen = Seen()
    sdk.sub("/joint_states", "sensor_msgs/msg/JointState", seen.joint)
    wait_for(lambda: "recording" in rec.stderr() + rec.stdout(), 30, "the recorder's subscriptions", [rec])
    lockstep = {"clock_mode": "lockstep"}
    plant = launch("plant", params=lockstep, env=ZENOH)
    ctrl = launch("controller", params=lockstep, env=ZENOH)
    wait_for(lambda: seen.q and seen.q[-1][0] >= LOCKSTEP_T * 1e9, 120, f"lockstep to {LOCKSTEP_T} s",
             [plant, ctrl, rec])
    rec.signal(__import__("signal").SIGINT)
    assert rec.wait(30) == 0, rec.stderr()
    r = subprocess.run([str(BIN_DIR / "fjr"), "sim", "--params-file", str(PAPER), "--duration", str(LOCKSTEP_T),
                        "--csv", str(tmp_path / "offline.csv")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "offline.csv") as f:
        offline = [(float(row["q1"]), float(row["q2"])) for row in csv.DictReader(f)]
    q, modes = {}, []
    with AnyReader([bag], default_typestore=jazzy_typestore()) as reader:
        for conn, _, raw in reader.messages():
            m = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/joint_states":
                q[round((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) * 1e-6)] = tuple(m.position)
            else:
                modes.append(m.data)
    compared = [k for k in q if k < len(offline)]
    worst = max(max(abs(q[k][0] - offline[k][0]), abs(q[k][1] - offline[k][1])) for k in compared)
    print(f"fjr record over zenoh: {len(q)} joint_states, {len(compared)} compared, worst {worst:.1e}, {modes}")
    assert len(compared) >= 0.9 * LOCKSTEP_T * 1000, len(compared)
    assert worst == 0.0
    assert [m for m in modes if m != "transition"][:3] == ["vibration_suppression", "compliance",
                                                           "vibration_suppression"], modes


def test_an_sdk_publisher_of_another_type_is_in_fjrs_graph_view(launch, sdk):
    """fjr's view of the graph: the plant's sentinel reads the Zenoh graph's publisher tokens and
    reports the SDK's node, publishing std_msgs/String on fjr/torque_cmd (which never reaches the
    plant: the type is in the key), in its log and in its /diagnostics."""
    statuses = []
    sdk.sub("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
            lambda m: statuses.extend((s.name, {kv.key: kv.value for kv in s.values}) for s in m.status))
    plant = launch("plant", params_files=(PAPER, REGULATION), params={"diagnostics_period": 0.2}, env=ZENOH)
    pub = sdk.pub("/fjr/torque_cmd", "std_msgs/msg/String", node_name="wrong_type_pusher")
    pub.publish(data="not a torque")

    def reported():
        return [kv for name, kv in list(statuses)
                if "plant" in name and kv.get("other_type_publishers") == "1"]

    wait_for(lambda: "/wrong_type_pusher" in plant.stderr(), 30, "the plant naming the SDK's node", [plant])
    line = next(ln for ln in plant.stderr().splitlines() if "/wrong_type_pusher" in ln)
    assert "std_msgs::msg::dds_::String_" in line and "/fjr/torque_cmd" in line and "Zenoh" in line, line
    wait_for(reported, 30, "other_type_publishers = 1 in the plant's /diagnostics", [plant])
    pub.close()
    sdk.ends.remove(pub)
    wait_for(lambda: statuses and statuses[-1][1].get("other_type_publishers") == "0", 30,
             "the count back to 0 once the SDK's publisher is gone", [plant])


def test_plant_watchdog_over_zenoh_brakes_when_the_controller_dies(launch, sdk):
    """The watchdog on Zenoh: the controller's process is killed, the plant brakes and reports the
    trip on /diagnostics (read by the SDK); a new controller takes over."""
    statuses = []

    def on_diag(m):
        for s in m.status:
            if s.name.startswith("fjr_plant_node"):
                statuses.append({kv.key: kv.value for kv in s.values})

    sdk.sub("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", on_diag)
    files = (PAPER, REGULATION)
    plant = launch("plant", params_files=files, params={"diagnostics_period": 0.05}, env=ZENOH)
    ctrl = launch("controller", params_files=files, env=ZENOH)
    last = lambda: statuses[-1] if statuses else {}  # noqa: E731
    wait_for(lambda: last().get("phase") == "running" and int(last().get("steps", 0)) > 200, 30,
             "the plant running", [plant, ctrl])
    assert last().get("watchdog_trips") == "0", last()
    ctrl.signal(__import__("signal").SIGKILL)
    wait_for(lambda: last().get("phase", "").startswith("watchdog") and last().get("watchdog_trips") == "1", 30,
             "the watchdog's trip", [plant])
    ctrl2 = launch("controller", params_files=files, env=ZENOH)
    wait_for(lambda: last().get("phase") == "running", 30, "running again under a new controller", [plant, ctrl2])


def test_a_late_subscriber_gets_the_latched_mode_from_the_cache(launch, sdk):
    """The mode topic is latched (transient-local): published through an AdvancedPublisher with a
    cache, as rmw_zenoh does, so a transient-local SDK subscriber that comes after the controller has
    published gets the last mode. (Remapped to a one-chunk name: zenoh-ros2-sdk 0.1.8 looks for the
    publishers' tokens with the name's `/` unmangled, which finds only one-chunk names.)"""
    from zenoh_ros2_sdk.qos import QosDurability, QosProfile
    files = (PAPER, REGULATION)
    plant = launch("plant", params_files=files, env=ZENOH)
    ctrl = launch("controller", params_files=files, env=ZENOH, remaps={"fjr/controller/mode": "/mode"})
    seen = Seen()
    sdk.sub("/joint_states", "sensor_msgs/msg/JointState", seen.joint)
    wait_for(lambda: len(seen.q) > 500, 30, "the pair running", [plant, ctrl])
    late = []
    sdk.sub("/mode", "std_msgs/msg/String", lambda m: late.append(m.data),
            qos=QosProfile(durability=QosDurability.TRANSIENT_LOCAL, history_depth=1))
    wait_for(lambda: late, 15, "the latched mode for a late subscriber", [plant, ctrl])
    assert late[0] == "vibration_suppression", late


def test_fjr_record_started_mid_run_gets_the_latched_mode(launch, ros_env, sdk, tmp_path):
    """`fjr record` started while the paper's scenario runs in realtime: its subscription to the
    latched mode asks the controller's cache, as rmw_zenoh's does, so the bag (read by rosbags)
    starts with the mode the controller published before the recorder existed
    (vibration_suppression, published once at start), then the push's compliance and the way back.
    A recorder without history would start at compliance."""
    from rosbags.highlevel import AnyReader
    from conftest import jazzy_typestore, Proc
    seen = Seen()
    sdk.sub("/fjr/controller/mode", "std_msgs/msg/String", seen.mode)
    sdk.sub("/joint_states", "sensor_msgs/msg/JointState", seen.joint)
    plant = launch("plant", env=ZENOH)
    ctrl = launch("controller", env=ZENOH)
    wait_for(lambda: len(seen.q) > 500 and seen.modes, 30, "the pair running", [plant, ctrl])
    assert seen.modes == ["vibration_suppression"], seen.modes
    bag = tmp_path / "bag"
    rec = Proc("fjr_record", [str(BIN_DIR / "fjr"), "record", "-o", str(bag), "--topics", "fjr/controller/mode"],
               dict(ros_env, **ZENOH), tmp_path)
    launch.procs.append(rec)
    wait_for(lambda: "recording" in rec.stderr() + rec.stdout(), 30, "the recorder's subscriptions", [rec])

    def back():
        m = [x for x in seen.modes if x != "transition"]
        return m[:3] == ["vibration_suppression", "compliance", "vibration_suppression"]

    wait_for(back, 60, "the push (7-8.5 s) and the way back", [plant, ctrl, rec])
    rec.signal(__import__("signal").SIGINT)
    assert rec.wait(30) == 0, rec.stderr()
    with AnyReader([bag], default_typestore=jazzy_typestore()) as reader:
        modes = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    print(f"fjr record from mid-run: {modes}; the SDK saw {seen.modes}")
    assert [m for m in modes if m != "transition"][:2] == ["vibration_suppression", "compliance"], modes
    assert modes.count("vibration_suppression") <= seen.modes.count("vibration_suppression"), modes
