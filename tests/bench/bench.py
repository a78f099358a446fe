#!/usr/bin/env python3
"""The fjr benchmark (issue 9): `scripts/bench [--quick] [--parts ...] [--json FILE]`.

Runs, each in a DDS domain of its own and inside a loopback-only network namespace (it re-executes
itself under `scripts/netns` when a non-loopback interface is up, or refuses with `--no-reexec`):

  1 pair      fjr_plant_node + fjr_controller_node, two processes, realtime 1 kHz: the plant's in-loop
              state -> command latency and missed periods (its exit line), its period error (/diagnostics)
  2 rclpy     the same plant answered by tests/bench/rclpy_pd.py (rclpy motor PD)
  3 floor     raw UDP round trip of a JointState-sized payload between two processes
              (examples/udp_floor.rs), paced at 1 kHz, and back to back; and the DDS floor: a
              ros2-client/RustDDS round trip of a torque command's JointState between two processes
              with nothing else on the path (examples/dds_floor.rs), paced at 1 kHz and back to back;
              the same over ros2-client's Zenoh backend (tests/bench/zenoh_floor, peer to peer over
              TCP on the loopback, when built: cargo build --release --manifest-path
              tests/bench/zenoh_floor/Cargo.toml --target-dir target/zenoh_floor); each counts a
              ping whose echo was not back by the next deadline as missed, as the plant counts periods,
              and reports the CPU of both its processes over the pinging
  4 lockstep  simulated s per wall s: (a) `fjr launch --lockstep` (one process),
              (b) plant + controller processes with clock_mode:=lockstep, timed on /clock by an
              rclpy subscriber, (c) the same two alone, timed by the plant's own summary
  5 scale     N robot pairs (-r __ns:=/robotK) in one domain, realtime 1 kHz
  6 rate      control_rate 1, 2, 4 kHz, one pair
  7 stalls    the machine itself (examples/stalls.rs): a thread spinning on every CPU counts the gaps
              of >= 1 ms it was not run and the moments every CPU stopped at once

The realtime parts (1, 2, 5, 6) also report the CPU the nodes used (cores, from /proc).

With --baseline DIR (a worktree of the commit before a change, built) each part runs first with
DIR's node binaries and `fjr`, then with this build's, in the same invocation, and a last table
compares the two figure by figure (issue 20: the latency of a change against its baseline).

With --realtime-priority P and --cpu C every loop runs as `realtime.priority:=P realtime.cpu:=C`
(SCHED_FIFO P for the loop threads, the DDS threads on normal scheduling, all on CPU C), the rclpy
PD process and the UDP floor under `taskset -c C chrt -f P` alike (the whole process); SCHED_FIFO needs real root, so the bench then
re-executes itself under `scripts/netns --root` (a plain network namespace keeping root's
capabilities). Whether the nodes got it is read from their logs (results: realtime_applied).

With --cpu-dma-latency US every node runs with `realtime.cpu_dma_latency:=US` and the bench itself
holds the same PM QoS request (/dev/cpu_dma_latency, machine-wide) for the whole run, so that the
rclpy baseline and both floors run on the same idle behaviour of the CPUs (0: idle CPUs poll).

It prints a table and writes JSON (default target/bench/bench.json). Logs of every process go to
target/bench/logs/<date>/. Every process is stopped with SIGINT and waited for; leftovers are killed
on the way out. Build first: `cargo build --release -q --bins --examples` (or pass --build).
"""
import argparse
import datetime
import json
import math
import os
import re
import signal
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
NETNS = REPO / "scripts" / "netns"
PAPER = REPO / "config" / "paper.yaml"
RELEASE = REPO / "target" / "release"
PLANT = RELEASE / "fjr_plant_node"
CONTROLLER = RELEASE / "fjr_controller_node"
FJR = RELEASE / "fjr"
UDP_FLOOR = RELEASE / "examples" / "udp_floor"
DDS_FLOOR = RELEASE / "examples" / "dds_floor"
# A workspace of its own (ros2-client with the Zenoh backend; see its Cargo.toml).
ZENOH_FLOOR_MANIFEST = REPO / "tests" / "bench" / "zenoh_floor" / "Cargo.toml"
ZENOH_FLOOR = REPO / "target" / "zenoh_floor" / "release" / "zenoh_floor"
STALLS = RELEASE / "examples" / "stalls"
RCLPY_PD = REPO / "tests" / "bench" / "rclpy_pd.py"
PARTS = ["pair", "rclpy", "floor", "lockstep", "scale", "rate", "stalls", "secured", "zenoh"]
PART_NUMBERS = {str(i + 1): p for i, p in enumerate(PARTS)}


# ----------------------------------------------------------------------------------------------
# isolation


def interfaces():
    """Network interfaces of this network namespace (/proc/net/dev follows the namespace)."""
    try:
        text = Path("/proc/net/dev").read_text()
    except OSError:
        return None
    return [l.split(":", 1)[0].strip() for l in text.splitlines()[2:] if ":" in l]


def non_loopback_up():
    """Non-loopback interfaces that are up (all of them when `ip` cannot tell)."""
    names = interfaces()
    if names is None:
        return ["<unknown: /proc/net/dev unreadable>"]
    up = []
    for n in names:
        if n == "lo":
            continue
        try:
            out = subprocess.run(["ip", "-o", "link", "show", "dev", n], capture_output=True, text=True,
                                 timeout=5).stdout
            flags = re.search(r"<([^>]*)>", out)
            if flags is None or "UP" in flags.group(1).split(","):
                up.append(n)
        except (OSError, subprocess.SubprocessError):
            up.append(n)
    return up


def ensure_isolated(argv, no_reexec):
    up = non_loopback_up()
    if not up:
        return
    if no_reexec or os.environ.get("FJR_BENCH_REEXEC") == "1":
        sys.stderr.write(
            f"bench: refusing to run: non-loopback network interface(s) up: {', '.join(up)}.\n"
            f"       DDS would discover and talk over them. Run it in a loopback-only network namespace:\n"
            f"       scripts/netns scripts/bench {' '.join(argv)}\n")
        sys.exit(2)
    sys.stderr.write(f"bench: non-loopback interface(s) up ({', '.join(up)}): re-running under scripts/netns\n")
    sys.stderr.flush()
    env = dict(os.environ, FJR_BENCH_REEXEC="1")
    root = ["--root"] if realtime_requested(argv) else []
    os.execvpe(str(NETNS), [str(NETNS), *root, sys.executable, str(Path(__file__).resolve()), *argv], env)


def realtime_requested(argv):
    """--realtime-priority > 0 on the command line (SCHED_FIFO needs real root)."""
    for i, a in enumerate(argv):
        v = a.split("=", 1)[1] if a.startswith("--realtime-priority=") else (
            argv[i + 1] if a == "--realtime-priority" and i + 1 < len(argv) else None)
        if v is not None:
            try:
                return int(v) > 0
            except ValueError:
                return False
    return False


# ----------------------------------------------------------------------------------------------
# processes


class PartTimeout(Exception):
    pass


class Proc:
    """One child process, output in files; stopped with SIGINT, killed if it does not stop."""

    live = []
    use_setpriv = None

    def __init__(self, name, argv, env, logdir):
        if Proc.use_setpriv is None:
            Proc.use_setpriv = subprocess.run(["setpriv", "--pdeathsig", "TERM", "true"],
                                              capture_output=True).returncode == 0 if _which("setpriv") else False
        self.name = name
        self.argv = [str(a) for a in argv]
        self.out_path = logdir / f"{name}.stdout"
        self.err_path = logdir / f"{name}.stderr"
        self._out = open(self.out_path, "wb")
        self._err = open(self.err_path, "wb")
        # setpriv --pdeathsig: the child gets SIGTERM should the bench itself die without cleaning up.
        full = (["setpriv", "--pdeathsig", "TERM", "--"] if Proc.use_setpriv else []) + self.argv
        self.started = time.monotonic()
        self.popen = subprocess.Popen(full, env=env, stdin=subprocess.DEVNULL, stdout=self._out,
                                      stderr=self._err, cwd=REPO, start_new_session=True)
        self.returncode = None
        self.how = None
        Proc.live.append(self)

    def stdout(self):
        return self.out_path.read_text(errors="replace")

    def stderr(self):
        return self.err_path.read_text(errors="replace")

    def alive(self):
        return self.popen.poll() is None

    def interrupt(self):
        if self.popen.poll() is None:
            try:
                self.popen.send_signal(signal.SIGINT)
            except ProcessLookupError:
                pass

    def stop(self, timeout=15.0):
        """SIGINT, wait up to `timeout` s, then SIGKILL. Returns the exit code."""
        if self.returncode is not None:
            return self.returncode
        if self.popen.poll() is None:
            self.interrupt()
            self.how = "SIGINT"
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
                self.how = f"killed: no exit {timeout:.0f} s after SIGINT"
        else:
            self.how = self.how or "exited by itself"
        self.returncode = self.popen.returncode
        self._out.close()
        self._err.close()
        if self in Proc.live:
            Proc.live.remove(self)
        return self.returncode

    @classmethod
    def stop_all(cls, procs=None, timeout=15.0):
        procs = list(cls.live if procs is None else procs)
        for p in procs:
            p.interrupt()
        deadline = time.monotonic() + timeout
        for p in procs:
            p.stop(max(0.5, deadline - time.monotonic()))

    @classmethod
    def kill_leftovers(cls):
        for p in list(cls.live):
            try:
                p.stop(5.0)
            except Exception:  # noqa: BLE001 - last-ditch cleanup
                try:
                    p.popen.kill()
                except Exception:  # noqa: BLE001
                    pass


