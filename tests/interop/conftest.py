"""Fixtures for the rclpy interop suite: launch our binaries, an rclpy context per test.

Every test gets its own ROS_DOMAIN_ID (so tests can run in parallel), its own rclpy Context and
node, and a `launch` factory that starts fjr_plant_node / fjr_controller_node as separate
processes. Processes are stopped with SIGTERM at teardown and must exit 0 (clean shutdown is part
of the interface); their stderr is printed when a test fails.

Run inside a loopback-only network namespace (see tests/interop/README.md).
"""
import itertools
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import shutil

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

REPO = Path(__file__).resolve().parents[2]
BIN_DIR = Path(os.environ.get("FJR_BIN_DIR", REPO / "target" / "release"))
CONFIG = REPO / "config"
PAPER = CONFIG / "paper.yaml"
REGULATION = CONFIG / "scenarios" / "regulation.yaml"
EXAMPLES = REPO / "examples"
PYTHON = sys.executable
Q_D = (math.pi / 4, math.pi / 6)

# Distinct domain per test; offset per xdist worker so parallel runs never share a domain.
_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
_base = int(os.environ.get("FJR_TEST_DOMAIN_BASE", "100")) + 20 * int("".join(c for c in _worker if c.isdigit()) or 0)
_domains = itertools.count(_base)

SESSION_START = time.monotonic()

# A suite started in the background by a non-interactive shell inherits SIGINT ignored, and every
# process it starts would too (an ignored signal stays ignored across exec): `ros2 launch` would
# never hear the SIGINT the tests send it. A handler of our own is reset to the default in children.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


# Tests of the `ros2` command (test_ros2_cli.py) and of the colcon install driven through it
# (test_workspace.py) carry the marker `requires_ros2`. Without a `ros2` they are skipped, with the
# reason, unless FJR_REQUIRE_ROS2=1 (set by .ci/run): then they fail.
REQUIRE_ROS2 = os.environ.get("FJR_REQUIRE_ROS2") == "1"
VENV_ROS2 = Path(sys.executable).parent / "ros2"


def ros2_command():
    """The `ros2` a Jazzy user would run: a sourced Jazzy's if ROS_DISTRO=jazzy and it is on PATH,
    else this venv's (the ros2-jazzy-cli wheels, installed by scripts/test-all), else None."""
    if os.environ.get("ROS_DISTRO") == "jazzy":
        found = shutil.which("ros2")
        if found:
            return found
    if VENV_ROS2.is_file() and os.access(VENV_ROS2, os.X_OK):
        return str(VENV_ROS2)
    return None


def pytest_configure(config):
    config.addinivalue_line("markers", "requires_ros2(venv=False): needs the `ros2` command (venv=True: this "
                                       "venv's, the ros2-jazzy-cli wheels); skipped without it unless FJR_REQUIRE_ROS2=1")


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    marker = item.get_closest_marker("requires_ros2")
    if marker is None:
        return
    venv_only = marker.kwargs.get("venv", False)
    if (VENV_ROS2.is_file() if venv_only else ros2_command() is not None):
        return
    where = f"no `ros2` in {VENV_ROS2.parent}" if venv_only else "no `ros2` command"
    reason = (f"{where} (source ROS 2 Jazzy, or let scripts/test-all install the ros2-jazzy-cli wheels: "
              f"FJR_ROS2_CLI_INSTALL)")
    if REQUIRE_ROS2:
        pytest.fail(f"{reason}, and FJR_REQUIRE_ROS2=1 requires it", pytrace=False)
    pytest.skip(reason)


def pytest_sessionfinish(session, exitstatus):
    sys.stderr.write(f"\n[fjr interop] suite run time: {time.monotonic() - SESSION_START:.1f} s\n")


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)


def binary(name):
    p = BIN_DIR / name
    if not p.is_file() or not os.access(p, os.X_OK):
        pytest.fail(
            f"{p} not found: build it with `cargo build --release -p fjr_plant_node -p fjr_controller_node` "
            f"or set FJR_BIN_DIR", pytrace=False)
    return p


@pytest.fixture
def domain_id():
    return next(_domains)


@pytest.fixture
def ros_env(domain_id):
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["PYTHONUNBUFFERED"] = "1"
    return env


