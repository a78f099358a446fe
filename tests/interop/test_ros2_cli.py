"""The real `ros2` command (ros2cli 0.32.2, Jazzy) against fjr, driven the way a Jazzy user drives it.

Every check runs `ros2 ...` as a subprocess with the test's ROS_DOMAIN_ID, in the loopback-only
namespace the suite runs in. `ros2` is the one of a sourced Jazzy installation when ROS_DISTRO=jazzy
and it is on PATH, otherwise the one scripts/test-all installed into this venv (the ros2-jazzy-cli wheels)
(see ros2_executable); without one, every test here is skipped with the reason (FJR_REQUIRE_ROS2=1
turns that into a failure; conftest.py). Verbs that can use the ros2 daemon get `--no-daemon`, so no daemon outlives a
test; long-running verbs (hz, pub, echo without --once) run in their own session and their process
group is killed at teardown. A ros2 process only spins for 0.5 s to discover the graph, so a command
that reports a discovery miss ("Node not found", "does not appear to be published yet") is run again
until a deadline; any other failure is final.

This file asserts what a Jazzy user expects of any ROS 2 node, not what fjr does today; where fjr
currently differs, the test fails (or is an xfail with the reason, for what RustDDS cannot do).
"""
import ast
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterEvent
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_parameter_events
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from conftest import PAPER, Q_D, REGULATION, STATE_FIELDS, ros2_command

pytestmark = pytest.mark.requires_ros2

JS, WS = "sensor_msgs/msg/JointState", "geometry_msgs/msg/WrenchStamped"
DJS = "control_msgs/msg/DynamicJointState"
STR, F64A = "std_msgs/msg/String", "std_msgs/msg/Float64MultiArray"
DIAG, CLOCK = "diagnostic_msgs/msg/DiagnosticArray", "rosgraph_msgs/msg/Clock"
LOG, PEV = "rcl_interfaces/msg/Log", "rcl_interfaces/msg/ParameterEvent"
PARAM_SRV = {"describe_parameters": "rcl_interfaces/srv/DescribeParameters",
             "get_parameter_types": "rcl_interfaces/srv/GetParameterTypes",
             "get_parameters": "rcl_interfaces/srv/GetParameters",
             "list_parameters": "rcl_interfaces/srv/ListParameters",
             "set_parameters": "rcl_interfaces/srv/SetParameters",
             "set_parameters_atomically": "rcl_interfaces/srv/SetParametersAtomically"}
# relative names resolve in the node's namespace
PLANT_PUBS = {"dynamic_joint_states": DJS, "joint_states": JS, "motor_states": JS, "fjr/wrench": WS,
              "/diagnostics": DIAG, "/parameter_events": PEV, "/rosout": LOG}
PLANT_SUBS = {"fjr/torque_cmd": JS, "fjr/wrench_cmd": WS}
CTRL_PUBS = {"fjr/torque_cmd": JS, "fjr/controller/mode": STR, "fjr/controller/state": F64A,
             "/diagnostics": DIAG, "/parameter_events": PEV, "/rosout": LOG}
CTRL_SUBS = {"dynamic_joint_states": DJS}
MODES = ("vibration_suppression", "transition", "compliance")
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

CMD_TIMEOUT = 60.0    # a hung ros2 command fails its test instead of hanging the suite
DISCOVERY = 20.0      # deadline for the graph to show what a test waits for
# Verbs whose first node is a NodeStrategy (they would spawn the ros2 daemon without --no-daemon).
# `topic hz` and `topic pub` use a DirectNode and have no such flag.
DAEMON_VERBS = {("node", "list"), ("node", "info"), ("topic", "list"), ("topic", "info"), ("topic", "echo"),
                ("topic", "type"), ("service", "list"), ("service", "type"), ("param", "list"),
                ("param", "get"), ("param", "set"), ("param", "describe"), ("param", "dump"),
                ("param", "load"), ("param", "delete")}
DISCOVERY_MISSES = ("Node not found", "does not appear to be published yet",
                    "Could not determine the type for the passed topic",
                    "Wait for service timed out waiting for parameter services")


def ros2_executable():
    """The `ros2` a Jazzy user would run (conftest.ros2_command); the tests here are marked
    `requires_ros2`, so they are skipped (or fail, with FJR_REQUIRE_ROS2=1) before this without one."""
    found = ros2_command()
    if found is None:
        pytest.fail(f"no `ros2` command: source ROS 2 Jazzy, or run scripts/test-all, which installs it into "
                    f"{Path(sys.executable).parent.parent}", pytrace=False)
    return found


def resolve(ns, name):
    if name.startswith("/"):
        return name
    return "/" + name if ns in (None, "/") else ns.rstrip("/") + "/" + name


class Result:
    def __init__(self, argv, rc, out, err, seconds=None):
        self.argv, self.rc, self.out, self.err, self.seconds = argv, rc, out, err, seconds

    @property
    def cmd(self):
        return " ".join(self.argv[1:])

    def __str__(self):
        took = f", {self.seconds:.1f} s" if self.seconds is not None else ""
        return f"$ ros2 {self.cmd}\n(exit {self.rc}{took})\n--- stdout ---\n{self.out[-4000:]}\n--- stderr ---\n{self.err[-4000:]}"