def _which(cmd):
    return any(os.access(os.path.join(d, cmd), os.X_OK) for d in os.environ.get("PATH", "").split(os.pathsep))


def wait_for_log(procs, pattern, timeout, what):
    """Waits until every proc's stderr (or stdout) matches `pattern`; raises on timeout or exit."""
    rx = re.compile(pattern)
    deadline = time.monotonic() + timeout
    pending = list(procs)
    while pending:
        for p in list(pending):
            if rx.search(p.stderr()) or rx.search(p.stdout()):
                pending.remove(p)
            elif not p.alive():
                raise RuntimeError(f"{p.name} exited with {p.popen.returncode} before {what}; "
                                   f"stderr tail:\n{tail(p.stderr())}")
        if pending and time.monotonic() > deadline:
            raise RuntimeError(f"timeout ({timeout:.0f} s) waiting for {what} of "
                               f"{', '.join(p.name for p in pending)}")
        if pending:
            time.sleep(0.05)


def run_example(what, argv, out_path, timeout, env=None):
    """Runs one of the bench's example programs to the end; returns its `json: {...}` line parsed,
    with its human line (the one starting with `what:`) under "line", and the completed process.
    Its output goes to `out_path`; a non-zero exit or a missing JSON line is an error."""
    cp = subprocess.run([str(a) for a in argv], capture_output=True, text=True, env=env, timeout=timeout,
                        cwd=REPO)
    out_path.write_text(cp.stdout + cp.stderr)
    if cp.returncode != 0:
        raise RuntimeError(f"{what} exit {cp.returncode}: {cp.stderr.strip()}")
    line = next((l for l in cp.stdout.splitlines() if l.startswith("json: ")), None)
    if line is None:
        raise RuntimeError(f"{what}: no json line in {cp.stdout!r}")
    r = json.loads(line[len("json: "):])
    r["line"] = next((l for l in cp.stdout.splitlines() if l.startswith(what.split()[0] + ":")), "")
    return r, cp


