"""fjr as the ROS 2 package `fjr` in a colcon install space: `ros2 pkg`, `ros2 run`, `ros2 launch`.

scripts/colcon-build (run outside the network namespace, before this suite) builds the install space;
its location is $FJR_COLCON_INSTALL (default <repo>/target/colcon_ws/install). Every command here runs
the way a Jazzy user's terminal does: a bash that has sourced `install/setup.bash`, with the venv's bin
on PATH for `ros2`. There is no ROS installation here: the ROS 2 wheels in this venv are their own ament
prefix (`<venv>/share/ament_index`), so the underlay that `source /opt/ros/jazzy/setup.bash` would set
is AMENT_PREFIX_PATH=<venv> (launch needs it: the XML and YAML front ends find their grammar through the
ament index). Commands run in their own session, from the test's temporary directory (so nothing is
found through the repository), and their whole process group is killed at teardown; `ros2` verbs that
can use the daemon get `--no-daemon`.
"""
import csv
import json
import math
import os
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import yaml
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from conftest import CONFIG, MODE_CODES, Q_D, REPO, Ros, parse_state

# `ros2 pkg`, `ros2 run`, `ros2 launch` of the venv (the ros2-jazzy-cli wheels; their ament prefix
# is the underlay here).
pytestmark = pytest.mark.requires_ros2(venv=True)

INSTALL = Path(os.environ.get("FJR_COLCON_INSTALL", REPO / "target" / "colcon_ws" / "install"))
VENV_BIN = Path(sys.executable).parent
EXECUTABLES = {"fjr", "fjr_plant_node", "fjr_controller_node"}
LAUNCH_FILES = ("paper.launch.py", "paper.launch.xml", "paper.launch.yaml")
# What `source /opt/ros/jazzy/setup.bash` would provide, here from the venv's ROS 2 wheels.
UNDERLAY = {"AMENT_PREFIX_PATH": sys.prefix, "ROS_DISTRO": "jazzy", "ROS_VERSION": "2", "ROS_PYTHON_VERSION": "3"}
# Whatever the calling environment had sourced must not leak in.
SCRUB = ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "CMAKE_PREFIX_PATH", "PYTHONPATH", "ROS_DISTRO", "ROS_VERSION",
         "ROS_PYTHON_VERSION")
NODE_LINE = re.compile(r"^\[(fjr_plant_node|fjr_controller_node)-\d+\] (.*)$", re.M)
CMD_TIMEOUT = 90.0    # a hung command fails its test instead of hanging the suite
STOP_TIMEOUT = 20.0   # from the signal until every process of the group is gone


@pytest.fixture(scope="module", autouse=True)
def install_space():
    missing = [p for p in [INSTALL / "setup.bash"] + [INSTALL / "fjr" / "lib" / "fjr" / e for e in EXECUTABLES]
               if not p.is_file()]
    if missing:
        pytest.fail(f"no colcon install space of fjr at {INSTALL} (missing {', '.join(map(str, missing))}): run "
                    f"scripts/colcon-build outside the network namespace first, or set FJR_COLCON_INSTALL",
                    pytrace=False)
    if not (VENV_BIN / "ros2").is_file():
        pytest.fail(f"no `ros2` in {VENV_BIN}: install the ROS 2 command line tools into {VENV_BIN.parent} "
                    f"(shared/tools/ros2-cli-install)",
                    pytrace=False)


def sourced(cmd, underlay=True):
    """argv of a bash that sources the install space and then execs `cmd` (a shell command line)."""
    steps = [f"export {k}={shlex.quote(v)}" for k, v in UNDERLAY.items()] if underlay else []
    steps += [f"source {shlex.quote(str(INSTALL / 'setup.bash'))}",
              f"export PATH={shlex.quote(str(VENV_BIN))}:\"$PATH\"",
              f"exec {cmd}"]
    return ["bash", "-c", " && ".join(steps)]


def clean_env(env):
    e = {k: v for k, v in env.items() if k not in SCRUB}
    e["PYTHONUNBUFFERED"] = "1"
    return e