class Proc:
    """One launched process, output captured in files (never blocks on a full pipe)."""

    def __init__(self, name, argv, env, logdir):
        self.name = name
        self.argv = argv
        self.out_path = logdir / f"{name}.stdout"
        self.err_path = logdir / f"{name}.stderr"
        self._out = open(self.out_path, "wb")
        self._err = open(self.err_path, "wb")
        self.popen = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=self._out, stderr=self._err,
                                      cwd=REPO)
        self.returncode = None
        self.killed = False

    def stdout(self):
        return self.out_path.read_text(errors="replace")

    def stderr(self):
        return self.err_path.read_text(errors="replace")

    def alive(self):
        return self.popen.poll() is None

    def signal(self, sig):
        """Sends `sig`; a process the test kills (SIGKILL) is not expected to stop cleanly."""
        if sig == signal.SIGKILL:
            self.killed = True
        self.popen.send_signal(sig)

    def stop(self, timeout=10.0):
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
                self.returncode = "killed after SIGTERM timeout"
        if self.returncode is None:
            self.returncode = self.popen.returncode
        self._out.close()
        self._err.close()
        return self.returncode

    def wait(self, timeout):
        self.returncode = self.popen.wait(timeout)
        return self.returncode


def poll_until(poll, cond, timeout, what, procs, last_status=lambda: None, interval=0.02):
    """Calls `poll()` then `cond()` until it holds; fails if one of `procs` exits or after `timeout`
    s (naming `what` and `last_status()`, e.g. the plant's last /diagnostics values)."""
    end = time.monotonic() + timeout
    while True:
        poll()
        if cond():
            return
        for p in procs:
            if not p.alive():
                pytest.fail(f"{p.name} exited ({p.popen.returncode}) while waiting for {what}:\n"
                            + p.stderr()[-3000:], pytrace=False)
        if time.monotonic() > end:
            pytest.fail(f"timed out after {timeout} s waiting for {what}; last plant status: {last_status()}",
                        pytrace=False)
        time.sleep(interval)


def _filtered(text, limit=6000):
    lines = [l for l in text.splitlines() if "udp_sender" not in l]
    s = "\n".join(lines)
    return s[-limit:]


@pytest.fixture
def launch(ros_env, tmp_path, request):
    """launch(kind, *ros_args, name=None, params_files=(PAPER,), params={}, ns=None, remaps={}, prefix=())

    `prefix` runs the process under a wrapper (e.g. `nsenter --net=...`, see twohosts.py)."""
    procs = []

    def _launch(kind, *extra, name=None, params_files=(PAPER,), params=None, ns=None, node_name=None,
                remaps=None, env=None, prefix=()):
        exe = binary({"plant": "fjr_plant_node", "controller": "fjr_controller_node"}.get(kind, kind))
        argv = [*prefix, str(exe), "--ros-args"]
        for f in params_files:
            argv += ["--params-file", str(f)]
        for k, v in (params or {}).items():
            argv += ["-p", f"{k}:={v}"]
        if ns:
            argv += ["-r", f"__ns:={ns}"]
        if node_name:
            argv += ["-r", f"__node:={node_name}"]
        for k, v in (remaps or {}).items():
            argv += ["-r", f"{k}:={v}"]
        argv += list(extra)
        e = dict(ros_env)
        e.update(env or {})
        p = Proc(name or f"{kind}{len(procs)}", argv, e, tmp_path)
        procs.append(p)
        return p

    def _launch_script(name, script, *args, env=None, prefix=()):
        e = dict(ros_env)
        e.update(env or {})
        p = Proc(name, [*prefix, PYTHON, str(script), *args], e, tmp_path)
        procs.append(p)
        return p

    _launch.script = _launch_script
    _launch.procs = procs
    yield _launch
    bad = []
    for p in reversed(procs):
        rc = p.stop()
        if rc not in (0,) and PYTHON not in p.argv and not p.killed:
            bad.append((p, rc))
    failed = getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed
    if failed or bad:
        for p in procs:
            sys.stderr.write(f"\n===== {p.name}: {' '.join(p.argv)} (exit {p.returncode}) =====\n")
            sys.stderr.write(_filtered(p.stderr()) + "\n")
            out = _filtered(p.stdout(), 2000)
            if out:
                sys.stderr.write("----- stdout -----\n" + out + "\n")
    if bad:
        pytest.fail("not a clean stop on SIGTERM: " + ", ".join(f"{p.name} exit {rc}" for p, rc in bad),
                    pytrace=False)