def cpu_seconds(proc):
    """User + system CPU time [s] the process has used so far (all its threads; /proc), or None."""
    try:
        fields = Path(f"/proc/{proc.popen.pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def floor_cpu(client, servers):
    """Cores a floor's two processes used while it pinged: the client's own CPU over its timed
    window (`cpu_s` over `wall_s` in its JSON), plus each (cpu after, cpu before, seconds) of the
    echoing side. {"all": None} when a figure is missing."""
    parts = [(client.get("cpu_s"), 0.0, client.get("wall_s"))] + list(servers)
    if any(a is None or b is None or not s for a, b, s in parts):
        return {"all": None}
    return {"all": sum((a - b) / s for a, b, s in parts)}


def cpu_cores(procs, before, seconds):
    """CPU used over `seconds` of wall time, in cores (1.0 = one CPU busy all the time)."""
    used = [cpu_seconds(p) for p in procs]
    if seconds <= 0 or any(x is None for x in used + before):
        return None
    return sum(u - b for u, b in zip(used, before)) / seconds


def sleep_watching(procs, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for p in procs:
            if not p.alive():
                raise RuntimeError(f"{p.name} exited early with {p.popen.returncode}; stderr tail:\n"
                                   f"{tail(p.stderr())}")
        time.sleep(min(0.2, max(0.0, end - time.monotonic())))


def tail(text, n=8):
    lines = [l for l in text.splitlines() if "udp_sender" not in l]
    return "\n".join(lines[-n:])


# ----------------------------------------------------------------------------------------------
# parsing


def _num(s):
    if s is None or s in ("-", ""):
        return None
    try:
        return float(s)
    except ValueError:
        return None


def parse_plant_exit(text):
    """The plant's last `stopped at t = ...` line, field by field (a missing field is None)."""
    lines = [l for l in text.splitlines() if "stopped at t =" in l]
    if not lines:
        return None
    line = lines[-1]
    us = r"\s*(?:µs|us|μs)"

    def f(rx):
        m = re.search(rx, line)
        return _num(m.group(1)) if m else None

    r = {
        "t_s": f(r"stopped at t = ([-+\d.eE]+) s"),
        "steps": f(r"after (\d+) steps"),
        "commands": f(r"(\d+) commands"),
        "rejected": f(r"(\d+) rejected"),
        "refused_by_dds": f(r"(\d+) samples refused"),
        "writers_replaced": f(r"(\d+) writers replaced"),
        "median_us": f(r"median ([-\d.]+)" + us),
        "p99_us": f(r"p99 ([-\d.]+)" + us),
        "p999_us": f(r"p99\.9 ([-\d.]+)" + us),
        "max_us": f(r"max ([-\d.]+)" + us),
        "missed_per_mille": f(r"([-\d.]+)\s*‰"),
    }
    for k in ("steps", "commands", "rejected", "refused_by_dds", "writers_replaced"):
        if r[k] is not None:
            r[k] = int(r[k])
    # The plant's histogram has 1 µs buckets up to 10 ms, 1 ms buckets up to 1 s and one overflow
    # count: a quantile that falls in the overflow is reported as the maximum, only known to be > 1 s.
    for k in ("median_us", "p99_us", "p999_us"):
        r[k.replace("_us", "_in_overflow")] = r[k] is not None and r[k] > HISTOGRAM_RANGE_US
    r["line"] = line.split("]: ", 1)[-1]
    return r


HISTOGRAM_RANGE_US = 1_000_000  # fjr_plant_node::latency: fine to 10 ms, coarse (1 ms) to 1 s

LAUNCH_RX = re.compile(r"fjr launch: (\d+) states observed over ([\d.]+) s of scenario time in ([\d.]+) s wall "
                       r"\(([\d.]+)x real time\)")


def parse_launch(text):
    m = LAUNCH_RX.search(text)
    if not m:
        return None
    r = {"states": int(m.group(1)), "sim_s": float(m.group(2)), "wall_s": float(m.group(3)),
         "x_real_time_printed": float(m.group(4))}
    r["x_real_time"] = r["sim_s"] / r["wall_s"] if r["wall_s"] > 0 else None
    lat = re.search(r"median (\S+) µs, p99 (\S+) µs, p99\.9 (\S+) µs, max (\S+) µs; (\d+) of (\d+) periods missed", text)
    if lat:
        r.update(median_us=_num(lat.group(1)), p99_us=_num(lat.group(2)), p999_us=_num(lat.group(3)),
                 max_us=_num(lat.group(4)), missed=int(lat.group(5)), periods=int(lat.group(6)))
    return r


# ----------------------------------------------------------------------------------------------
# rclpy in the bench process: /diagnostics and /clock


class Ros:
    """An rclpy context + node in `domain`, spun in a background thread."""

    def __init__(self, domain, diagnostics=True, clock_until=None):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("fjr_bench", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.windows = []  # (wall, hardware_id, {key: value})
        self.clock_first = None  # (wall, sim) of the first /clock > 0
        self.clock_last = None
        self.clock_reached = threading.Event()
        self.clock_count = 0
        self.clock_until = clock_until
        if diagnostics:
            from diagnostic_msgs.msg import DiagnosticArray
            self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, QoSProfile(depth=10))
        if clock_until is not None:
            from rosgraph_msgs.msg import Clock
            self.node.create_subscription(Clock, "/clock", self._on_clock,
                                          QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self._stop:
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - context shut down under us
                if self._stop:
                    return
                raise

    def _on_diag(self, msg):
        now = time.monotonic()
        with self.lock:
            for s in msg.status:
                if s.name.endswith("simulation loop"):
                    self.windows.append((now, s.hardware_id, {kv.key: kv.value for kv in s.values}))

    def _on_clock(self, msg):
        now = time.monotonic()
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        self.clock_count += 1
        if t > 0 and self.clock_first is None:
            self.clock_first = (now, t)
        if self.clock_first is not None:
            self.clock_last = (now, t)
        if self.clock_until is not None and t >= self.clock_until:
            self.clock_reached.set()

    def plant_windows(self):
        with self.lock:
            return list(self.windows)

    def close(self):
        self._stop = True
        self.thread.join(2.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown(context=self.context)


def period_error(windows, control_rate):
    """Plant loop timing per plant from its /diagnostics windows while running (the first running
    window, which holds discovery, is dropped)."""
    per = {}
    for _, hw, v in windows:
        per.setdefault(hw, []).append(v)
    out = {}
    for hw, ws in per.items():
        running = [w for w in ws if w.get("phase") == "running"]
        if len(running) > 1:
            running = running[1:]
        mean_l = [_num(w.get("mean_lateness_us")) for w in running]
        max_l = [_num(w.get("max_lateness_us")) for w in running]
        rates = [_num(w.get("loop_rate_hz")) for w in running]
        mean_l = [x for x in mean_l if x is not None]
        max_l = [x for x in max_l if x is not None]
        rates = [x for x in rates if x is not None]
        out[hw or "?"] = {
            "windows": len(running),
            "mean_lateness_us": statistics.fmean(mean_l) if mean_l else None,
            "max_lateness_us": max(max_l) if max_l else None,
            "loop_rate_hz_mean": statistics.fmean(rates) if rates else None,
            "loop_rate_hz_min": min(rates) if rates else None,
            "loop_rate_hz_max": max(rates) if rates else None,
            # missed periods of the same windows (the exit line's figure covers the whole run)
            "missed_per_mille_steady": (1000.0 * sum(_num(w.get("missed_periods")) or 0 for w in running)
                                        / max(1.0, sum(_num(w.get("states_published")) or 0 for w in running))
                                        if running else None),
            "missed_per_mille_window_max": max((_num(w.get("missed_per_mille")) or 0 for w in running),
                                               default=None),
            "rate_error_per_mille_max": (max(abs(r - control_rate) for r in rates) / control_rate * 1000
                                         if rates else None),
        }
    return out


# ----------------------------------------------------------------------------------------------
# the parts


class Bench:
    def __init__(self, args, logdir, bin_dir=RELEASE, domain_base=None):
        self.args = args
        self.logdir = logdir
        self.domain = args.domain_base if domain_base is None else domain_base
        self.results = {}
        # The node binaries and `fjr` of the build measured (--baseline: another worktree's).
        self.plant = bin_dir / "fjr_plant_node"
        self.controller = bin_dir / "fjr_controller_node"
        self.fjr = bin_dir / "fjr"

    def next_domain(self):
        d = self.domain
        self.domain += 1
        if d > 232:
            raise RuntimeError("ran out of ROS domain ids (> 232): lower --domain-base")
        return d

    def env(self, domain, rmw=None):
        e = dict(os.environ)
        e["ROS_DOMAIN_ID"] = str(domain)
        e["PYTHONUNBUFFERED"] = "1"
        if rmw:
            e["RMW_IMPLEMENTATION"] = rmw
        return e

    def node_argv(self, exe, params=None, ns=None):
        argv = [exe, "--ros-args", "--params-file", PAPER]
        params = dict(params or {})
        if self.args.realtime_priority:
            params.setdefault("realtime.priority", self.args.realtime_priority)
        if self.args.cpu >= 0:
            params.setdefault("realtime.cpu", self.args.cpu)
        if self.args.cpu_dma_latency >= 0:
            params.setdefault("realtime.cpu_dma_latency", self.args.cpu_dma_latency)
        for k, v in params.items():
            argv += ["-p", f"{k}:={v}"]
        if ns:
            argv += ["-r", f"__ns:={ns}"]
        return argv

    def log(self, msg):
        print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", flush=True)

    # -- realtime scenario, shared by parts 1, 2, 5, 6

    def keystore(self, d, domain):
        """An SROS2 keystore for `domain` made by scripts/sros2-keystore (the real `ros2 security`
        from the project's policy, and fjr's governance)."""
        venv = Path(sys.executable).parent.parent
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), AMENT_PREFIX_PATH=str(venv))
        ks = d / "keystore"
        subprocess.run([sys.executable, str(REPO / "scripts" / "sros2-keystore"), str(ks)], env=env, check=True,
                       capture_output=True, timeout=300)
        return ks

    def realtime(self, label, pairs=1, controller="ours", duration=60.0, rate=1000.0, secured=False, rmw=None):
        """A realtime run; `rmw`: the nodes' RMW_IMPLEMENTATION (rmw_zenoh_cpp: over Zenoh, where
        the bench's rclpy (Fast DDS) hears no /diagnostics: the loop-rate columns stay empty, and
        latency, missed periods and CPU come from the plants and /proc, as with SROS2)."""
        domain = self.next_domain()
        env = self.env(domain, rmw)
        d = self.logdir / label
        d.mkdir(parents=True, exist_ok=True)
        enclave = {}
        if secured:
            # SROS2, Enforce: the nodes refuse to start without their files. rclpy (the registry's
            # Fast DDS has no security plugins) cannot read /diagnostics then: the loop-rate columns
            # stay empty; latency, missed periods and CPU come from the plants and /proc.
            env.update(ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY="Enforce",
                       ROS_SECURITY_KEYSTORE=str(self.keystore(d, domain)))
            enclave = {self.plant: ["--enclave", "/fjr/fjr_plant_node"],
                       self.controller: ["--enclave", "/fjr/fjr_controller_node"]}
        params = {} if rate == 1000.0 else {"control_rate": rate}
        ros = None
        plants, ctrls = [], []
        res = {"label": label, "domain": domain, "pairs": pairs, "controller": controller, "control_rate_hz": rate,
               "duration_s": duration}
        try:
            ros = Ros(domain, diagnostics=True)
            for k in range(1, pairs + 1):
                ns = f"/robot{k}" if pairs > 1 else None
                tag = f"robot{k}_" if pairs > 1 else ""
                plants.append(Proc(f"{tag}plant", self.node_argv(self.plant, params, ns) + enclave.get(self.plant, []), env, d))
                if controller == "ours":
                    ctrls.append(Proc(f"{tag}controller",
                                      self.node_argv(self.controller, params, ns) + enclave.get(self.controller, []), env, d))
                else:
                    argv = self.scheduled([sys.executable, RCLPY_PD] +
                                          (["--ros-args", "-r", f"__ns:={ns}"] if ns else []))
                    ctrls.append(Proc(f"{tag}rclpy_pd", argv, env, d))
            wait_for_log(plants, r": running \(t = ", self.args.discovery_timeout + 2 * pairs,
                         "the first torque command")
            t0 = time.monotonic()
            cpu0 = {p.name: cpu_seconds(p) for p in plants + ctrls}
            sleep_watching(plants + ctrls, duration)
            res["measured_wall_s"] = time.monotonic() - t0
            # The CPU the pairs took while measured: what N pairs need of the machine's cores.
            res["cpu_cores"] = {
                side: cpu_cores(ps, [cpu0[p.name] for p in ps], res["measured_wall_s"])
                for side, ps in (("plants", plants), ("controllers", ctrls), ("all", plants + ctrls))}
        finally:
            # Plants first (their summary covers the run with the controllers still answering).
            Proc.stop_all(plants)
            Proc.stop_all(ctrls)
            windows = ros.plant_windows() if ros else []
            if ros:
                ros.close()
        res["exit_codes"] = {p.name: p.returncode for p in plants + ctrls}
        res["realtime_applied"] = self.realtime_applied(plants + (ctrls if controller == "ours" else []))
        res["plants"] = {}
        for p in plants:
            r = parse_plant_exit(p.stderr())
            if r is None:
                raise RuntimeError(f"{p.name}: no `stopped at t =` line; stderr tail:\n{tail(p.stderr())}")
            res["plants"][p.name] = r
        res["timing"] = period_error(windows, rate)
        ps = list(res["plants"].values())
        res["missed_per_mille_max"] = max((p["missed_per_mille"] or 0.0) for p in ps)
        medians = [p["median_us"] for p in ps if p["median_us"] is not None]
        res["median_us_max"] = max(medians) if medians else None
        if pairs == 1:
            res.update({k: ps[0][k] for k in ("median_us", "p99_us", "p999_us", "max_us", "missed_per_mille")})
            t = next(iter(res["timing"].values()), {})
            res.update({k: t.get(k) for k in ("mean_lateness_us", "max_lateness_us", "loop_rate_hz_mean",
                                               "loop_rate_hz_min", "loop_rate_hz_max", "missed_per_mille_steady",
                                               "missed_per_mille_window_max")})
        bad = {n: c for n, c in res["exit_codes"].items() if c != 0}
        if bad:
            res["warnings"] = [f"non-zero exit: {bad}"]
        return res

    def part_pair(self):
        return self.realtime("1_pair", duration=self.args.duration)

    def part_secured(self):
        """Part 1's pair with SROS2 (sros2-made keystore, Enforce): the cost of security."""
        return self.realtime("8_secured", duration=self.args.duration, secured=True)

    def part_rclpy(self):
        return self.realtime("2_rclpy", controller="rclpy", duration=self.args.duration)

    def part_floor(self):
        size = self.args.floor_size or cdr_size()
        d = self.logdir / "3_floor"
        d.mkdir(parents=True, exist_ok=True)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        addr = f"127.0.0.1:{port}"
        server = Proc("udp_server", self.scheduled([UDP_FLOOR, "server", "--bind", addr]), dict(os.environ), d)
        res = {"payload_bytes": size, "payload": "sensor_msgs/JointState CDR (2 joints, empty frame_id), "
               "incl. 4-byte encapsulation header, measured with rclpy serialize_message"}
        try:
            wait_for_log([server], "echoing", 10, "the echo server")
            runs = [("paced", self.args.floor_rate, self.args.floor_count),
                    ("back_to_back", 0.0, self.args.floor_count)]
            for name, rate, count in runs:
                timeout = (count / rate if rate > 0 else count * 0.01) + 60
                argv = self.scheduled([UDP_FLOOR, "client", "--server", addr, "--size", size, "--count", count,
                                       "--rate", rate])
                before, t0 = cpu_seconds(server), time.monotonic()
                res[name], _ = run_example(f"udp_floor client ({name})", argv, d / f"client_{name}.stdout",
                                           timeout)
                res[name]["cpu_cores"] = floor_cpu(res[name], [(cpu_seconds(server), before, time.monotonic() - t0)])
            subprocess.run([str(UDP_FLOOR), "client", "--server", addr, "--count", "0", "--warmup", "0", "--quit"],
                           capture_output=True, timeout=10)
        finally:
            server.stop(5)
        res.update({k: res["paced"][k] for k in ("median_us", "p99_us", "p999_us", "max_us")})
        res["dds"] = self.dds_floor(d, self.args.floor_rate)
        # Back to back: what a lockstep step costs at least (one sample each way, nothing else).
        res["dds_back_to_back"] = self.dds_floor(d, 0.0)
        if ZENOH_FLOOR.is_file():
            res["zenoh"] = self.zenoh_floor(d, self.args.floor_rate)
            res["zenoh_back_to_back"] = self.zenoh_floor(d, 0.0)
        else:
            res["zenoh_missing"] = (f"not built: cargo build --release --manifest-path "
                                    f"{ZENOH_FLOOR_MANIFEST.relative_to(REPO)} --target-dir target/zenoh_floor")
        return res

    def zenoh_floor(self, d, rate):
        """The Zenoh floor: tests/bench/zenoh_floor, pong and ping peers over TCP on the loopback
        (ZENOH_CONFIG_OVERRIDE, as rmw_zenoh reads it), paced at `rate` Hz (0: back to back)."""
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        name = "paced" if rate > 0 else "back_to_back"
        env = dict(os.environ)
        env.pop("ZENOH_SESSION_CONFIG_URI", None)
        pong_env = dict(env, ZENOH_CONFIG_OVERRIDE=f'listen/endpoints=["tcp/127.0.0.1:{port}"]')
        ping_env = dict(env, ZENOH_CONFIG_OVERRIDE=f'connect/endpoints=["tcp/127.0.0.1:{port}"]')
        count = self.args.dds_floor_count
        r, _, _ = self.ping_pong("zenoh_floor", d, name, rate, self.scheduled([ZENOH_FLOOR, "pong"]), pong_env,
                                 self.scheduled([ZENOH_FLOOR, "ping", "--count", count, "--rate", rate, "--quit"]),
                                 ping_env)
        return r

    def ping_pong(self, what, d, name, rate, pong_argv, pong_env, ping_argv, ping_env):
        """A floor's two processes: the echo, then the pings to the end; the ping's JSON with the CPU
        of both (the pong prints its own when the ping's QUIT reaches it), the ping's completed
        process and the pong's stderr."""
        pong = Proc(f"{what}_pong_{name}", pong_argv, pong_env, d)
        try:
            wait_for_log([pong], "echoing", 20, f"the {what} echo")
            r, cp = run_example(f"{what} ping", ping_argv, d / f"{what}_ping_{name}.stdout",
                                self.args.dds_floor_count / (rate or 5000.0) + 90, env=ping_env)
        finally:
            pong.stop(5)
        line = next((l for l in pong.stdout().splitlines() if l.startswith("json: ")), None)
        theirs = json.loads(line[len("json: "):]) if line else {}
        r["cpu_cores"] = floor_cpu(r, [(theirs.get("cpu_s"), 0.0, theirs.get("wall_s"))])
        return r, cp, pong.stderr()

    def dds_floor(self, d, rate):
        """The DDS floor: examples/dds_floor, pong and ping processes, same scheduling as the nodes,
        paced at `rate` Hz (0: back to back)."""
        domain = self.next_domain()
        env = self.env(domain)
        rt = ["--priority", self.args.realtime_priority, "--cpu", self.args.cpu]
        name = "paced" if rate > 0 else "back_to_back"
        count = self.args.dds_floor_count
        r, cp, pong_err = self.ping_pong("dds_floor", d, name, rate, [DDS_FLOOR, "pong", *rt], env,
                                         [DDS_FLOOR, "ping", "--count", count, "--rate", rate, "--quit", *rt], env)
        r["realtime_applied"] = "normal scheduling" not in cp.stderr + pong_err
        return r

    def scheduled(self, argv):
        """argv under the bench's CPU and SCHED_FIFO priority (taskset, chrt), for processes that
        have no options of their own for it."""
        pre = []
        if self.args.cpu >= 0:
            pre += ["taskset", "-c", str(self.args.cpu)]
        if self.args.realtime_priority:
            pre += ["chrt", "-f", str(self.args.realtime_priority)]
        return pre + list(argv)

    @staticmethod
    def realtime_applied(procs):
        """False when a node logged that it fell back to normal scheduling or was refused its CPU
        wake-up latency request."""
        return not any("normal scheduling" in p.stderr() or "cpu_dma_latency" in p.stderr() and "not granted"
                       in p.stderr() for p in procs)

    def part_stalls(self):
        """The machine's own floor: examples/stalls, a spinning thread pinned to every CPU, counting
        the gaps it was not run (interrupts, kernel threads, other processes, a host not running the
        vCPU) and the moments every CPU stopped at once. Every CPU is busy meanwhile: nothing else runs."""
        d = self.logdir / "7_stalls"
        d.mkdir(parents=True, exist_ok=True)
        secs = self.args.stall_seconds
        r, _ = run_example("stalls", [STALLS, "--seconds", secs], d / "stalls.stdout", secs + 60)
        # Gaps of 1 ms or more, per second, summed over the CPUs: each can cost a 1 kHz loop a period.
        r["gaps_1ms_per_s"] = sum(c["per_s"]["1"] for c in r["cpus"])
        r["longest_ms"] = max(c["longest_ms"] for c in r["cpus"])
        return r

    def part_lockstep(self):
        sim = self.args.lockstep_sim
        res = {"sim_s": sim}
        # (a) one process
        res["one_process"] = self.lockstep_launch("4a_lockstep_launch")
        # (b) two processes, timed on /clock
        d = self.logdir / "4b_lockstep_two_processes"
        d.mkdir(parents=True, exist_ok=True)
        domain = self.next_domain()
        env = self.env(domain)
        ros = Ros(domain, diagnostics=False, clock_until=sim)
        procs = []
        b = {"domain": domain}
        try:
            t_start = time.monotonic()
            plant = Proc("plant", self.node_argv(self.plant, {"clock_mode": "lockstep"}), env, d)
            procs = [plant]
            # The controller only once our /clock subscriber hears the plant (it republishes its
            # unanswered state 0, and /clock 0, every 20 ms), so that we see the clock from its start.
            deadline = time.monotonic() + self.args.discovery_timeout
            while ros.clock_count == 0:
                if not plant.alive():
                    raise RuntimeError(f"plant exited with {plant.popen.returncode}: {tail(plant.stderr())}")
                if time.monotonic() > deadline:
                    raise RuntimeError("the bench's /clock subscriber never heard the lockstep plant")
                time.sleep(0.02)
            ctrl = Proc("controller", self.node_argv(self.controller, {"clock_mode": "lockstep"}), env, d)
            procs.append(ctrl)
            deadline = time.monotonic() + self.args.discovery_timeout + 10 * sim
            while not ros.clock_reached.wait(0.2):
                for q in procs:
                    if not q.alive():
                        raise RuntimeError(f"{q.name} exited with {q.popen.returncode}: {tail(q.stderr())}")
                if time.monotonic() > deadline:
                    raise RuntimeError(f"/clock did not reach {sim} s in time (last {ros.clock_last}, "
                                       f"{ros.clock_count} /clock samples)")
            t_end = ros.clock_last[0]
        finally:
            Proc.stop_all(procs)
            ros.close()
        (w0, s0), (w1, s1) = ros.clock_first, ros.clock_last
        b.update(sim_first_s=s0, sim_last_s=s1, wall_s=w1 - w0, wall_incl_start_s=t_end - t_start,
                 x_real_time=(s1 - s0) / (w1 - w0) if w1 > w0 else None, clock_samples_seen=ros.clock_count,
                 exit_codes={q.name: q.returncode for q in procs})
        b["plant"] = parse_plant_exit(procs[0].stderr())
        res["two_processes"] = b
        # (c) two processes and nothing else on the domain: timed by the plant's own summary
        # (scenario time reached) over the wall time from its first step to its stop. The rclpy
        # /clock subscriber of (b) takes a share of this 2-CPU machine itself.
        res["two_processes_alone"] = self.lockstep_alone("4c_lockstep_two_processes_alone", b.get("x_real_time"))
        return res

    def lockstep_launch(self, label, rmw=None, extra=()):
        """`fjr launch --lockstep` (both nodes in one process), timed by its summary."""
        sim = self.args.lockstep_sim
        d = self.logdir / label
        d.mkdir(parents=True, exist_ok=True)
        domain = self.next_domain()
        latency = (["-p", f"all:realtime.cpu_dma_latency:={self.args.cpu_dma_latency}"]
                   if self.args.cpu_dma_latency >= 0 else [])
        p = Proc("fjr_launch", [self.fjr, "launch", "--lockstep", "--duration", sim, *latency, *extra],
                 self.env(domain, rmw), d)
        try:
            p.popen.wait(60 + 5 * sim)
        except subprocess.TimeoutExpired:
            pass
        finally:
            p.stop(10)
        a = parse_launch(p.stdout() + p.stderr())
        if a is None:
            raise RuntimeError(f"fjr launch --lockstep: no summary line (exit {p.returncode}); "
                               f"tail:\n{tail(p.stdout() + p.stderr())}")
        a["domain"] = domain
        a["exit_code"] = p.returncode
        return a

    def lockstep_alone(self, label, x_guess=None, rmw=None):
        """Plant and controller as two processes in lockstep, nothing else on the domain: the
        scenario time the plant's summary reports over the wall time from its first step."""
        sim = self.args.lockstep_sim
        d = self.logdir / label
        d.mkdir(parents=True, exist_ok=True)
        domain = self.next_domain()
        env = self.env(domain, rmw)
        c = {"domain": domain}
        procs = []
        try:
            plant = Proc("plant", self.node_argv(self.plant, {"clock_mode": "lockstep"}), env, d)
            ctrl = Proc("controller", self.node_argv(self.controller, {"clock_mode": "lockstep"}), env, d)
            procs = [plant, ctrl]
            wait_for_log([plant], r"running \(t = ", self.args.discovery_timeout, "the first step")
            t0 = time.monotonic()
            # About the simulated seconds of (b), at the speed (b) measured (at least 2 s of wall).
            wall = max(2.0, sim / max(x_guess or 1.0, 1.0))
            sleep_watching(procs, wall)
            plant.interrupt()
            plant.popen.wait(15)
            t1 = time.monotonic()
        finally:
            Proc.stop_all(procs)
        exit_ = parse_plant_exit(plant.stderr()) or {}
        t_sim = exit_.get("t_s")
        c.update(sim_s=t_sim, wall_s=t1 - t0, x_real_time=t_sim / (t1 - t0) if t_sim else None,
                 plant=exit_, exit_codes={q.name: q.returncode for q in procs})
        return c

    def part_zenoh(self):
        """Parts 1, 4 and 5 over Zenoh (RMW_IMPLEMENTATION=rmw_zenoh_cpp, ros2-client's Zenoh
        backend), through a router on rmw_zenoh's default port (scripts/zenoh-router), in the same
        run as the DDS ones: the middlewares side by side."""
        d = self.logdir / "9_zenoh"
        d.mkdir(parents=True, exist_ok=True)
        router = Proc("zenoh_router", [sys.executable, REPO / "scripts" / "zenoh-router"], dict(os.environ), d)
        zenoh = "rmw_zenoh_cpp"
        try:
            wait_for_log([router], r"^ready ", 30, "the Zenoh router")
            res = {"pair": self.realtime("9a_zenoh_pair", duration=self.args.duration, rmw=zenoh)}
            res["lockstep_launch"] = self.lockstep_launch("9b_zenoh_lockstep_launch", zenoh, ["--no-intra-process"])
            # DDS's counterpart of the same run (part 4 (a) keeps the control stream in process)
            res["dds_lockstep_launch"] = self.lockstep_launch("9b_dds_lockstep_launch", None, ["--no-intra-process"])
            res["lockstep_launch_intra"] = self.lockstep_launch("9b_zenoh_lockstep_launch_intra", zenoh)
            res["lockstep_alone"] = self.lockstep_alone("9b_zenoh_lockstep_alone", res["lockstep_launch"].get(
                "x_real_time"), zenoh)
            res["scale"] = self.scale("9c_zenoh_scale", "zenoh scale", zenoh)
        finally:
            Proc.stop_all([router])
        return res

    def part_scale(self):
        return self.scale("5_scale", "scale")

    def scale(self, label, what, rmw=None):
        """N pairs at once for each N of --scale-n, on `rmw` (None: DDS)."""
        runs = []
        for n in self.args.scale_n:
            self.log(f"{what}: {n} pair(s), {self.args.scale_duration:g} s")
            r = self.realtime(f"{label}_{n}", pairs=n, duration=self.args.scale_duration, rmw=rmw)
            r["pass"] = r["missed_per_mille_max"] < self.args.threshold
            runs.append(r)
            self.log(f"{what}: {n} pair(s): max missed {r['missed_per_mille_max']:.2f} ‰ "
                     f"({'pass' if r['pass'] else 'FAIL'})")
            if not r["pass"] and self.args.scale_stop_early:
                break
        ok = [r["pairs"] for r in runs if r["pass"]]
        largest = 0
        for r in runs:  # the largest N such that it and every smaller N tried passed
            if not r["pass"]:
                break
            largest = r["pairs"]
        return {"runs": runs, "threshold_per_mille": self.args.threshold, "largest_n_all_pass": largest,
                "passing_n": ok}

    def part_rate(self):
        runs = []
        for rate in self.args.rates:
            self.log(f"rate: {rate:g} Hz, {self.args.rate_duration:g} s")
            r = self.realtime(f"6_rate_{int(rate)}", rate=rate, duration=self.args.rate_duration)
            r["pass"] = r["missed_per_mille_max"] < self.args.threshold
            runs.append(r)
            self.log(f"rate: {rate:g} Hz: missed {r['missed_per_mille_max']:.2f} ‰ ({'pass' if r['pass'] else 'FAIL'})")
        ok = [r["control_rate_hz"] for r in runs if r["pass"]]
        return {"runs": runs, "threshold_per_mille": self.args.threshold,
                "highest_rate_hz_pass": max(ok) if ok else None}

    def expected_seconds(self, part):
        a = self.args
        start = a.discovery_timeout + 20
        return {
            "pair": a.duration + start,
            "rclpy": a.duration + start,
            "floor": (2 * a.floor_count + 2 * a.dds_floor_count) / max(a.floor_rate, 1) + a.dds_floor_count / 1000
            + 180,
            "lockstep": 2 * (60 + 5 * a.lockstep_sim) + a.discovery_timeout,
            "scale": sum(a.scale_duration + start + 5 * n for n in a.scale_n),
            "rate": len(a.rates) * (a.rate_duration + start),
            "stalls": a.stall_seconds + 30,
            "secured": a.duration + start + 30,
            "zenoh": a.duration + start + 3 * (60 + 5 * a.lockstep_sim)
            + sum(a.scale_duration + start + 5 * n for n in a.scale_n),
        }[part]

    def run(self, part):
        budget = self.args.part_timeout or self.expected_seconds(part) + 60
        self.log(f"part {PARTS.index(part) + 1} ({part}): timeout {budget:.0f} s")
        t0 = time.monotonic()

        def on_alarm(signum, frame):
            raise PartTimeout(f"part {part} exceeded its timeout of {budget:.0f} s")

        old = signal.signal(signal.SIGALRM, on_alarm)
        signal.alarm(int(math.ceil(budget)))
        try:
            r = getattr(self, f"part_{part}")()
            r["ok"] = True
        except (PartTimeout, RuntimeError, subprocess.SubprocessError, OSError, ValueError, KeyError,
                TypeError) as e:
            r = {"ok": False, "error": f"{type(e).__name__}: {e}"}
            self.log(f"part {part} FAILED: {e}")
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old)
            Proc.kill_leftovers()
        r["bench_wall_s"] = round(time.monotonic() - t0, 2)
        self.results[part] = r
        self.log(f"part {part} done in {r['bench_wall_s']:.0f} s")
        return r


def cdr_size():
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = 1_765_000_000, 123_456_789
    m.name = ["joint1", "joint2"]
    m.position = m.velocity = m.effort = [0.1, 0.2]
    return len(serialize_message(m))


# ----------------------------------------------------------------------------------------------
# report


def machine_info():
    cpu = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = None
    try:
        kb = int(re.search(r"MemTotal:\s+(\d+)", Path("/proc/meminfo").read_text()).group(1))
        mem = round(kb / 1024 / 1024, 1)
    except (OSError, AttributeError):
        pass

    def run(argv):
        try:
            return subprocess.run(argv, capture_output=True, text=True, cwd=REPO, timeout=10).stdout.strip() or None
        except (OSError, subprocess.SubprocessError):
            return None

    u = os.uname()
    return {
        "cpu_model": cpu or platform_processor(),
        "cores": os.cpu_count(),
        "cores_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "memory_gib": mem,
        "kernel": f"{u.sysname} {u.release}",
        "machine": u.machine,
        "python": sys.version.split()[0],
        "rustc": run(["rustc", "--version"]),
        "git_head": run(["git", "rev-parse", "HEAD"]),
        "git_dirty": bool(run(["git", "status", "--porcelain", "--untracked-files=no"])),
    }


def platform_processor():
    import platform
    return platform.processor() or None


def fmt(x, nd=0, dash="-"):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return dash
    return f"{x:.{nd}f}"


def fmt_q(x):
    """A latency quantile of the plant: beyond the histogram's range it is only a lower bound."""
    if x is not None and x > HISTOGRAM_RANGE_US:
        return f">{HISTOGRAM_RANGE_US}"
    return fmt(x)


def ratio(a, b):
    if a is None or b is None or b == 0 or (isinstance(a, float) and math.isnan(a)):
        return None
    return a / b


def render(report):
    R = report["results"]
    m = report["machine"]
    o = report["options"]
    out = []
    out.append(f"fjr bench — {report['date']} — {m['cpu_model']}, {m['cores']} cores, {m['kernel']}, "
               f"HEAD {(m['git_head'] or '?')[:12]}{' (+ uncommitted changes)' if m['git_dirty'] else ''}"
               f"{' — QUICK MODE' if o['quick'] else ''}")
    sched = (f"loops SCHED_FIFO {o.get('realtime_priority')} (DDS threads normal)" if o.get("realtime_priority")
             else "loops on normal scheduling")
    cpu = o.get("cpu", -1)
    applied = [r.get("realtime_applied") for r in R.values() if isinstance(r, dict) and "realtime_applied" in r]
    lat = o.get("cpu_dma_latency", -1)
    if lat is not None and lat >= 0:
        sched += f", CPU wake-up latency <= {lat} µs (PM QoS{', idle CPUs poll' if lat == 0 else ''})"
    out.append(f"scheduling: {sched}, {'all on CPU ' + str(cpu) if cpu is not None and cpu >= 0 else 'any CPU'}"
               f"{'' if all(x is not False for x in applied) else ' — NOT APPLIED in some runs (see logs)'}")
    out.append("")
    hdr = (f"{'run':<44} {'dur':>6} {'median':>7} {'p99':>7} {'p99.9':>7} {'max':>7} {'missed':>8} "
           f"{'steady':>7} {'late mean':>9} {'late max':>9} {'loop rate':>16} {'CPU':>5}")
    out.append("state -> command latency in the plant's loop [µs] and missed periods [‰] (plant's exit line: the "
               "whole run); steady = missed [‰] in the /diagnostics windows after the first;")
    out.append("plant wake-up lateness after its deadlines [µs] and loop rate [Hz] (min–max over the 1 s windows); "
               "CPU = cores the nodes used (both processes of every pair; 2.00 = both CPUs of this machine);")
    out.append("✗ = a plant missed >= the threshold")
    out.append(hdr)
    out.append("-" * len(hdr))

    def row(name, r, dur, mark=""):
        if not r.get("ok", True) and "error" in r:
            out.append(f"{name:<44} FAILED: {r['error'][:200]}")
            return
        rate = (f"{fmt(r.get('loop_rate_hz_min'), 1)}–{fmt(r.get('loop_rate_hz_max'), 1)}"
                if r.get("loop_rate_hz_min") is not None else "-")
        q = fmt if r.get("floor") else fmt_q
        cpu = (r.get("cpu_cores") or {}).get("all")
        out.append(f"{name:<44} {dur:>6} {q(r.get('median_us')):>7} {q(r.get('p99_us')):>7} "
                   f"{q(r.get('p999_us')):>7} {fmt(r.get('max_us')):>7} {fmt(r.get('missed_per_mille'), 2):>8} "
                   f"{fmt(r.get('missed_per_mille_steady'), 2):>7} "
                   f"{fmt(r.get('mean_lateness_us')):>9} {fmt(r.get('max_lateness_us')):>9} {rate:>16} "
                   f"{fmt(cpu, 2):>5}{mark}")

    if "pair" in R:
        row("1 fjr plant <-> fjr controller, 1 kHz", R["pair"], f"{o['duration']:g} s")
    if "secured" in R:
        row("8 the same pair, SROS2 (Enforce), 1 kHz", R["secured"], f"{o['duration']:g} s")
    if "rclpy" in R:
        row("2 fjr plant <-> rclpy motor PD, 1 kHz", R["rclpy"], f"{o['duration']:g} s")
    if "floor" in R:
        f = R["floor"]
        if f.get("ok"):
            for name, key in ((f"3 UDP floor, {f['payload_bytes']} B, paced {o['floor_rate']:g} Hz", "paced"),
                              (f"3 UDP floor, {f['payload_bytes']} B, back to back", "back_to_back")):
                r = dict(f[key])  # missed: answered after the next deadline, as the plant counts
                r["floor"] = True
                r["lost"] = f[key]["lost"]
                row(name, r, f"{f[key]['count']}")
            for key, name in (("dds", f"3 DDS floor (RustDDS), paced {o['floor_rate']:g} Hz"),
                              ("dds_back_to_back", "3 DDS floor (RustDDS), back to back"),
                              ("zenoh", f"3 Zenoh floor (ros2-client), paced {o['floor_rate']:g} Hz"),
                              ("zenoh_back_to_back", "3 Zenoh floor (ros2-client), back to back")):
                if f.get(key):
                    r = dict(f[key])
                    r["floor"] = True
                    row(name, r, f"{r['count']}")
            if f.get("zenoh_missing"):
                out.append(f"{'3 Zenoh floor':<44} {f['zenoh_missing']}")
            dds_lost = "".join(f" / {f[k]['lost']}" for k in ("dds", "dds_back_to_back") if f.get(k))
            out.append(f"{'':<44} (round trip send -> echo -> recv, two processes; 'dur' = pings; lost: "
                       f"{f['paced']['lost']} / {f['back_to_back']['lost']}{dds_lost}; CPU over the pinging)")
            for key, what in (("dds_back_to_back", "DDS"), ("zenoh_back_to_back", "Zenoh")):
                b2b = f.get(key)
                if b2b and b2b.get("mean_us"):
                    out.append(f"{'':<44} (back to back, the {what} round trip alone allows at most "
                               f"{1000.0 / b2b['mean_us']:.1f}x real time at 1 kHz: 1 ms over its mean)")
        else:
            row("3 UDP floor", f, "")
    for part, key, rows in (("scale", "pairs", "5 scale: {} pair(s), 1 kHz (worst plant)"),
                            ("rate", "control_rate_hz", "6 rate: {:g} Hz, one pair")):
        if part not in R:
            continue
        if not R[part].get("ok"):
            row(rows.split(":")[0], R[part], "")
            continue
        for r in R[part]["runs"]:
            t = list(r["timing"].values())
            worst = {
                "median_us": max((p["median_us"] or 0) for p in r["plants"].values()),
                "p99_us": max((p["p99_us"] or 0) for p in r["plants"].values()),
                "p999_us": max((p["p999_us"] or 0) for p in r["plants"].values()),
                "max_us": max((p["max_us"] or 0) for p in r["plants"].values()),
                "missed_per_mille": r["missed_per_mille_max"],
                "missed_per_mille_steady": max(((x["missed_per_mille_steady"] or 0) for x in t), default=None),
                "mean_lateness_us": max((x["mean_lateness_us"] or 0) for x in t) if t else None,
                "max_lateness_us": max((x["max_lateness_us"] or 0) for x in t) if t else None,
                "loop_rate_hz_min": min((x["loop_rate_hz_min"] or 0) for x in t) if t else None,
                "loop_rate_hz_max": max((x["loop_rate_hz_max"] or 0) for x in t) if t else None,
                "cpu_cores": r.get("cpu_cores"),
            }
            dur = o["scale_duration"] if part == "scale" else o["rate_duration"]
            row(rows.format(r[key]), worst, f"{dur:g} s", "" if r["pass"] else "  ✗")
    out.append("")
    if "stalls" in R and R["stalls"].get("ok"):
        st = R["stalls"]
        cpus = ", ".join(f"CPU {c['cpu']} {c['per_s']['1']:.2f}/s (longest {c['longest_ms']:.1f} ms)" for c in st["cpus"])
        out.append(f"7 machine: a spinning thread on every CPU, {st['seconds']:.0f} s — the CPU taken away for >= 1 ms: "
                   f"{cpus}; every CPU stopped at once (>= 1 ms): {st['pauses']} times, longest "
                   f"{st['longest_pause_ms']:.1f} ms")
        out.append("")
    if "scale" in R and R["scale"].get("ok"):
        s = R["scale"]
        per = "; ".join(f"N={r['pairs']}: " + ", ".join(fmt(p["missed_per_mille"], 2)
                                                     for p in r["plants"].values()) for r in s["runs"])
        out.append(f"scale: missed ‰ per plant — {per}")
        out.append(f"scale: largest N with every plant under {s['threshold_per_mille']:g} ‰: "
                   f"{s['largest_n_all_pass']} (of N tried: {', '.join(str(r['pairs']) for r in s['runs'])})")
    if "rate" in R and R["rate"].get("ok"):
        s = R["rate"]
        hi = s["highest_rate_hz_pass"]
        out.append(f"rate: highest control rate with under {s['threshold_per_mille']:g} ‰ missed: "
                   f"{fmt(hi) + ' Hz' if hi else 'none of ' + ', '.join(fmt(r['control_rate_hz']) for r in s['runs'])}")
    if "lockstep" in R:
        s = R["lockstep"]
        if s.get("ok"):
            a, b = s["one_process"], s["two_processes"]
            out.append(f"lockstep (a) one process, `fjr launch --lockstep`: {a['sim_s']:.3f} s simulated in "
                       f"{a['wall_s']:.2f} s wall = {fmt(a['x_real_time'], 2)}x real time "
                       f"(latency median {fmt(a.get('median_us'))} µs, max {fmt(a.get('max_us'))} µs)")
            lat = b.get("plant") or {}
            out.append(f"lockstep (b) two processes, timed on /clock: {b['sim_last_s'] - b['sim_first_s']:.3f} s "
                       f"simulated in {b['wall_s']:.2f} s wall = {fmt(b['x_real_time'], 2)}x real time "
                       f"({b['wall_incl_start_s']:.2f} s incl. start-up and discovery; latency median "
                       f"{fmt(lat.get('median_us'))} µs, max {fmt(lat.get('max_us'))} µs)")
            c = s.get("two_processes_alone")
            if c:
                out.append(f"lockstep (c) two processes, nothing else on the domain, timed by the plant's "
                           f"summary: {fmt(c.get('sim_s'), 3)} s simulated in {c['wall_s']:.2f} s wall = "
                           f"{fmt(c.get('x_real_time'), 2)}x real time")
        else:
            out.append(f"lockstep: FAILED: {s.get('error')}")
    if "zenoh" in R:
        out.extend(render_middlewares(R, o))
    out.append(f"(>{HISTOGRAM_RANGE_US}: the quantile fell beyond the plant's 1 s latency histogram, "
               f"which reports such quantiles as the maximum)")
    if report.get("interrupted"):
        out.append("INTERRUPTED: the part that was running is missing")
    rt = report["ratios"]
    if rt:
        out.append("")
        out.append("ratios: " + "; ".join(f"{k} = {fmt(v, 2)}" for k, v in rt.items()))
    for part, r in R.items():
        for w in r.get("warnings", []) if isinstance(r, dict) else []:
            out.append(f"warning ({part}): {w}")
    return "\n".join(out)


def render_middlewares(R, o):
    """DDS and Zenoh side by side, from one run: parts 1, 3, 4, 5 and 9."""
    z = R["zenoh"]
    if not z.get("ok", True) and "error" in z:
        return ["", f"9 Zenoh: FAILED: {z['error'][:300]}"]
    dds_pair, zen_pair = R.get("pair") or {}, z.get("pair") or {}
    f = R.get("floor") or {}
    lk = R.get("lockstep") or {}

    def cpu(r):
        return (r.get("cpu_cores") or {}).get("all")

    def x(r):
        return fmt(r.get("x_real_time"), 2) + "x" if r and r.get("x_real_time") else "-"

    def largest(scale, threshold=None):
        """The largest N whose every plant, and every smaller N's, missed under `threshold` ‰."""
        if not scale or not scale.get("runs"):
            return "-"
        tried = ",".join(str(r["pairs"]) for r in scale["runs"])
        n = 0
        for r in scale["runs"]:
            if r["missed_per_mille_max"] >= (threshold if threshold is not None else o.get("threshold", 1)):
                break
            n = r["pairs"]
        return f"{n} (of {tried})"

    rows = [
        ("state -> command median [µs], 1 kHz pair", fmt_q(dds_pair.get("median_us")), fmt_q(zen_pair.get("median_us"))),
        ("state -> command p99 [µs]", fmt_q(dds_pair.get("p99_us")), fmt_q(zen_pair.get("p99_us"))),
        ("missed periods [‰]", fmt(dds_pair.get("missed_per_mille"), 2), fmt(zen_pair.get("missed_per_mille"), 2)),
        ("CPU per pair [cores]", fmt(cpu(dds_pair), 2), fmt(cpu(zen_pair), 2)),
        ("lockstep, one process, no intra-process", x(z.get("dds_lockstep_launch")), x(z.get("lockstep_launch"))),
        ("lockstep, one process, intra-process (default)", x(lk.get("one_process")), x(z.get("lockstep_launch_intra"))),
        ("lockstep, two processes", x(lk.get("two_processes_alone")), x(z.get("lockstep_alone"))),
        (f"N pairs under {o.get('threshold', 1):g} ‰ missed", largest(R.get("scale")), largest(z.get("scale"))),
        ("N pairs under 10 ‰ missed", largest(R.get("scale"), 10.0), largest(z.get("scale"), 10.0)),
        ("floor: bare round trip, back to back, mean [µs]", fmt((f.get("dds_back_to_back") or {}).get("mean_us")),
         fmt((f.get("zenoh_back_to_back") or {}).get("mean_us"))),
        ("floor: bare round trip at 1 kHz, CPU [cores]", fmt(cpu(f.get("dds") or {}), 2),
         fmt(cpu(f.get("zenoh") or {}), 2)),
    ]
    out = ["", "9 DDS and Zenoh side by side (this run; Zenoh through a router on 7447, peers on the loopback):"]
    out.append(f"{'':<50} {'DDS (RustDDS)':>14} {'Zenoh':>14}")
    for name, a, b in rows:
        out.append(f"{name:<50} {a:>14} {b:>14}")
    for r in (z.get("scale") or {}).get("runs", []):
        out.append(f"{'':<50} Zenoh N={r['pairs']}: worst plant missed {fmt(r['missed_per_mille_max'], 2)} ‰, "
                   f"CPU {fmt(cpu(r), 2)} cores{'' if r['pass'] else '  ✗'}")
    return out


def median_report(reports):
    """One report whose every number is the median of the same number in `reports` (runs of the
    same options: same parts, same N and rates); lists are matched by position, other values are
    the first run's. `runs` lists each run's date and JSON."""
    def med(values):
        if all(isinstance(v, bool) for v in values):
            return all(values)
        nums = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if nums and len(nums) == len(values):
            m = statistics.median(nums)
            return int(m) if all(isinstance(v, int) for v in nums) and m == int(m) else m
        if all(isinstance(v, dict) for v in values):
            keys = [k for k in values[0] if all(k in v for v in values)]
            return {k: med([v[k] for v in values]) for k in keys}
        if all(isinstance(v, list) for v in values) and len({len(v) for v in values}) == 1:
            return [med(list(xs)) for xs in zip(*values)]
        return values[0]

    out = med(reports)
    out["runs"] = [{"date": r["date"], "git_head": r["machine"].get("git_head"), "json": r.get("_path")}
                   for r in reports]
    return out


# (label, path into results, key) of the figures whose range over the runs is printed
RANGES = [
    ("1 pair median", ("pair",), "median_us"), ("1 pair p99", ("pair",), "p99_us"),
    ("1 pair missed", ("pair",), "missed_per_mille"),
    ("2 rclpy median", ("rclpy",), "median_us"), ("2 rclpy missed", ("rclpy",), "missed_per_mille"),
    ("3 UDP floor median", ("floor", "paced"), "median_us"), ("3 DDS floor median", ("floor", "dds"), "median_us"),
    ("3 UDP floor missed", ("floor", "paced"), "missed_per_mille"),
    ("3 DDS floor missed", ("floor", "dds"), "missed_per_mille"),
    ("7 machine gaps >= 1 ms per s", ("stalls",), "gaps_1ms_per_s"),
    ("7 machine longest gap ms", ("stalls",), "longest_ms"),
    ("4a lockstep one process", ("lockstep", "one_process"), "x_real_time"),
    ("4b lockstep two processes", ("lockstep", "two_processes"), "x_real_time"),
    ("4c lockstep two processes alone", ("lockstep", "two_processes_alone"), "x_real_time"),
]


def _get(r, path, key):
    for p in path:
        r = (r or {}).get(p)
    return None if r is None else r.get(key)


def git_head(bin_dir):
    """The commit of the worktree that holds `bin_dir` (…/target/release), if it is one."""
    try:
        return subprocess.run(["git", "-C", str(Path(bin_dir).parents[1]), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10).stdout.strip() or None
    except (OSError, IndexError, subprocess.SubprocessError):
        return None


def render_baseline(report):
    """This build against the baseline measured in the same invocation, figure by figure."""
    b = report["baseline"]
    rows = RANGES + [("1 pair CPU, plant cores", ("pair", "cpu_cores"), "plants"),
                     ("1 pair CPU, controller cores", ("pair", "cpu_cores"), "controllers"),
                     ("1 pair CPU, both cores", ("pair", "cpu_cores"), "all")]
    out = [f"this build ({(report['machine'].get('git_head') or '?')[:12]}) against the baseline "
           f"({b.get('git_head')}, {b['bin_dir']}), each part run first with the baseline's binaries:",
           f"{'figure':40} {'baseline':>12} {'this build':>12} {'change':>9}"]
    for part in report["options"]["part_list"]:
        for who, R in (("baseline", b["results"]), ("this build", report["results"])):
            if not (R.get(part) or {}).get("ok"):
                out.append(f"{who}: part {part} FAILED: {(R.get(part) or {}).get('error')}")
    for label, path, key in rows:
        x, y = _get(b["results"], path, key), _get(report["results"], path, key)
        if x is None and y is None:
            continue
        ch = f"{100 * (y - x) / x:+.1f} %" if isinstance(x, (int, float)) and isinstance(y, (int, float)) and x else "-"
        out.append(f"{label:40} {fmt(x, 2):>12} {fmt(y, 2):>12} {ch:>9}")
    return "\n".join(out)


def render_ranges(reports):
    """min–max over the runs of the main figures, and of the worst plant per N and per rate."""
    get = _get
    lines = []
    for label, path, key in RANGES:
        vals = [get(r["results"], path, key) for r in reports]
        if all(isinstance(v, (int, float)) for v in vals):
            lines.append(f"{label}: {min(vals):.4g}–{max(vals):.4g} ({', '.join(f'{v:.4g}' for v in vals)})")
    for part, unit_key, unit in (("scale", "pairs", "pairs"), ("rate", "control_rate_hz", "Hz")):
        runs = [r["results"].get(part, {}).get("runs", []) for r in reports]
        for xs in zip(*runs):
            vals = [x["missed_per_mille_max"] for x in xs]
            lines.append(f"{part} {xs[0][unit_key]:g} {unit}, worst plant missed ‰: {min(vals):.4g}–{max(vals):.4g}")
    return lines


def ratios(R):
    r = {}
    pair, rc, fl = R.get("pair", {}), R.get("rclpy", {}), R.get("floor", {})
    if pair.get("ok") and rc.get("ok"):
        r["median ours/rclpy"] = ratio(pair["median_us"], rc["median_us"])
        r["missed ours/rclpy"] = ratio(pair["missed_per_mille"], rc["missed_per_mille"])
    if pair.get("ok") and fl.get("ok"):
        r["median ours/floor"] = ratio(pair["median_us"], fl["median_us"])
        if fl.get("dds"):
            r["median ours/DDS floor"] = ratio(pair["median_us"], fl["dds"]["median_us"])
            r["missed ours/DDS floor"] = ratio(pair["missed_per_mille"], fl["dds"].get("missed_per_mille"))
    if rc.get("ok") and fl.get("ok"):
        r["median rclpy/floor"] = ratio(rc["median_us"], fl["median_us"])
    return r


# ----------------------------------------------------------------------------------------------


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="scripts/bench", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="parts: " + ", ".join(f"{i + 1}={p}" for i, p in enumerate(PARTS)))
    ap.add_argument("--quick", action="store_true",
                    help="short durations for trying it out (5 s runs, 3000 pings, N = 1, 2, rates 1, 2 kHz)")
    ap.add_argument("--parts", default=",".join(PARTS),
                    help="comma-separated parts, by name or number (default: all)")
    ap.add_argument("--json", type=Path, default=REPO / "target" / "bench" / "bench.json")
    ap.add_argument("--duration", type=float, help="seconds of parts 1 and 2 (default 60; quick 5)")
    ap.add_argument("--floor-count", type=int, help="pings of part 3 (default 60000; quick 3000)")
    ap.add_argument("--floor-rate", type=float, default=1000.0, help="ping rate of part 3's paced run [Hz]")
    ap.add_argument("--floor-size", type=int, help="payload bytes (default: the measured JointState CDR size)")
    ap.add_argument("--lockstep-sim", type=float, default=12.0, help="simulated seconds of part 4")
    ap.add_argument("--scale-n", help="pair counts of part 5 (default 1,2,4,8; quick 1,2)")
    ap.add_argument("--scale-duration", type=float, help="seconds per N (default 20; quick 5)")
    ap.add_argument("--scale-stop-early", action="store_true",
                    help="stop part 5 at the first N where a plant misses >= the threshold")
    ap.add_argument("--rates", help="control rates of part 6 [Hz] (default 1000,2000,4000; quick 1000,2000)")
    ap.add_argument("--rate-duration", type=float, help="seconds per rate (default 20; quick 5)")
    ap.add_argument("--threshold", type=float, default=1.0, help="missed-period threshold [‰] of parts 5, 6")
    ap.add_argument("--realtime-priority", type=int, default=0,
                    help="SCHED_FIFO priority of every loop (realtime.priority; 0 = normal scheduling)")
    ap.add_argument("--cpu", type=int, default=-1, help="CPU of every loop (realtime.cpu; -1 = any)")
    ap.add_argument("--cpu-dma-latency", type=int, default=-1,
                    help="PM QoS CPU wake-up latency [µs] for every node (realtime.cpu_dma_latency) and the "
                         "bench itself (/dev/cpu_dma_latency, needs root; -1 = leave it)")
    ap.add_argument("--dds-floor-count", type=int, help="pings of part 3's DDS floor (default 60000, a minute as part 1; quick 3000)")
    ap.add_argument("--stall-seconds", type=float,
                    help="seconds of part 7, the machine's own stalls (default 60; quick 10)")
    ap.add_argument("--discovery-timeout", type=float, default=30.0,
                    help="seconds to wait for a plant's first command")
    ap.add_argument("--part-timeout", type=float, help="override every part's timeout [s]")
    ap.add_argument("--domain-base", type=int, default=150, help="first ROS_DOMAIN_ID (one per scenario)")
    ap.add_argument("--build", action="store_true", help="cargo build --release -q --bins --examples first")
    ap.add_argument("--runs", type=int, default=1,
                    help="run everything this many times (each run's JSON beside --json as -1, -2, ...), then "
                         "print and write the medians (--json)")
    ap.add_argument("--median", type=Path, nargs="+", metavar="JSON",
                    help="only print the medians of earlier runs' JSON (runs nothing)")
    ap.add_argument("--render", type=Path, metavar="JSON",
                    help="only print the table of an earlier run's JSON (runs nothing)")
    ap.add_argument("--baseline", type=Path, metavar="DIR",
                    help="also measure the build in DIR (a worktree of an earlier commit, or its target/release), "
                         "each part first with its binaries, then with this build's, in this one invocation; "
                         "the table compares them")
    ap.add_argument("--no-reexec", action="store_true",
                    help="refuse (exit 2) instead of re-running under scripts/netns when not isolated")
    a = ap.parse_args(argv)
    q = a.quick
    a.duration = a.duration if a.duration is not None else (5.0 if q else 60.0)
    a.floor_count = a.floor_count if a.floor_count is not None else (3000 if q else 60000)
    a.dds_floor_count = a.dds_floor_count if a.dds_floor_count is not None else (3000 if q else 60000)
    a.stall_seconds = a.stall_seconds if a.stall_seconds is not None else (10.0 if q else 60.0)
    a.scale_duration = a.scale_duration if a.scale_duration is not None else (5.0 if q else 20.0)
    a.rate_duration = a.rate_duration if a.rate_duration is not None else (5.0 if q else 20.0)
    a.scale_n = [int(x) for x in (a.scale_n or ("1,2" if q else "1,2,4,8")).split(",") if x.strip()]
    a.rates = [float(x) for x in (a.rates or ("1000,2000" if q else "1000,2000,4000")).split(",") if x.strip()]
    parts = []
    for p in a.parts.split(","):
        p = p.strip()
        if not p:
            continue
        p = PART_NUMBERS.get(p[0], p) if p[0].isdigit() else p
        if p not in PARTS:
            ap.error(f"unknown part {p!r} (parts: {', '.join(PARTS)} or 1-{len(PARTS)})")
        if p not in parts:
            parts.append(p)
    a.part_list = parts
    if a.baseline is not None:
        d = a.baseline.resolve()
        a.baseline = d if (d / "fjr_plant_node").is_file() else d / "target" / "release"
        if not (a.baseline / "fjr_plant_node").is_file():
            ap.error(f"--baseline {d}: no fjr_plant_node there or in its target/release (build it first)")
    return a


def main(argv):
    args = parse_args(argv)
    if args.render:
        print(render(json.loads(args.render.read_text())))
        return 0
    if args.median:
        print_medians([load_report(p) for p in args.median], None)
        return 0
    ensure_isolated(argv, args.no_reexec)
    if args.build:
        subprocess.run(["cargo", "build", "--release", "-q", "--bins", "--examples"], cwd=REPO, check=True)
    need = {PLANT, CONTROLLER}
    if "floor" in args.part_list:
        need.update((UDP_FLOOR, DDS_FLOOR))
    if "lockstep" in args.part_list:
        need.add(FJR)
    if "stalls" in args.part_list:
        need.add(STALLS)
    missing = [str(p) for p in sorted(need) if not os.access(p, os.X_OK)]
    if missing:
        sys.stderr.write(f"bench: missing binaries: {', '.join(missing)}\n"
                         f"       build them: cargo build --release -q --bins --examples\n")
        return 2
    if args.runs > 1:
        return run_repeated(argv, args)
    date = datetime.datetime.now(datetime.timezone.utc).astimezone()
    logdir = REPO / "target" / "bench" / "logs" / date.strftime("%Y%m%d-%H%M%S")
    logdir.mkdir(parents=True, exist_ok=True)
    bench = Bench(args, logdir)
    # The baseline on domains of its own, after this build's, and logs beside them.
    base = (Bench(args, logdir / "baseline", args.baseline, args.domain_base + 40)
            if args.baseline else None)

    def on_term(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    # SIGINT explicitly too: started in the background by a non-interactive shell, we would inherit
    # it ignored (and hand that on to the children, which must stop on it).
    signal.signal(signal.SIGINT, on_term)
    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGHUP, on_term)
    print(f"bench: parts {', '.join(args.part_list)}; logs in {logdir.relative_to(REPO)}", flush=True)
    pm_qos = None
    if args.cpu_dma_latency >= 0:
        try:  # held until the bench exits (the file stays open)
            pm_qos = open("/dev/cpu_dma_latency", "wb", buffering=0)
            pm_qos.write(args.cpu_dma_latency.to_bytes(4, sys.byteorder, signed=True))
        except OSError as e:
            sys.stderr.write(f"bench: --cpu-dma-latency {args.cpu_dma_latency}: {e}\n")
            return 2
    t0 = time.monotonic()
    interrupted = False
    try:
        for part in args.part_list:
            if base:
                base.log(f"baseline {args.baseline}:")
                base.run(part)
            bench.run(part)
    except KeyboardInterrupt:
        interrupted = True
        print("\nbench: interrupted; stopping processes", flush=True)
    finally:
        Proc.kill_leftovers()
    opts = {k: v for k, v in vars(args).items() if k not in ("json",)}
    report = {
        "date": date.isoformat(timespec="seconds"),
        "machine": machine_info(),
        "options": {**opts, "part_list": args.part_list},
        "isolated": not non_loopback_up(),
        "interfaces": interfaces(),
        "bench_wall_s": round(time.monotonic() - t0, 1),
        "interrupted": interrupted,
        "results": bench.results,
        "ratios": ratios(bench.results),
        "log_dir": str(logdir.relative_to(REPO)),
        "baseline": ({"bin_dir": str(args.baseline), "git_head": git_head(args.baseline),
                      "results": base.results} if base else None),
        "notes": {
            "latency": "plant-side, in the loop: from publishing state k to receiving the command stamped k",
            "missed": "periods whose answer was not there when the next state went out",
            "lateness": "plant wake-up after each absolute deadline, /diagnostics windows while running, first "
                        "running window (discovery) dropped",
            "floor": "UDP round trip send->echo->recv between two processes on loopback; paced run at "
                     "--floor-rate, back-to-back run as fast as possible",
            "lockstep_b": "simulated time per wall time between the first /clock > 0 and the first /clock >= sim_s, "
                          "as seen by a best-effort rclpy /clock subscriber in the bench process",
        },
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=2, default=str) + "\n")
    print()
    print(render(report))
    if base:
        print()
        print(render_baseline(report))
    print(f"\njson: {args.json}")
    failed = [p for p, r in bench.results.items() if not r.get("ok")]
    if failed:
        print(f"bench: parts failed: {', '.join(failed)}", file=sys.stderr)
    return 130 if interrupted else (1 if failed else 0)