class Background:
    """A long-running ros2 command in its own session; output in files."""

    def __init__(self, argv, env, logdir, tag):
        self.argv = argv
        self.out_path, self.err_path = logdir / f"{tag}.stdout", logdir / f"{tag}.stderr"
        with open(self.out_path, "wb") as out, open(self.err_path, "wb") as err:
            self.popen = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                                          start_new_session=True)

    def out(self):
        return self.out_path.read_text(errors="replace")

    def err(self):
        return self.err_path.read_text(errors="replace")

    def result(self):
        return Result(self.argv, self.popen.poll(), self.out(), self.err())

    def stop(self):
        """SIGINT to the whole group (as Ctrl-C), SIGKILL if it does not go."""
        if self.popen.poll() is None:
            for sig, wait in ((signal.SIGINT, 5), (signal.SIGKILL, 5)):
                try:
                    os.killpg(self.popen.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self.popen.wait(wait)
                    break
                except subprocess.TimeoutExpired:
                    continue
        else:  # the leader exited: make sure nothing it started lives on
            try:
                os.killpg(self.popen.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass


class Ros2:
    def __init__(self, env, logdir):
        self.exe = ros2_executable()
        self.env = env
        self.logdir = logdir
        self.bg = []
        self.n = 0
        self.history = []

    def argv(self, args):
        args = [str(a) for a in args]
        if tuple(args[:2]) in DAEMON_VERBS:
            args.append("--no-daemon")
        return [self.exe, *args]

    def _tag(self):
        self.n += 1
        return f"ros2_{self.n:03d}"

    def run_once(self, *args, env=None):
        argv = self.argv(args)
        t0 = time.monotonic()
        bg = Background(argv, env or self.env, self.logdir, self._tag())
        try:
            rc = bg.popen.wait(CMD_TIMEOUT)
        except subprocess.TimeoutExpired:
            bg.stop()
            pytest.fail(f"`ros2 {' '.join(argv[1:])}` did not finish in {CMD_TIMEOUT} s:\n{bg.result()}",
                        pytrace=False)
        bg.stop()  # reap anything left in its group
        r = Result(argv, rc, bg.out(), bg.err(), time.monotonic() - t0)
        self.history.append(r)
        if os.environ.get("FJR_ROS2_TRACE"):
            sys.stderr.write(f"[ros2 {r.seconds:5.2f} s] {r.cmd}\n")
        return r

    def run(self, *args, env=None, deadline=DISCOVERY):
        """Runs `ros2 args`; again while it reports a discovery miss, until `deadline` s."""
        end = time.monotonic() + deadline
        while True:
            r = self.run_once(*args, env=env)
            missed = any(m in r.out or m in r.err for m in DISCOVERY_MISSES)
            if not missed or time.monotonic() > end:
                return r

    def run_many(self, *arg_lists):
        """Runs several ros2 commands at the same time (independent queries); results in order."""
        with ThreadPoolExecutor(len(arg_lists)) as pool:
            return list(pool.map(lambda a: self.run(*a), arg_lists))

    def poll(self, args, cond, what, deadline=DISCOVERY):
        """Runs `ros2 args` until cond(result) holds; fails with the last output at the deadline."""
        end = time.monotonic() + deadline
        while True:
            r = self.run(*args)
            if cond(r):
                return r
            if time.monotonic() > end:
                pytest.fail(f"after {deadline} s, still not {what}; last output:\n{r}", pytrace=False)

    def start(self, *args):
        bg = Background(self.argv(args), self.env, self.logdir, self._tag())
        self.bg.append(bg)
        return bg

    def close(self):
        for bg in self.bg:
            bg.stop()


@pytest.fixture
def ros2(ros_env, tmp_path, request):
    r = Ros2(ros_env, tmp_path)
    yield r
    r.close()
    failed = getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed
    if failed:
        for res in r.history[-12:]:
            sys.stderr.write(f"\n{res}\n")


def ok(r):
    """The command exited 0 (ros2cli also exits 0 after a refused `param set`: see refused())."""
    assert r.rc == 0, f"failed:\n{r}"
    return r


# ---------------------------------------------------------------------------------------------
# parsing ros2's output


def parse_topic_list(text):
    """`ros2 topic list -t` / `service list -t` -> {name: [types]}."""
    out = {}
    for line in text.splitlines():
        m = re.fullmatch(r"(\S+) \[(.*)\]", line.strip())
        if m:
            out[m.group(1)] = [t.strip() for t in m.group(2).split(",") if t.strip()]
    return out


def parse_node_info(text):
    """`ros2 node info` -> {"Subscribers": {name: type}, "Publishers": ..., "Service Servers": ...}."""
    sections, cur = {}, None
    for line in text.splitlines():
        if re.fullmatch(r"  [A-Z][A-Za-z ]+:", line):
            cur = sections.setdefault(line.strip()[:-1], {})
        elif cur is not None and line.startswith("    ") and ": " in line:
            name, ty = line.strip().split(": ", 1)
            cur[name] = ty
    return sections


def echo_msg(r):
    """The message of a `ros2 topic echo --once` (YAML)."""
    ok(r)
    docs = [d for d in yaml.safe_load_all(r.out) if d is not None]
    assert len(docs) == 1 and isinstance(docs[0], dict), f"expected one message:\n{r}"
    return docs[0]


def parse_hz(text):
    return [float(x) for x in re.findall(r"average rate: ([-+0-9.eE]+|nan|inf)", text)]


def parse_param_get(r):
    """`ros2 param get` -> the Python value (from e.g. 'Double values are: [1.0, 2.0]')."""
    ok(r)
    m = re.search(r"(?:value is|values are): (.*)$", r.out.strip(), re.S)
    assert m, f"unexpected `param get` output:\n{r}"
    text = m.group(1).strip()
    arr = re.fullmatch(r"array\('\w', (\[.*\])\)", text)
    if arr:
        text = arr.group(1)
    if "String value is" in r.out:
        return text
    return ast.literal_eval(text)


def parse_describe(text):
    """`ros2 param describe` -> {name: {"type", "description", "read_only", "min", "max"}}."""
    out, cur = {}, None
    for line in text.splitlines():
        s = line.strip()
        if line.startswith("Parameter name: "):
            cur = out.setdefault(line.split(": ", 1)[1], {"read_only": False})
        elif cur is None:
            continue
        elif s.startswith("Type: "):
            cur["type"] = s.split(": ", 1)[1]
        elif s.startswith("Description: "):
            cur["description"] = s.split(": ", 1)[1]
        elif s == "Read only: true":
            cur["read_only"] = True
        elif s.startswith("Min value: "):
            cur["min"] = float(s.split(": ", 1)[1])
        elif s.startswith("Max value: "):
            cur["max"] = float(s.split(": ", 1)[1])
    return out


def parse_topic_info(text):
    """`ros2 topic info -v` -> (header {"Type", "Publisher count", ...}, [endpoint dicts])."""
    head, endpoints, cur = {}, [], None
    for line in text.splitlines():
        s = line.strip()
        if not s:
            continue
        if s.startswith("Node name: "):
            cur = {}
            endpoints.append(cur)
        if ": " in s:
            k, v = s.split(": ", 1)
            (cur if cur is not None else head)[k] = v
    return head, endpoints


def finite_list(xs, n=None):
    assert isinstance(xs, list) and all(isinstance(x, (int, float)) and math.isfinite(x) for x in xs), xs
    if n is not None:
        assert len(xs) == n, xs
    return xs


def flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def launch_pair(launch, params=None, ns=None, files=(PAPER, REGULATION)):
    """Both nodes, the regulation scenario (no scheduled force) unless told otherwise."""
    args = dict(params_files=files, params=params or {}, ns=ns)
    return launch("plant", **args), launch("controller", **args)


def alive(*procs):
    for p in procs:
        if not p.alive():
            pytest.fail(f"{p.name} exited with {p.popen.returncode}:\n{p.stderr()[-3000:]}", pytrace=False)


# ---------------------------------------------------------------------------------------------
# nodes and services


@pytest.mark.parametrize("ns", ["/", "/robot1"])
def test_node_list_info_and_services(launch, ros2, ns):
    plant, ctrl = launch_pair(launch, ns=None if ns == "/" else ns)
    fqn = {k: resolve(ns, f"fjr_{k}_node") for k in ("plant", "controller")}
    r = ros2.poll(["node", "list"], lambda r: r.rc == 0 and set(fqn.values()) <= set(r.out.split()),
                  f"both nodes in `ros2 node list` ({sorted(fqn.values())})")
    assert sorted(r.out.split()) == sorted(fqn.values()), r
    alive(plant, ctrl)

    ctrl_info, plant_info, services = ros2.run_many(
        ["node", "info", fqn["controller"]], ["node", "info", fqn["plant"]], ["service", "list", "-t"])
    for info, pubs, subs, node in ((ctrl_info, CTRL_PUBS, CTRL_SUBS, fqn["controller"]),
                                   (plant_info, PLANT_PUBS, PLANT_SUBS, fqn["plant"])):
        ok(info)
        assert info.out.splitlines()[0] == node, info
        sec = parse_node_info(info.out)
        assert sec.get("Subscribers") == {resolve(ns, k): v for k, v in subs.items()}, info
        assert sec.get("Publishers") == {resolve(ns, k): v for k, v in pubs.items()}, info
        servers = sec.get("Service Servers", {})
        for s, ty in PARAM_SRV.items():
            assert servers.get(f"{node}/{s}") == ty, (s, info)
        assert sec.get("Service Clients") == {} and sec.get("Action Servers") == {}, info

    # `ros2 service list -t`: the six parameter services of each node, each with its one rcl_interfaces type.
    srv = parse_topic_list(ok(services).out)
    for node in fqn.values():
        for s, ty in PARAM_SRV.items():
            assert srv.get(f"{node}/{s}") == [ty], (node, s, services)
    assert all(len(t) == 1 for t in srv.values()), services


# ---------------------------------------------------------------------------------------------
# topic list -t in each clock mode


def expected_topics(ns="/"):
    out = {}
    for d in (PLANT_PUBS, PLANT_SUBS, CTRL_PUBS, CTRL_SUBS):
        out.update({resolve(ns, k): v for k, v in d.items()})
    return out


def topic_list_when_complete(ros2, want):
    r = ros2.poll(["topic", "list", "-t"], lambda r: r.rc == 0 and want.keys() <= parse_topic_list(r.out).keys(),
                  f"every fjr topic in `ros2 topic list -t` ({sorted(want)})")
    return r, parse_topic_list(r.out)


def check_one_type_each(r, listed, want):
    many = {t: ty for t, ty in listed.items() if len(ty) != 1}
    assert not many, f"topics with more than one type: {many}\n{r}"
    assert {t: ty[0] for t, ty in listed.items()} == want, r


def test_topic_list_realtime_has_no_clock(launch, ros2):
    plant, ctrl = launch_pair(launch)
    want = expected_topics()
    r, listed = topic_list_when_complete(ros2, want)
    alive(plant, ctrl)
    # plain realtime: nobody publishes or follows /clock, so a Jazzy graph has no /clock at all
    assert "/clock" not in listed, f"/clock listed in realtime mode without use_sim_time:\n{r}"
    check_one_type_each(r, listed, want)


def test_lockstep_clock_list_echo_hz_info(launch, ros, ros2):
    """Lockstep: the plant publishes /clock as rosgraph_msgs/msg/Clock, and it is the only type on it,
    so `topic echo /clock`, `topic hz /clock` and `topic info /clock` work, also after readers that
    come and go (as these commands do)."""
    plant, ctrl = launch_pair(launch, params={"clock_mode": "lockstep"})
    want = expected_topics() | {"/clock": CLOCK}
    r, listed = topic_list_when_complete(ros2, want)
    check_one_type_each(r, listed, want)
    hz = ros2.start("topic", "hz", "/clock")
    echo = ros2.run("topic", "echo", "--once", "--timeout", "20", "/clock")
    rates = wait_hz(hz)
    hz.stop()
    alive(plant, ctrl)
    clock = echo_msg(echo)["clock"]
    assert isinstance(clock["sec"], int) and isinstance(clock["nanosec"], int), echo
    assert clock["nanosec"] % 10**6 == 0 and clock["sec"] < 10**6, f"not simulated time on the 1 ms grid:\n{echo}"
    assert rates and all(math.isfinite(x) and x > 0 for x in rates), hz.result()

    # Both CLI readers are gone now (the reliable echo and the best-effort hz). Let the plant publish more
    # than a RustDDS send window (8192 samples) of /clock after that, watched by a best-effort rclpy
    # reader as rclcpp's clock subscriptions are: /clock still has one type, published by the plant only.
    sim = []
    ros.node.create_subscription(Clock, "/clock", lambda m: sim.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    ros.wait_for(lambda: sim, DISCOVERY, "/clock in rclpy", procs=[plant, ctrl])
    t0 = max(sim)
    ros.wait_for(lambda: max(sim) > t0 + 10 * 10**9, 60,
                 lambda: f"10 s of simulated time after the CLI readers left (at {max(sim) - t0} ns)",
                 procs=[plant, ctrl])
    info = ok(ros2.run("topic", "info", "-v", "/clock"))
    head, eps = parse_topic_info(info.out)
    pubs = [(e["Node name"], e["Topic type"]) for e in eps if e.get("Endpoint type") == "PUBLISHER"]
    assert head.get("Type") == CLOCK and pubs and set(pubs) == {("fjr_plant_node", CLOCK)}, \
        f"/clock publishers {pubs} (plant log: {writer_replacements(plant)}):\n{info}"
    # a subscriber of /clock in lockstep would have to be a sim-time follower; fjr's nodes have none
    assert all(e.get("Topic type") == CLOCK for e in eps), info
    # Known limit (README, "Known limits"): a reliable reader that leaves without acknowledging (an
    # `echo --once` exiting) makes RustDDS 0.15.1 hold samples for it until its lease ends; at
    # lockstep speed the 8192-sample window fills first and the plant replaces the writer, and Fast
    # DDS keeps listing the replaced writer (RustDDS's dispose of it is not honoured). So more than
    # one publisher is allowed only where the plant did replace its writer.
    if len(pubs) > 1:
        assert writer_replacements(plant) != "no writer replaced", info


def writer_replacements(proc):
    return [l for l in proc.stderr().splitlines() if "replaced the writer" in l] or "no writer replaced"


def test_sim_time_follows_external_clock(launch, ros, ros2):
    """Realtime with use_sim_time:=true and an rclpy rosgraph_msgs/Clock publisher: /clock has exactly
    that type, the plant subscribes to it, and the states it publishes are stamped with that clock."""
    plant, ctrl = launch_pair(launch, params={"use_sim_time": "true"})
    pub = ros.node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
    base_s = 100
    now_ns = [base_s * 10**9]
    stop = threading.Event()

    def tick():  # the external clock: 1 ms steps at about real time
        while not stop.is_set():
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(now_ns[0], 10**9)
            pub.publish(c)
            now_ns[0] += 10**6
            time.sleep(0.001)

    ticker = threading.Thread(target=tick, daemon=True)
    ticker.start()
    try:
        want = expected_topics() | {"/clock": CLOCK}
        r, listed = topic_list_when_complete(ros2, want)
        echo, info = ros2.run_many(["topic", "echo", "--once", "--timeout", "20", "/joint_states"],
                                   ["topic", "info", "-v", "/clock"])
        published_until = now_ns[0]
    finally:
        stop.set()
        ticker.join()
    alive(plant, ctrl)
    check_one_type_each(r, listed, want)

    stamp = echo_msg(echo)["header"]["stamp"]
    t = stamp["sec"] * 10**9 + stamp["nanosec"]
    assert base_s * 10**9 <= t <= published_until and t % 10**6 == 0, \
        f"joint_states stamp {t} ns is not on the external /clock ({base_s} s .. {published_until} ns)"
    head, eps = parse_topic_info(ok(info).out)
    assert head.get("Type") == CLOCK, info
    subs = {e["Node name"] for e in eps if e.get("Endpoint type") == "SUBSCRIPTION"}
    assert "fjr_plant_node" in subs, f"the plant does not subscribe to /clock:\n{info}"
    assert all(e.get("Topic type") == CLOCK for e in eps), info


# ---------------------------------------------------------------------------------------------
# echo, hz, info


def wait_hz(bg, deadline=DISCOVERY):
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        rates = parse_hz(bg.out())
        if rates:
            return rates
        if bg.popen.poll() is not None:
            pytest.fail(f"`ros2 topic hz` exited before reporting a rate:\n{bg.result()}", pytrace=False)
        time.sleep(0.05)  # polling the output file, not a synchronisation
    pytest.fail(f"`ros2 topic hz` reported no rate in {deadline} s:\n{bg.result()}", pytrace=False)


def check_joint_state(m, what):
    assert m["name"] == ["joint1", "joint2"], (what, m)
    for f in ("position", "velocity", "effort"):
        finite_list(m[f], 2)
    assert m["header"]["stamp"]["sec"] > 10**9, (what, "realtime stamps are wall-clock ROS time", m["header"])


def test_echo_once_every_topic_and_late_latched_mode(launch, ros, ros2):
    plant, ctrl = launch_pair(launch)
    once = ["topic", "echo", "--once", "--timeout", "20"]
    js, ms, wr, st, dg = ros2.run_many(once + ["/joint_states"], once + ["/motor_states"], once + ["/fjr/wrench"],
                                       once + ["/fjr/controller/state"], once + ["/diagnostics"])
    alive(plant, ctrl)

    check_joint_state(echo_msg(js), "joint_states")
    check_joint_state(echo_msg(ms), "motor_states")

    w = echo_msg(wr)
    assert w["header"]["frame_id"] == "base_link", wr
    # regulation scenario: no external force
    assert w["wrench"]["force"] == {"x": 0.0, "y": 0.0, "z": 0.0}, wr
    assert w["wrench"]["torque"] == {"x": 0.0, "y": 0.0, "z": 0.0}, wr

    s = echo_msg(st)
    dims = s["layout"]["dim"]
    assert [(d["label"], d["size"], d["stride"]) for d in dims] == [(l, n, n) for l, n in STATE_FIELDS], st
    assert s["layout"]["data_offset"] == 0
    data = finite_list(s["data"], sum(n for _, n in STATE_FIELDS))
    fields, off = {}, 0
    for label, n in STATE_FIELDS:
        fields[label], off = data[off:off + n], off + n
    assert fields["mode"] == [2.0] and 0.9 <= fields["omega"][0] <= 1.0, \
        f"no force, yet not vibration suppression: {fields}"
    assert fields["f_e"] == [0.0, 0.0], fields

    d = echo_msg(dg)
    assert d["status"], dg
    for status in d["status"]:
        assert status["hardware_id"] in ("/fjr_plant_node", "/fjr_controller_node"), dg
        assert status["name"] and isinstance(status["message"], str), dg
        assert ord(status["level"]) in (0, 1, 2, 3), dg
        assert status["values"] and all(v["key"] for v in status["values"]), dg

    # The latched mode: once the mode has been published (the controller logs each publication, on
    # change only), a LATE echo still gets it, with QoS adapted to the publisher and with
    # transient_local + reliable spelled out. (Not read by the `ros` node: an rclpy participant that
    # exists before the nodes start sometimes never matches their transient-local writers under load;
    # README, known limits.)
    def mode_lines():
        return [l for l in ctrl.stderr().splitlines() if "mode -> " in l]

    ros.wait_for(lambda: mode_lines(), DISCOVERY, "the controller publishing its first mode", procs=[plant, ctrl])
    before = mode_lines()
    assert len(before) == 1 and "mode -> vibration_suppression" in before[0], before
    late_plain, late_qos = ros2.run_many(
        once + ["/fjr/controller/mode"],
        once + ["--qos-durability", "transient_local", "--qos-reliability", "reliable", "/fjr/controller/mode"])
    assert mode_lines() == before, f"the mode was republished meanwhile: {mode_lines()}"
    for r in (late_plain, late_qos):
        assert echo_msg(r) == {"data": "vibration_suppression"}, r


def test_hz_joint_states(launch, ros2):
    plant, ctrl = launch_pair(launch)
    hz = ros2.start("topic", "hz", "/joint_states")
    rates = wait_hz(hz)
    alive(plant, ctrl)
    assert all(math.isfinite(x) and x > 0 for x in rates), hz.result()
    assert re.search(r"min: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: \d+", hz.out()), hz.result()


def topic_info_torque_cmd(launch, ros, ros2):
    """`ros2 topic info -v /fjr/torque_cmd` with fjr's two endpoints and an rclpy subscriber."""
    plant, ctrl = launch_pair(launch)
    ros.node.create_subscription(JointState, "/fjr/torque_cmd", lambda m: None, QoSProfile(depth=10))

    want = {("fjr_controller_node", "PUBLISHER"), ("fjr_plant_node", "SUBSCRIPTION"),
            ("fjr_interop_test", "SUBSCRIPTION")}

    def endpoints(r):
        return {(e.get("Node name"), e.get("Endpoint type")): e for e in parse_topic_info(r.out)[1]}

    # A fresh ros2 process learns of an already running Fast DDS participant (our rclpy node) only at
    # that participant's next periodic announcement (every 3 s), and of its node name a little later,
    # so the default 0.5 s of discovery often misses it: give this command the CLI's --spin-time.
    # (fjr's RustDDS participants answer a new participant at once.)
    r = ros2.poll(["topic", "info", "-v", "/fjr/torque_cmd", "--spin-time", "4"],
                  lambda r: r.rc == 0 and set(endpoints(r)) == want,
                  "the controller's publisher and two subscribers (plant, rclpy) on /fjr/torque_cmd, by name",
                  deadline=2 * DISCOVERY)
    alive(plant, ctrl)
    head, _ = parse_topic_info(r.out)
    return r, head, endpoints(r)


def test_topic_info_verbose_qos_and_rclpy_type_hash(launch, ros, ros2):
    """The control stream's QoS as `ros2 topic info -v` shows it: the controller offers reliable
    delivery (so the default rclpy subscriber matches and gets every command), the plant's own
    subscription is best-effort (the loop takes the newest command, never a retransmission)."""
    r, head, by_node = topic_info_torque_cmd(launch, ros, ros2)
    assert head["Type"] == JS, r
    for key, e in by_node.items():
        assert e["Topic type"] == JS, (key, r)
        want = "BEST_EFFORT" if key == ("fjr_plant_node", "SUBSCRIPTION") else "RELIABLE"
        assert e["Reliability"] == want and e["Durability"] == "VOLATILE", (key, r)
        assert e["Liveliness"] == "AUTOMATIC" and "Deadline" in e and "Lifespan" in e, (key, r)
        assert re.fullmatch(r"[0-9a-f]{2}(\.[0-9a-f]{2}){15}", e["GID"]), (key, r)
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", by_node[("fjr_interop_test", "SUBSCRIPTION")]["Topic type hash"]), r


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="RustDDS 0.15.1 cannot send endpoint USER_DATA, so fjr's endpoints announce no "
                          "typehash=RIHS01_... and `ros2 topic info -v` shows 'Topic type hash: INVALID'")
def test_fjr_endpoints_announce_type_hash(launch, ros, ros2):
    r, head, by_node = topic_info_torque_cmd(launch, ros, ros2)
    rclpy_hash = by_node[("fjr_interop_test", "SUBSCRIPTION")]["Topic type hash"]
    if not rclpy_hash.startswith("RIHS01_"):
        pytest.fail(f"the rclpy endpoint has no type hash:\n{r}", pytrace=False)
    fjr = {k: e["Topic type hash"] for k, e in by_node.items() if k[0] != "fjr_interop_test"}
    assert fjr == {k: rclpy_hash for k in fjr}, f"fjr endpoints' type hashes {fjr}, rclpy's {rclpy_hash}"


# ---------------------------------------------------------------------------------------------
# topic pub


def test_topic_pub_wrench_drives_compliance_and_back(launch, ros, ros2):
    """3 N along x, above the 2 N force region (force_region.radius), for 2 s: the controller goes
    compliant; after the last message (+ wrench_cmd_timeout) the force is gone and vibration
    suppression returns."""
    plant, ctrl = launch_pair(launch)
    modes, forces = [], []
    mode_sub = ros.node.create_subscription(String, "/fjr/controller/mode", lambda m: modes.append(m.data), LATCHED)
    ros.node.create_subscription(WrenchStamped, "/fjr/wrench", lambda m: forces.append(m.wrench.force.x),
                                 QoSProfile(depth=100))
    ros.wait_for(lambda: modes and forces, DISCOVERY,
                 lambda: f"the latched mode ({modes}; {mode_sub.get_publisher_count()} publisher(s) matched) and "
                 f"the plant's wrench ({len(forces)} received)", procs=[plant, ctrl])
    assert modes == ["vibration_suppression"] and set(forces) == {0.0}, (modes, set(forces))
    n0 = len(modes)
    pub = ros2.start("topic", "pub", "-r", "50", "--times", "100", "/fjr/wrench_cmd", WS,
                     "{header: {frame_id: base_link}, wrench: {force: {x: 3.0, y: 0.0, z: 0.0}}}")
    ros.wait_for(lambda: "compliance" in modes[n0:], DISCOVERY,
                 lambda: f"compliance while `ros2 topic pub` pushes 3 N (modes so far {modes})", procs=[plant, ctrl])
    ros.wait_for(lambda: 3.0 in forces, DISCOVERY, "the plant reporting the 3 N wrench on fjr/wrench")
    ros.wait_for(lambda: pub.popen.poll() is not None, CMD_TIMEOUT, "`ros2 topic pub --times 100` to finish")
    assert pub.popen.returncode == 0, pub.result()
    assert "publishing #100:" in pub.out(), pub.result()
    first_c = n0 + modes[n0:].index("compliance")
    ros.wait_for(lambda: "vibration_suppression" in modes[first_c:], DISCOVERY,
                 lambda: f"vibration_suppression after the push ended (modes {modes})", procs=[plant, ctrl])
    ros.wait_for(lambda: forces[-1] == 0.0, DISCOVERY, "the plant's wrench back to 0 after the push")
    assert modes[-1] == "vibration_suppression", modes
    assert all(m in MODES for m in modes), modes
    alive(plant, ctrl)


# ---------------------------------------------------------------------------------------------
# parameters


CTRL = "/fjr_controller_node"


def param_events(ros, node=CTRL):
    """Records (name, value) of every *changed* parameter in /parameter_events from `node` (declarations
    arrive as new_parameters and are not changes)."""
    seen = []

    def cb(ev):
        if ev.node == node:
            for p in ev.changed_parameters:
                v = parameter_value_to_python(p.value)
                seen.append((p.name, list(v) if not isinstance(v, (str, bool, int, float)) else v))

    sub = ros.node.create_subscription(ParameterEvent, "/parameter_events", cb, qos_profile_parameter_events)
    return seen, sub


def wait_matched(ros, sub, n, what, procs=()):
    """/parameter_events is volatile: be matched to the publishers before changing anything."""
    ros.wait_for(lambda: sub.get_publisher_count() >= n, DISCOVERY, what, procs=procs)


def refused(r, *fragments):
    """A refused `ros2 param set`: exit 0 (ros2cli's convention), 'Setting parameter failed: <reason>'."""
    assert r.rc == 0 and "Set parameter successful" not in r.out, r
    m = re.search(r"Setting parameter failed: (.+)", r.err)
    assert m, f"no reason given:\n{r}"
    for f in fragments:
        assert f in m.group(1), (f, r)
    return m.group(1).strip()


def test_param_list_get_set_and_events(launch, ros, ros2):
    plant, ctrl = launch_pair(launch)
    events, sub = param_events(ros)
    # our own node publishes /parameter_events too: 1 + plant + controller
    wait_matched(ros, sub, 3, "the fjr nodes' /parameter_events publishers", procs=[plant, ctrl])
    lst, kp, cm, rate_set, bad_set = ros2.run_many(
        ["param", "list", CTRL], ["param", "get", CTRL, "gains.k_p"], ["param", "get", CTRL, "clock_mode"],
        ["param", "set", CTRL, "control_rate", "500.0"], ["param", "set", CTRL, "gains.k_p", "[10.0, -1.0]"])
    names = [l.strip() for l in ok(lst).out.splitlines()]
    for n in ("control_rate", "clock_mode", "use_sim_time", "gains.k_p", "gains.k_d", "desired_position",
              "force_region.radius", "mode.compliance_below", "mode.vibration_suppression_above", "state_timeout",
              "torque_limit.max", "law"):
        assert n in names, (n, lst)
    assert parse_param_get(kp) == [10.0, 10.0], kp
    assert parse_param_get(cm) == "realtime", cm
    # structural (read-only while running) and invalid: refused, with the reason
    reason = refused(rate_set, "control_rate")
    sys.stderr.write(f"\n[control_rate refusal] {reason}\n")
    refused(bad_set, "parameter 'gains.k_p[1]' = -1.0: must be finite and > 0")

    ok_set = ros2.run("param", "set", CTRL, "gains.k_p", "[12.0, 12.5]")
    assert ok(ok_set).out.strip() == "Set parameter successful", ok_set
    kp2, rate = ros2.run_many(["param", "get", CTRL, "gains.k_p"], ["param", "get", CTRL, "control_rate"])
    assert parse_param_get(kp2) == [12.0, 12.5], kp2
    assert parse_param_get(rate) == 1000.0, rate

    # /parameter_events: the accepted change, from the node's FQN, with its new value; nothing for the
    # refused ones (they came first: any event they caused would have arrived before this one).
    ros.wait_for(lambda: ("gains.k_p", [12.0, 12.5]) in events, DISCOVERY,
                 lambda: f"the gains.k_p change on /parameter_events (seen {events})")
    assert events == [("gains.k_p", [12.0, 12.5])], events
    alive(plant, ctrl)


def test_param_describe(launch, ros2):
    """Descriptors as a Jazzy node gives them: description with the unit, type, ranges, read_only."""
    plant, ctrl = launch_pair(launch)
    r = ok(ros2.run("param", "describe", CTRL, "gains.k_p", "control_rate", "mode.compliance_below",
                    "diagnostics_period", "law"))
    d = parse_describe(r.out)
    assert set(d) == {"gains.k_p", "control_rate", "mode.compliance_below", "diagnostics_period", "law"}, r
    assert {k: v.get("type") for k, v in d.items()} == {
        "gains.k_p": "double array", "control_rate": "double", "mode.compliance_below": "double",
        "diagnostics_period": "double", "law": "string"}, r
    for name, v in d.items():
        desc = v.get("description", "")
        assert desc and "not implemented" not in desc and "missing" not in desc, (name, r)
    assert "Eq.(9)" in d["gains.k_p"]["description"] and "N·m" in d["gains.k_p"]["description"], r
    assert "Hz" in d["control_rate"]["description"], r
    # structural parameters are read-only while the node runs; runtime ones are not
    assert d["control_rate"]["read_only"] and d["law"]["read_only"], r
    assert not d["gains.k_p"]["read_only"] and not d["mode.compliance_below"]["read_only"], r
    assert not d["diagnostics_period"]["read_only"], r
    # floating point ranges where the rule is a closed range
    assert (d["control_rate"].get("min"), d["control_rate"].get("max")) == (1.0, 100000.0), r
    assert (d["mode.compliance_below"].get("min"), d["mode.compliance_below"].get("max")) == (0.0, 1.0), r
    assert (d["diagnostics_period"].get("min"), d["diagnostics_period"].get("max")) == (0.01, 3600.0), r
    alive(plant, ctrl)


def test_param_dump_loads_back_into_fjr(launch, ros2, tmp_path):
    plant, ctrl = launch_pair(launch)
    ok(ros2.run("param", "set", CTRL, "gains.k_d", "[2.5, 3.5]"))
    lst, dump = ros2.run_many(["param", "list", CTRL], ["param", "dump", CTRL])
    doc = yaml.safe_load(ok(dump).out)
    assert list(doc) == [CTRL] and list(doc[CTRL]) == ["ros__parameters"], dump
    params = flatten(doc[CTRL]["ros__parameters"])
    assert sorted(params) == [l.strip() for l in ok(lst).out.splitlines()], "dump and list disagree"
    assert params["gains.k_d"] == [2.5, 3.5] and params["gains.k_p"] == [10.0, 10.0], params
    assert params["control_rate"] == 1000.0 and params["clock_mode"] == "realtime", params
    assert params["desired_position"] == list(Q_D), params
    dumped = tmp_path / "controller_dump.yaml"
    dumped.write_text(dump.out)

    # fjr loads the dump back: a fresh controller started from it alone has the dumped values
    assert ctrl.stop() == 0, ctrl.stderr()[-3000:]
    ctrl2 = launch("controller", params_files=(dumped,), name="controller_from_dump")
    again = ok(ros2.run("param", "dump", CTRL))
    assert yaml.safe_load(again.out) == doc, f"the node started from the dump dumps differently:\n{again}"
    alive(plant, ctrl2)


def write_params(path, node, params):
    path.write_text(yaml.safe_dump({node: {"ros__parameters": params}}))
    return path


def rclpy_values(ros, client, names):
    got = ros.spin_until_future(client.get_parameters(names), DISCOVERY, f"get {names}").values
    return {n: (lambda v: list(v) if not isinstance(v, (str, bool, int, float)) else v)(parameter_value_to_python(v))
            for n, v in zip(names, got)}


def test_param_load_runtime_and_atomic(launch, ros, ros2, tmp_path):
    """`ros2 param load` at runtime: a file of valid runtime changes is applied; a file that also holds a
    structural change or an invalid value applies none of it. `ros2 param load` has no --atomic flag:
    it calls set_parameters (one result per parameter). rclcpp's set_parameters service sets the
    parameters one by one (the valid ones would be applied); fjr's applies a request all or nothing
    (and says so in each result), which is what is asserted here. set_parameters_atomically (rclpy's
    load_parameter_file_atomically) is all or nothing in ROS 2 as in fjr. (Values are read back with
    rclpy here: `ros2 param get` is covered above and costs seconds per call.)"""
    plant, ctrl = launch_pair(launch)
    events, sub = param_events(ros)
    client = AsyncParameterClient(ros.node, CTRL)
    assert client.wait_for_services(timeout_sec=DISCOVERY), "controller parameter services"
    wait_matched(ros, sub, 3, "the fjr nodes' /parameter_events publishers", procs=[plant, ctrl])
    names = ["gains.k_d", "gains.k_p", "force_region.kappa", "control_rate"]

    good = write_params(tmp_path / "good.yaml", CTRL, {"gains": {"k_d": [2.5, 2.5]}, "force_region": {"kappa": 12.0}})
    r = ok(ros2.run("param", "load", CTRL, good, "--timeout", "10"))
    assert "Set parameter gains.k_d successful" in r.out and "Set parameter force_region.kappa successful" in r.out, r
    assert "failed" not in r.out + r.err, r
    after_good = {"gains.k_d": [2.5, 2.5], "gains.k_p": [10.0, 10.0], "force_region.kappa": 12.0, "control_rate": 1000.0}
    assert rclpy_values(ros, client, names) == after_good

    # A file with a structural change and an invalid value next to a valid change: none of it is
    # applied, and `ros2 param load` prints each parameter's refusal with its reason.
    mixed = write_params(tmp_path / "mixed.yaml", CTRL, {
        "gains": {"k_d": [3.0, 3.0], "k_p": [1.0, -1.0]}, "control_rate": 500.0})
    r = ok(ros2.run("param", "load", CTRL, mixed, "--timeout", "10"))
    assert "successful" not in r.out, r
    assert re.search(r"Set parameter gains.k_p failed: .*gains.k_p\[1\]' = -1.0: must be finite and > 0", r.err), r
    assert re.search(r"Set parameter control_rate failed: .*control_rate", r.err), r
    assert re.search(r"Set parameter gains.k_d failed: .+", r.err), r
    sys.stderr.write(f"\n[param load, mixed file]\n{r.err}")
    assert rclpy_values(ros, client, names) == after_good

    # atomically: a file with a structural change, and one with an invalid value, apply nothing
    for name, params in (
            ("structural", {"force_region": {"kappa": 15.0}, "gains": {"k_d": [4.0, 4.0]}, "control_rate": 500.0}),
            ("invalid", {"force_region": {"kappa": 15.0}, "gains": {"k_d": [4.0, 4.0], "k_p": [1.0, -1.0]}})):
        f = write_params(tmp_path / f"atomic_{name}.yaml", CTRL, params)
        res = ros.spin_until_future(client.load_parameter_file_atomically(str(f)), DISCOVERY, f"atomic {name}")
        assert not res.result.successful and res.result.reason, (name, res)
    assert rclpy_values(ros, client, names) == after_good

    # and a valid atomic load applies everything at once
    f = write_params(tmp_path / "atomic_ok.yaml", CTRL, {"force_region": {"kappa": 16.0}, "gains": {"k_d": [4.0, 4.0]}})
    res = ros.spin_until_future(client.load_parameter_file_atomically(str(f)), DISCOVERY, "atomic ok")
    assert res.result.successful, res
    assert rclpy_values(ros, client, names) == after_good | {"gains.k_d": [4.0, 4.0], "force_region.kappa": 16.0}

    # /parameter_events: every accepted change, nothing refused
    ros.wait_for(lambda: ("force_region.kappa", 16.0) in events and ("gains.k_d", [4.0, 4.0]) in events, DISCOVERY,
                 lambda: f"the atomic load on /parameter_events (seen {events})")
    assert sorted(events) == sorted([("gains.k_d", [2.5, 2.5]), ("force_region.kappa", 12.0),
                                     ("gains.k_d", [4.0, 4.0]), ("force_region.kappa", 16.0)]), events
    alive(plant, ctrl)