class Ros:
    """An rclpy Context + node + executor for one test."""

    def __init__(self, domain_id, name="fjr_interop_test"):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.extra_nodes = []

    def add_node(self, node):
        self.extra_nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def wait_for(self, cond, timeout, what="condition", procs=()):
        """Spins until cond() is true; fails with `what` after `timeout` s (or when a process died).

        `what` may be a callable, evaluated at failure time, to say what had arrived by then."""
        describe = what if callable(what) else (lambda: what)
        end = time.monotonic() + timeout
        while True:
            if cond():
                return
            for p in procs:
                if not p.alive():
                    pytest.fail(f"{p.name} exited with {p.popen.returncode} while waiting for {describe()}:\n"
                                + _filtered(p.stderr(), 3000), pytrace=False)
            if time.monotonic() > end:
                pytest.fail(f"timed out after {timeout} s waiting for {describe()}", pytrace=False)
            self.executor.spin_once(timeout_sec=0.01)

    def let_writers_repair(self, nodes=("/fjr_plant_node", "/fjr_controller_node"), procs=()):
        """Returns once each of `nodes` (hardware ids) has published two more `/diagnostics` statuses
        (1 s apart on the wall clock): with the nodes alive that long, any reliable sample a reader
        (a recorder) lost on the loopback before this call has been sent again, since a writer
        resends only when its next heartbeat (RustDDS: every 1 s) shows the gap. Call it before
        stopping a node whose samples a test compares; a node stopped right after a sample can take
        it away (CI lost a controller status that way, the controller stopped 0.1 s after it)."""
        from diagnostic_msgs.msg import DiagnosticArray
        later = {}

        def count(m):
            for st in m.status:
                later[st.hardware_id] = later.get(st.hardware_id, 0) + 1
        sub = self.node.create_subscription(DiagnosticArray, "/diagnostics", count, 10)
        try:
            self.wait_for(lambda: all(later.get(n, 0) >= 2 for n in nodes), 30,
                          lambda: f"two more statuses of {', '.join(nodes)} (got {later})", procs)
        finally:
            self.node.destroy_subscription(sub)

    def spin_until_future(self, future, timeout, what="service call"):
        self.wait_for(future.done, timeout, what)
        return future.result()

    def shutdown(self):
        for n in self.extra_nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.remove_node(self.node)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def ros(domain_id):
    r = Ros(domain_id)
    yield r
    r.shutdown()


def stamp_s(header_or_stamp):
    s = getattr(header_or_stamp, "stamp", header_or_stamp)
    return s.sec + s.nanosec * 1e-9


def stamp_ns(header_or_stamp):
    s = getattr(header_or_stamp, "stamp", header_or_stamp)
    return s.sec * 10**9 + s.nanosec


STATE_FIELDS = [("stamp", 1), ("q", 2), ("dq", 2), ("theta", 2), ("dtheta", 2), ("f_e", 2), ("tau", 2), ("mode", 1),
                ("omega", 1), ("omega_raw", 1), ("beta", 1), ("e_q", 2), ("s", 2), ("theta_d", 2),
                ("theta_hat_d", 2), ("e_o", 2), ("e_s", 2), ("p_q", 3), ("p_theta", 4), ("p_theta_o", 4),
                ("tau_unsaturated", 2)]
MODE_CODES = {0: "compliance", 1: "transition", 2: "vibration_suppression"}

# control_msgs (ros2_control) is not among the Jazzy wheels installed here, so rclpy cannot
# subscribe to `dynamic_joint_states`; rosbags reads it from these upstream definitions (Jazzy's
# control_msgs/msg/*.msg without comments), written here independently of fjr's copy.
CONTROL_MSGS = {
    "control_msgs/msg/InterfaceValue": "string[] interface_names\nfloat64[] values\n",
    "control_msgs/msg/DynamicJointState":
        "std_msgs/Header header\nstring[] joint_names\nInterfaceValue[] interface_values\n",
}


def jazzy_typestore():
    """rosbags' Jazzy type store, plus control_msgs' DynamicJointState."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in CONTROL_MSGS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def parse_state(msg):
    """Float64MultiArray from fjr/controller/state -> {label: [values]} (checks the labelled layout)."""
    out = {}
    off = msg.layout.data_offset
    for d in msg.layout.dim:
        assert d.stride == d.size, f"dim {d.label}: stride {d.stride} != size {d.size}"
        out[d.label] = list(msg.data[off:off + d.size])
        off += d.size
    assert off == len(msg.data), f"layout covers {off} values, data has {len(msg.data)}"
    return out