def load_report(path):
    r = json.loads(Path(path).read_text())
    r["_path"] = str(path)
    return r


def print_medians(reports, out):
    m = median_report(reports)
    print(f"medians of {len(reports)} runs: " + ", ".join(f"{r['date']} ({r['json']})" for r in m["runs"]))
    print(render(m))
    print("\nrange over the runs (min–max, then each run):")
    for line in render_ranges(reports):
        print("  " + line)
    if out is not None:
        out.write_text(json.dumps(m, indent=2, default=str) + "\n")
        print(f"\njson (medians): {out}")


def run_repeated(argv, args):
    """`--runs N`: this bench N times in a row (already isolated), then the medians."""
    base = [a for i, a in enumerate(argv) if not (a.startswith("--runs") or a.startswith("--json")
                                                 or (i > 0 and argv[i - 1] in ("--runs", "--json")))]
    paths, rc = [], 0
    for i in range(1, args.runs + 1):
        path = args.json.with_name(f"{args.json.stem}-{i}{args.json.suffix}")
        print(f"bench: run {i} of {args.runs} -> {path}", flush=True)
        cp = subprocess.run([sys.executable, str(Path(__file__).resolve()), *base, "--no-reexec", "--json", str(path)])
        rc = rc or cp.returncode
        if cp.returncode == 130:
            return 130
        paths.append(path)
    print()
    print_medians([load_report(p) for p in paths if p.exists()], args.json)
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