def _filtered(text, limit=6000):
    """The last whole lines of `text` within `limit` characters (udp_sender noise dropped), saying how
    many earlier lines are left out: a report must not read as if the process had said nothing
    before its first line shown."""
    lines = [l for l in text.splitlines() if "udp_sender" not in l]
    kept, size = [], 0
    for line in reversed(lines):
        size += len(line) + 1
        if size > limit and kept:
            break
        kept.append(line)
    cut = len(lines) - len(kept)
    return (f"[... {cut} earlier lines not shown ...]\n" if cut else "") + "\n".join(reversed(kept))


def group_alive(pgid):
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


def group_argvs(pgid):
    """argv of every process of a process group."""
    pids = subprocess.run(["ps", "-o", "pid=", "-g", str(pgid)], capture_output=True, text=True).stdout.split()
    argvs = []
    for pid in pids:
        try:
            argvs.append(Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")[:-1])
        except OSError:
            pass
    return argvs


class Session:
    """One sourced command line in its own session (process group = its pid), output in files."""

    def __init__(self, name, cmd, env, logdir, underlay=True):
        self.name = name
        self.cmd = cmd
        self.out_path, self.err_path = logdir / f"{name}.stdout", logdir / f"{name}.stderr"
        with open(self.out_path, "wb") as out, open(self.err_path, "wb") as err:
            self.popen = subprocess.Popen(sourced(cmd, underlay), env=clean_env(env), stdin=subprocess.DEVNULL,
                                          stdout=out, stderr=err, cwd=logdir, start_new_session=True)
        self.pgid = self.popen.pid

    def stdout(self):
        return self.out_path.read_text(errors="replace")

    def stderr(self):
        return self.err_path.read_text(errors="replace")

    def output(self):
        return self.stdout() + self.stderr()

    def alive(self):
        return self.popen.poll() is None

    def signal(self, sig):
        try:
            os.killpg(self.pgid, sig)
        except ProcessLookupError:
            pass

    def wait_gone(self, timeout=STOP_TIMEOUT):
        """Waits until the leader has exited and no process of its group is left; returns its exit code."""
        end = time.monotonic() + timeout
        try:
            rc = self.popen.wait(max(0.0, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            pytest.fail(f"{self.name} still running {timeout} s after the signal:\n{self.report()}", pytrace=False)
        while group_alive(self.pgid):
            if time.monotonic() > end:
                pytest.fail(f"{self.name} exited ({rc}) but processes of its group outlived it:\n"
                            + subprocess.run(["ps", "-o", "pid,stat,args", "-g", str(self.pgid)],
                                             capture_output=True, text=True).stdout, pytrace=False)
            time.sleep(0.05)
        return rc

    def kill(self):
        self.signal(signal.SIGKILL)
        try:
            self.popen.wait(10)
        except subprocess.TimeoutExpired:
            pass

    def report(self):
        return (f"===== {self.name}: {self.cmd} (exit {self.popen.poll()}) =====\n{_filtered(self.stderr())}\n"
                f"----- stdout -----\n{_filtered(self.stdout())}")


@pytest.fixture
def sessions(ros_env, tmp_path, request):
    started = []

    def start(name, cmd, underlay=True):
        s = Session(name, cmd, ros_env, tmp_path, underlay)
        started.append(s)
        return s

    yield start
    failed = getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed
    snapshots = {}
    if failed:  # what the processes were doing when the test gave up, before they are stopped
        for s in started:
            snapshots[s.name] = subprocess.run(["ps", "-o", "pid,stat,wchan:24,etime,args", "-g", str(s.pgid)],
                                               capture_output=True, text=True).stdout
    leftovers = [s for s in started if group_alive(s.pgid)]
    for s in leftovers:
        s.signal(signal.SIGINT)
    end = time.monotonic() + 10
    for s in leftovers:
        while group_alive(s.pgid) and time.monotonic() < end:
            s.popen.poll()
            time.sleep(0.05)
        if group_alive(s.pgid):
            s.kill()
    if failed:
        for s in started:
            sys.stderr.write(f"\n{s.report()}\n----- processes at failure -----\n{snapshots.get(s.name, '')}\n")


def run(cmd, env=None, underlay=True, timeout=CMD_TIMEOUT, cwd=None):
    """Runs a sourced command to completion (in its own session, killed on timeout)."""
    p = subprocess.Popen(sourced(cmd, underlay), env=clean_env(env or os.environ), stdin=subprocess.DEVNULL,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd or tempfile.gettempdir(),
                         start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"`{cmd}` did not finish in {timeout} s:\n{out}\n{err}", pytrace=False)
    return subprocess.CompletedProcess(cmd, p.returncode, out, err)


def ok(cmd, **kw):
    r = run(cmd, **kw)
    assert r.returncode == 0, f"`{cmd}` exited {r.returncode}:\n{r.stdout}\n{r.stderr}"
    return r.stdout


@pytest.fixture(scope="module")
def share():
    """share/fjr as the ament index of the sourced environment has it."""
    out = ok("python -c \"from ament_index_python.packages import get_package_share_directory as g; "
             "print(g('fjr'))\"")
    path = Path(out.strip())
    assert path.resolve() == (INSTALL / "fjr" / "share" / "fjr").resolve(), out
    return path


def param_get(node, name, env, deadline=45.0):
    """`ros2 param get` until the node answers (a discovery miss is retried until the deadline)."""
    end = time.monotonic() + deadline
    while True:
        r = run(f"ros2 param get --no-daemon --timeout 10 {node} {name}", env=env)
        if r.returncode == 0:
            return r.stdout.strip()
        if time.monotonic() > end:
            pytest.fail(f"ros2 param get {node} {name}: exit {r.returncode}\n{r.stdout}\n{r.stderr}", pytrace=False)


def node_lines(text):
    return NODE_LINE.findall(text)


def q_error(msg):
    return math.hypot(msg.position[0] - Q_D[0], msg.position[1] - Q_D[1])


class Latest:
    def __init__(self):
        self.msg, self.count = None, 0

    def __call__(self, msg):
        self.msg, self.count = msg, self.count + 1


def node_list(env, want, deadline=30.0):
    """`ros2 node list` until it shows every node in `want` (a discovery miss is retried)."""
    end = time.monotonic() + deadline
    while True:
        r = run("ros2 node list --no-daemon --spin-time 2", env=env)
        if r.returncode == 0 and want <= set(r.stdout.split()):
            return set(r.stdout.split())
        if time.monotonic() > end:
            pytest.fail(f"`ros2 node list` did not show {sorted(want)} within {deadline} s:\n{r.stdout}\n{r.stderr}",
                        pytrace=False)


def wait_for_loop(ros, env, ns, procs, keep=False):
    """The arm moving, as an rclpy subscriber of joint_states sees it: states from the plant answered
    by the controller (until the first torque command the plant holds the motors, q stays 0); then
    both nodes in the graph, as `ros2 node list` shows it.

    (Not the test's own rclpy graph: an rclpy participant that exists before `ros2 launch` starts
    the nodes misses their ros_discovery_info now and then (about 1 launch in 10 here, with the nodes
    of 2249f07 as with later ones) and never lists them, though data flows; a new participant sees
    them.) Unless `keep`, the joint_states subscription is gone again on return: a reader that is
    not spun (while a `ros2` command runs) would stop acknowledging and make the plant replace its
    writer."""
    js = Latest()
    sub = ros.node.create_subscription(JointState, ("" if ns == "/" else ns) + "/joint_states", js, 10)
    ros.wait_for(lambda: js.msg is not None and max(abs(q) for q in js.msg.position) > 0.05, 45,
                 lambda: f"joint_states showing the arm move (last: {js.msg and list(js.msg.position)})", procs)
    if not keep:
        ros.node.destroy_subscription(sub)
    prefix = "" if ns == "/" else ns
    node_list(env, {f"{prefix}/fjr_plant_node", f"{prefix}/fjr_controller_node"})
    return js


def get_params(env, node, names, deadline=45.0):
    """The parameters' values from `ros2 param dump` (a new participant: see the README's known limits on
    rclpy participants that exist before the nodes start; a discovery miss is retried until the deadline)."""
    end = time.monotonic() + deadline
    while True:
        r = run(f"ros2 param dump --no-daemon {node}", env=env)
        if r.returncode == 0:
            dumped = yaml.safe_load(r.stdout)
            values = next(iter(dumped.values()))["ros__parameters"]
            flat = {}

            def walk(prefix, d):
                for k, v in d.items():
                    if isinstance(v, dict):
                        walk(f"{prefix}{k}.", v)
                    else:
                        flat[prefix + k] = v
            walk("", values)
            return {n: flat[n] for n in names}
        if time.monotonic() > end:
            pytest.fail(f"ros2 param dump {node}: exit {r.returncode}\n{r.stdout}\n{r.stderr}", pytrace=False)


def stop_launch(launch, ctrl_c, summaries=True):
    """Stops a `ros2 launch` with SIGINT and checks that it and both nodes stopped cleanly.

    ctrl_c: SIGINT to the whole process group, as a terminal's Ctrl-C (the nodes get it directly and
    from launch); otherwise `kill -INT` to the launch process only, which forwards it to the nodes.
    summaries: the nodes log at info, so their stop summaries (info lines) are expected."""
    if ctrl_c:
        launch.signal(signal.SIGINT)
    else:
        launch.popen.send_signal(signal.SIGINT)
    assert launch.wait_gone() == 0, launch.report()
    out = launch.output()
    if summaries:  # each node's own summary, logged once its loop has stopped and before it exits 0
        assert "[fjr_plant_node]: stopped at t = " in out, launch.report()
        assert "[fjr_controller_node]: stopped after answering " in out, launch.report()
    for node in ("fjr_plant_node", "fjr_controller_node"):
        m = re.search(rf"\[\w+\] \[{node}-\d+\]: process has (finished cleanly|died) \[pid (\d+)(?:, exit code (-?\d+))?",
                      out)
        assert m, launch.report()
        if m[1] == "died":
            # With Ctrl-C a node can exit before launch forwards its own SIGINT; CPython 3.11's
            # Popen.send_signal() then polls, reaps the child behind asyncio's child watcher, and
            # launch reports the exit code as 255 ("Unknown child process pid N, will report
            # returncode 255"). Any other death is a failure.
            assert ctrl_c and m[3] == "255" and f"Unknown child process pid {m[2]}, will report returncode 255" in out, \
                launch.report()
    return out


# ---------------------------------------------------------------------------------------------- install

def test_setup_bash_sets_the_prefixes_without_a_ros_installation():
    show = 'bash -c \'printf "%s\\n" "$AMENT_PREFIX_PATH" "$COLCON_PREFIX_PATH" "$(command -v ros2)"\''
    ament, colcon, ros2 = ok(show, underlay=False).splitlines()
    assert [Path(p).resolve() for p in ament.split(":")] == [(INSTALL / "fjr").resolve()]
    assert Path(colcon).resolve() == INSTALL.resolve()
    assert Path(ros2) == VENV_BIN / "ros2"
    ament, _, _ = ok(show).splitlines()
    assert [Path(p).resolve() for p in ament.split(":")] == [(INSTALL / "fjr").resolve(), Path(sys.prefix).resolve()]


def test_ros2_pkg_finds_fjr_and_its_executables():
    assert Path(ok("ros2 pkg prefix fjr").strip()).resolve() == (INSTALL / "fjr").resolve()
    assert set(ok("ros2 pkg executables fjr").splitlines()) == {f"fjr {e}" for e in EXECUTABLES}
    assert "fjr" in ok("ros2 pkg list").split()
    assert ok("ros2 pkg xml fjr --tag version").strip() == "0.1.0"


def test_config_and_launch_files_are_installed_in_share(share):
    for rel in ["config/paper.yaml", *(str(p.relative_to(REPO)) for p in (CONFIG / "scenarios").glob("*.yaml")),
                *(f"launch/{f}" for f in LAUNCH_FILES), "package.xml"]:
        installed = share / rel
        assert installed.is_file(), f"{rel} not installed in {share}"
        assert installed.read_bytes() == (REPO / rel).read_bytes(), \
            f"{installed} differs from {REPO / rel}: the install space is stale, run scripts/colcon-build"
    # cargo-ament-build's copy of the sources: the manifest, the lock file and src/, never target/ or .venv/
    assert sorted(p.name for p in (share / "rust").iterdir()) == ["Cargo.lock", "Cargo.toml", "src"]
    assert sorted(p.name for p in (INSTALL / "fjr" / "lib" / "fjr").iterdir()) == sorted(EXECUTABLES)


def test_launch_files_declare_the_same_arguments():
    shown = {}
    for f in LAUNCH_FILES:
        text = ok(f"ros2 launch fjr {f} --show-args")
        shown[f] = dict(re.findall(r"^    '(\w+)':\n(?:.*\n)*?        \(default: (.*)\)$", text, re.M))
    want = {"namespace": "''", "overlay": "''", "clock_mode": "'realtime'", "use_sim_time": "'false'",
            "log_level": "'info'"}
    for f, args in shown.items():
        assert set(args) == set(want) | {"params_file"}, f"{f}: {args}"
        assert {k: v for k, v in args.items() if k != "params_file"} == want, f"{f}: {args}"
        assert "config/paper.yaml" in args["params_file"], f"{f}: {args}"


# ------------------------------------------------------------------------------------------------ ros2 run

def test_ros2_run_fjr_sim_writes_the_csv(share, tmp_path):
    out = ok(f"ros2 run fjr fjr sim --params-file {share}/config/paper.yaml --duration 1 "
             f"--csv {tmp_path}/run.csv --metrics-json {tmp_path}/run.json", cwd=tmp_path)
    assert "final" in out, out
    rows = list(csv.DictReader(open(tmp_path / "run.csv")))
    assert len(rows) == 1000, len(rows)  # one per 1 ms control period
    assert float(rows[0]["t"]) == 0.0 and math.isclose(float(rows[-1]["t"]), 0.999)
    # the paper's regulation towards q_d = (π/4, π/6) from q = 0
    first, last = rows[0], rows[-1]
    assert float(first["q1"]) == 0.0 and 0.1 < float(last["q1"]) < Q_D[0] + 0.2, last
    assert float(last["qd1"]) == pytest.approx(Q_D[0]) and float(last["qd2"]) == pytest.approx(Q_D[1])
    assert json.loads((tmp_path / "run.json").read_text())


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_ros2_run_nodes_close_the_loop_and_stop_on_a_signal(sessions, ros, ros_env, share, sig):
    paper = f"{share}/config/paper.yaml"
    plant = sessions("plant", f"ros2 run fjr fjr_plant_node --ros-args --params-file {paper}")
    ctrl = sessions("controller", f"ros2 run fjr fjr_controller_node --ros-args --params-file {paper}")
    wait_for_loop(ros, ros_env, "/", [plant, ctrl])
    # `ros2 run` spawns the node as its child, in its process group: a terminal's Ctrl-C (SIGINT) or a
    # `kill -TERM -PGID` reaches both.
    for s in (plant, ctrl):
        s.signal(sig)
    rcs = [s.wait_gone() for s in (plant, ctrl)]
    # the nodes' own clean-stop summaries
    assert "[fjr_plant_node]: stopped at t = " in plant.output(), plant.report()
    assert "[fjr_controller_node]: stopped after answering " in ctrl.output(), ctrl.report()
    if sig == signal.SIGINT:
        # ros2run waits for its child on KeyboardInterrupt and returns the child's exit code
        assert rcs == [0, 0], [plant.report(), ctrl.report()]
    else:
        # ros2run (0.32.2) has no SIGTERM handler: it dies of the signal while its child stops cleanly
        assert all(rc in (0, -signal.SIGTERM) for rc in rcs), rcs


# --------------------------------------------------------------------------------------------- ros2 launch

def test_launch_py_runs_the_papers_compliance_scenario(sessions, ros_env, domain_id):
    launch = sessions("launch", "ros2 launch fjr paper.launch.py")
    # The test's rclpy participant joins once the loop runs, as the README's known limits advise: a
    # Fast DDS participant that exists before the nodes now and then never gets the samples of one
    # of their writers (a full .ci/run here, 2026-12-24: no fjr/controller/state for 8.2 s, until
    # the controller's 8192-sample window filled and it replaced the writer). The push is at 7 s.
    end = time.monotonic() + 45
    while "running (t = " not in launch.output():
        assert launch.alive() and time.monotonic() < end, launch.report()
        time.sleep(0.05)
    ros = Ros(domain_id)
    try:
        launch_py_scenario(launch, ros, ros_env)
    finally:
        ros.shutdown()


def launch_py_scenario(launch, ros, ros_env):
    # The mode as fjr/controller/state reports it, every period: the first mode is the one of the
    # first state this participant gets.
    modes = []

    def on_state(msg):
        mode = MODE_CODES[int(parse_state(msg)["mode"][0])]
        if not modes or modes[-1] != mode:
            modes.append(mode)

    ros.node.create_subscription(Float64MultiArray, "/fjr/controller/state", on_state, 10)
    js = wait_for_loop(ros, ros_env, "/", [launch], keep=True)
    # the push at scenario time 7 s–8.5 s: compliance, then position control again
    ros.wait_for(lambda: "compliance" in modes, 60, lambda: f"mode compliance (modes so far: {modes})", [launch])
    ros.wait_for(lambda: "vibration_suppression" in modes[modes.index("compliance"):], 30,
                 lambda: f"mode vibration_suppression after compliance (modes: {modes})", [launch])
    assert modes[0] == "vibration_suppression", modes
    ros.wait_for(lambda: q_error(js.msg) < 0.02, 30,
                 lambda: f"q within 0.02 rad of q_d again (q = {list(js.msg.position)})", [launch])
    out = stop_launch(launch, ctrl_c=True)
    # default log level: the nodes' INFO lines are there
    assert any(line.startswith("[INFO]") and "realtime mode at 1000 Hz" in line
               for _, line in node_lines(out)), launch.report()


@pytest.mark.parametrize("variant", ["paper.launch.xml", "paper.launch.yaml"])
def test_launch_frontends_namespace_lockstep_and_overlay(sessions, ros, ros_env, share, variant):
    launch = sessions("launch", f"ros2 launch fjr {variant} namespace:=/robot1 clock_mode:=lockstep "
                                f"overlay:={share}/config/scenarios/no_s.yaml")
    wait_for_loop(ros, ros_env, "/robot1", [launch])
    clock = []
    clock_sub = ros.node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                             10)
    ros.wait_for(lambda: len(clock) >= 2 and clock[-1] > clock[0], 30, f"/clock advancing ({clock[-3:]})", [launch])
    ros.node.destroy_subscription(clock_sub)
    # clock_mode:=lockstep (a launch argument) beats paper.yaml's `clock_mode: realtime` in both nodes
    for node in ("/robot1/fjr_plant_node", "/robot1/fjr_controller_node"):
        assert param_get(node, "clock_mode", ros_env) == "String value is: lockstep"
    # the overlay (no_s.yaml) was applied after params_file (paper.yaml, whose push it removes)
    plant = get_params(ros_env, "/robot1/fjr_plant_node", ["force_events.start", "model.link_mass", "use_sim_time"])
    assert plant == {"force_events.start": [], "model.link_mass": [2.0, 2.0], "use_sim_time": False}, plant
    ctrl = get_params(ros_env, "/robot1/fjr_controller_node", ["law", "use_sim_time"])
    assert ctrl == {"law": "unified_no_s", "use_sim_time": False}, ctrl
    stop_launch(launch, ctrl_c=True)


@pytest.mark.parametrize("variant", LAUNCH_FILES)
def test_launch_log_level_warn_hides_info_and_no_overlay_is_no_file(sessions, ros, ros_env, variant):
    launch = sessions("launch", f"ros2 launch fjr {variant} log_level:=warn")
    wait_for_loop(ros, ros_env, "/", [launch])
    # params_file alone (the empty overlay adds no file): paper.yaml's push is scheduled
    assert get_params(ros_env, "/fjr_plant_node", ["force_events.start"]) == {"force_events.start": [7.0]}
    out = stop_launch(launch, ctrl_c=False, summaries=False)
    lines = node_lines(out)
    assert not [l for l in lines if l[1].startswith("[INFO]")], launch.report()
    assert "Parameter file path is not a file" not in out, launch.report()


def test_launch_log_level_debug_reaches_both_nodes(sessions, ros, ros_env):
    # fjr's crates log nothing below info, so at debug their output is that of info (the DDS stack
    # stays filtered); what debug changes is the logger's level, which each node gets on its command line.
    launch = sessions("launch", "ros2 launch fjr paper.launch.py log_level:=debug")
    wait_for_loop(ros, ros_env, "/", [launch])
    argvs = group_argvs(launch.pgid)
    for node in ("fjr_plant_node", "fjr_controller_node"):
        mine = [a for a in argvs if a[0].endswith(f"/lib/fjr/{node}")]
        assert len(mine) == 1, argvs
        assert ["--log-level", "debug"] in [mine[0][i:i + 2] for i in range(len(mine[0]))], mine
    out = stop_launch(launch, ctrl_c=False)
    assert any(line.startswith("[INFO]") for _, line in node_lines(out)), launch.report()


@pytest.mark.parametrize("variant", LAUNCH_FILES)
def test_launch_shuts_down_when_a_node_fails(sessions, tmp_path, variant):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**/fjr_plant_node:\n  ros__parameters:\n    integration:\n      substeps: 0\n")
    launch = sessions("launch", f"ros2 launch fjr {variant} overlay:={bad}")
    launch.wait_gone(60)  # by itself: the plant exits 2, on_exit shuts the launch down (exit code 0, as launch does)
    out = launch.output()
    assert "parameter 'integration.substeps' = 0: must be an integer >= 1" in out, launch.report()
    assert re.search(r"\[ERROR\] \[fjr_plant_node-\d+\]: process has died \[pid \d+, exit code 2", out), \
        launch.report()


@pytest.mark.parametrize("variant", LAUNCH_FILES)
def test_launch_refuses_a_missing_params_file(sessions, tmp_path, variant):
    missing = tmp_path / "missing.yaml"
    launch = sessions("launch", f"ros2 launch fjr {variant} overlay:={missing}")
    assert launch.wait_gone(60) != 0, launch.report()
    out = launch.output()
    assert "process started" not in out, launch.report()
    if variant.endswith(".py"):  # the front ends leave it to launch_ros, whose message is an empty AssertionError
        assert f"overlay:={missing}: no such file" in out, launch.report()


def node_said(text, node, what):
    """Whether `node`'s own output (its `[node-N] ` lines in launch's output) contains `what`."""
    return any(n == node and what in line for n, line in node_lines(text))


@pytest.mark.parametrize("variant", LAUNCH_FILES)
def test_launch_secured_passes_the_keystore_and_the_enclaves(sessions, domain_id, tmp_path, variant):
    """SROS2 through `ros2 launch` of each front end: the keystore from the environment, each node in
    the enclave the launch file gives it (--enclave /fjr/<node>); the pair closes its loop secured: the plant's first
    command arrives (its line `/fjr_plant_node: running (t = `; fjr's node lines are
    `[fjr_ros::logging]: <fqn>: ...`, not rclcpp's `[<node>]: ...`), and its stop summary counts
    commands."""
    from test_security import make_keystore
    ks = make_keystore(tmp_path / "keystore", domain_id)
    launch = sessions("launch", f"env ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce "
                                f"ROS_SECURITY_KEYSTORE={ks} ros2 launch fjr {variant}")
    want = (("fjr_plant_node", "SROS2 enclave /fjr/fjr_plant_node"),
            ("fjr_controller_node", "SROS2 enclave /fjr/fjr_controller_node"),
            ("fjr_plant_node", "/fjr_plant_node: running (t = "))
    end = time.monotonic() + 60
    while not all(node_said(launch.output(), *w) for w in want):
        launch.popen.poll()
        assert launch.popen.returncode is None, launch.report()
        assert time.monotonic() < end, \
            f"waiting for {[w for w in want if not node_said(launch.output(), *w)]}: " + launch.report()
        time.sleep(0.1)
    out = stop_launch(launch, ctrl_c=True)
    m = re.search(r"\[fjr_plant_node\]: stopped at t = [0-9.]+ s after \d+ steps \((\d+) commands", out)
    assert m and int(m[1]) > 0, launch.report()
