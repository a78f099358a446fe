"""The node pair across two hosts: plant and controller in two network namespaces joined by a veth pair,
realtime at 1 kHz, through link loss, a partition and process faults (issue 8; docs/RELIABILITY.md).

The robot's host runs fjr_plant_node and a bystander (observe.py, rclpy) that reads what a user's script
there would read: /joint_states, /diagnostics, fjr/torque_cmd, fjr/controller/mode. The control host
runs fjr_controller_node. Faults: nftables loss on the veth (twohosts.py), signals to the processes.
Every namespace, veth and nftables table is gone when the test ends, pass or fail (checked).
"""
import csv
import json
import os
import re
import signal
import subprocess
import time

import pytest

from conftest import BIN_DIR, PAPER, Q_D, REGULATION, REPO, poll_until
from twohosts import TwoHosts

OBSERVER = REPO / "tests" / "interop" / "observe.py"
PLANT = "fjr_plant_node: simulation loop"
CONTROLLER = "fjr_controller_node: control loop"
# The plant's 2 % band: 2 % of the step q_d - q(0), q(0) = (0, 0) (the metric of fjr sim).
BAND = (0.02 * Q_D[0], 0.02 * Q_D[1])
# Diagnostics at 10 Hz so that detection is seen within 0.1 s of the plant's own time.
FAST_DIAG = {"diagnostics_period": "0.1"}


class Watch:
    """What the bystander printed so far, read as it comes (observe.py's JSON lines)."""

    def __init__(self, proc, procs):
        self.proc = proc
        self.procs = procs
        self._f = open(proc.out_path, "r")
        self._buf = ""
        self.q = []  # (stamp ns, q1, q2)
        self.tau = []  # (stamp ns, tau1, tau2, monotonic s)
        self.applied = []  # (stamp ns, tau1, tau2): motor_states effort
        self.modes = []  # (mode, monotonic s)
        self.plant = []  # (monotonic s at reading, stamp ns, values, level, message)
        self.ctrl = []
        self.ready = False

    def poll(self):
        self._buf += self._f.read()
        *lines, self._buf = self._buf.split("\n")
        now = time.monotonic()
        for line in lines:
            e = json.loads(line)
            k = e["k"]
            if k == "q":
                self.q.append((e["stamp"], *e["q"]))
            elif k == "tau":
                self.tau.append((e["stamp"], *e["tau"], e["at"]))
            elif k == "applied":
                self.applied.append((e["stamp"], *e["tau"]))
            elif k == "mode":
                self.modes.append((e["mode"], e["at"]))
            elif k == "diag" and e["name"] == PLANT:
                self.plant.append((now, e["stamp"], e["v"], e["level"], e["msg"]))
            elif k == "diag" and e["name"] == CONTROLLER:
                self.ctrl.append((now, e["stamp"], e["v"], e["level"], e["msg"]))
            elif k == "ready":
                self.ready = True

    def wait(self, cond, timeout, what):
        poll_until(self.poll, cond, timeout, what, self.procs, lambda: self.plant[-1][2] if self.plant else None)

    def t(self):
        """The plant's scenario time in its latest status (-1 before any)."""
        return float(self.plant[-1][2]["scenario_time_s"]) if self.plant else -1.0

    def wait_t(self, t, timeout, what=None):
        self.wait(lambda: self.t() >= t, timeout, what or f"scenario time {t} s")

    def plant_sum(self, key, since=0):
        return sum(int(x[2][key]) for x in self.plant[since:])

    def plant_last(self, key):
        return self.plant[-1][2][key]

    def scenario_q(self, since_ns=0):
        """[(scenario t, q1, q2)]: stamps mapped to scenario time through the statuses (each carries
        the wall stamp and scenario time of one moment; the nearest earlier status is used). Only
        samples and statuses stamped from `since_ns` on (a restarted plant)."""
        anchors = sorted((s, float(v["scenario_time_s"])) for _, s, v, *_ in self.plant
                         if s >= since_ns and v["phase"] != "braked, waiting for the first torque command")
        out, j = [], 0
        for stamp, q1, q2 in (x for x in self.q if x[0] >= since_ns):
            while j + 1 < len(anchors) and anchors[j + 1][0] <= stamp:
                j += 1
            if anchors and anchors[j][0] <= stamp + 200_000_000:
                s0, t0 = anchors[j]
                out.append((t0 + (stamp - s0) * 1e-9, q1, q2))
        return out


def in_band(q1, q2):
    return abs(q1 - Q_D[0]) <= BAND[0] and abs(q2 - Q_D[1]) <= BAND[1]


def settled_from(samples, t_from, t_to):
    """The time after which every sample up to t_to is inside the band (None: not settled by t_to)."""
    window = [s for s in samples if t_from <= s[0] <= t_to]
    assert window, f"no joint_states between {t_from} and {t_to} s"
    outside = [s[0] for s in window if not in_band(s[1], s[2])]
    if not outside:
        return window[0][0]
    if outside[-1] >= window[-1][0]:
        return None
    return outside[-1]


@pytest.fixture
def net():
    n = TwoHosts()
    yield n
    n.close()
    assert n.robot.holder.poll() is not None and n.control.holder.poll() is not None


DDS_THREADS = ("RustDDS Partici", "RustDDS discove")  # as fjr_ros::sentinel names them


def dds_threads_alive(pid):
    """Whether process `pid` still has each of RustDDS's long-lived threads (from /proc)."""
    names = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except FileNotFoundError:
        return False  # it has just exited
    for task in tasks:
        try:
            with open(f"/proc/{pid}/task/{task}/comm") as f:
                names.append(f.read())
        except OSError:
            continue  # the thread ended meanwhile
    return all(any(n.startswith(prefix) for n in names) for prefix in DDS_THREADS)


def start_node(launch, net, kind, name, files, params=None):
    """fjr_plant_node on the robot's host or fjr_controller_node on the control host."""
    host = net.robot if kind == "plant" else net.control
    return launch(kind, name=name, params_files=files, params={**FAST_DIAG, **(params or {})}, prefix=host.enter)


def start_pair(launch, net, plant_params=None, ctrl_params=None, files=(PAPER,)):
    plant = start_node(launch, net, "plant", "plant", files, plant_params)
    obs = launch.script("observer", OBSERVER, prefix=net.robot.enter)
    w = Watch(obs, [plant, obs])
    w.wait(lambda: w.ready and w.plant, 30, "the bystander hearing the plant's status")
    ctrl = start_node(launch, net, "controller", "controller", files, ctrl_params)
    w.procs.append(ctrl)
    return plant, ctrl, w


# Offline (fjr sim, 16 s) the paper's run is back inside the band from 12.74 s on.
SETTLE_BY = 14.0
END = 16.0


@pytest.mark.parametrize("loss", [0, 5, 20, 30])
def test_paper_scenario_across_two_hosts_under_random_loss(launch, net, loss):
    assert net.robot.interfaces() == sorted(["lo", net.robot.ifname])
    assert net.control.interfaces() == sorted(["lo", net.control.ifname])
    net.set_loss(loss)
    if loss:
        assert f"numgen random mod 100 < {loss} drop" in net.ruleset()
    plant, ctrl, w = start_pair(launch, net)
    # Discovery across the veth: the controller's answers release the brake.
    w.wait(lambda: w.plant and w.plant_last("phase") == "running", 30, "the plant running on the controller's "
                                                                       "commands across the link")
    w.wait_t(END, END + 30)
    modes = [m for m, _ in w.modes]
    assert "compliance" in modes, modes
    assert modes[-1] == "vibration_suppression", modes
    assert modes.index("compliance") < len(modes) - 1
    q = w.scenario_q()
    settled = settled_from(q, 8.5, END - 0.2)
    worst = max((max(abs(a - Q_D[0]) / BAND[0], abs(b - Q_D[1]) / BAND[1]) for t, a, b in q
                 if SETTLE_BY <= t <= END - 0.2), default=None)
    missed = w.plant_sum("missed_periods")
    published = w.plant_sum("states_published")
    trips = int(w.plant_last("watchdog_trips"))
    print(f"\nloss {loss} %: settled from {settled} s, worst |e|/band after {SETTLE_BY} s {worst:.2f}, "
          f"missed {missed}/{published} = {1000 * missed / max(published, 1):.1f} per mille, "
          f"watchdog trips {trips}, controller stale events {w.ctrl[-1][2]['stale_events'] if w.ctrl else '?'}")
    assert settled is not None and settled <= SETTLE_BY, f"not settled in the 2 % band by {SETTLE_BY} s: {settled}"
    if loss <= 20:
        assert trips == 0, w.plant[-1][2]
    if loss:
        # The loss shows on /diagnostics: periods whose answer did not come.
        assert missed > 0


LOCKSTEP_T = 9.0  # through the push (7-8.5 s) and back to vibration suppression


def test_lockstep_over_a_lossy_link_reproduces_the_offline_run(launch, net, tmp_path):
    """In lockstep the plant steps only on the answer to its current state and sends that state
    again when no answer comes (20 ms); the controller answers a state it has answered before with
    the same command. So loss slows the run down but cannot change it: across the veth at 5 % loss
    each way, every joint_states sample the bystander received equals the offline run's (`fjr sim`)
    at the same period, bit for bit, and the controller answered resent states (the lost commands)."""
    net.set_loss(5)
    lockstep = {"clock_mode": "lockstep"}
    plant, ctrl, w = start_pair(launch, net, plant_params=lockstep, ctrl_params=lockstep)
    w.wait_t(LOCKSTEP_T, 120, f"lockstep to {LOCKSTEP_T} s over the lossy link")
    csv_path = tmp_path / "offline.csv"
    r = subprocess.run([str(BIN_DIR / "fjr"), "sim", "--params-file", str(PAPER), "--duration",
                        str(LOCKSTEP_T), "--csv", str(csv_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with open(csv_path) as f:
        offline = [(float(r["q1"]), float(r["q2"])) for r in csv.DictReader(f)]
    got = {round(stamp * 1e-6): (a, b) for stamp, a, b in w.q}  # stamps are k·dt: k at 1 kHz
    compared = [k for k in got if k < len(offline)]
    worst = max(max(abs(got[k][0] - offline[k][0]), abs(got[k][1] - offline[k][1])) for k in compared)
    repeated = int(w.ctrl[-1][2]["states_repeated"])
    report("lockstep at 5 % loss", periods_compared=len(compared), worst_abs_diff_rad=f"{worst:.1e}",
           states_answered_again=repeated, modes=",".join(m for m, _ in w.modes))
    # Equal at whatever the bystander received (a slow one may lose some: rclpy keep-last).
    assert len(compared) >= 0.5 * LOCKSTEP_T * 1000, len(compared)
    assert worst == 0.0, f"{worst:e}"  # bit for bit: the same core, the same order of operations
    assert repeated > 0, "no command was lost: the resend path was not exercised"
    assert "compliance" in [m for m, _ in w.modes]


# --- faults during regulation (config/scenarios/regulation.yaml: no force events) ---------------

LOG_LINE = re.compile(r"^\[(\w+)\] \[(\d+)\.(\d+)\] \[[^\]]*\]: (.*)$")
WARN = 1
TIMEOUT = 0.1  # watchdog.timeout and state_timeout of config/paper.yaml
TORQUE_LIMIT = 30.0  # torque_limit.max of config/paper.yaml [N m]
REG = (PAPER, REGULATION)


def log_time(proc, text, after):
    """Wall time (s) of the process's first log line containing `text` at or after `after`; None."""
    for line in proc.stderr().splitlines():
        m = LOG_LINE.match(line)
        if m and text in m.group(4):
            t = int(m.group(2)) + int(m.group(3)) * 1e-9
            if t >= after:
                return t
    return None


def wait_log(w, proc, text, after, timeout):
    w.wait(lambda: log_time(proc, text, after) is not None, timeout, f"{proc.name} logging '{text}'")
    return log_time(proc, text, after)


def assert_detected_on_timeout(after):
    """A silence is detected when its timeout has run from the last sample before the fault (which
    left at most a period or two before it), not before; 0.1 s of slack for this loaded VM."""
    assert TIMEOUT - 0.005 <= after <= TIMEOUT + 0.1, f"detected {after:.3f} s after the fault"


def err(q1, q2):
    return max(abs(q1 - Q_D[0]), abs(q2 - Q_D[1]))


def max_err(w, t_from, t_to):
    """Largest |q - q_d| (per joint, rad) of the samples stamped in [t_from, t_to] (wall s)."""
    e = [err(a, b) for s, a, b in w.q if t_from <= s * 1e-9 <= t_to]
    assert e, f"no joint_states between {t_from} and {t_to}"
    return max(e)


def resume_step(w, at):
    """The largest change of the applied torque between consecutive periods in the 0.5 s after `at`
    (wall s), as the plant measured it period by period (max_torque_step_Nm of its 10 Hz windows,
    whatever the bystander received), and the largest |applied torque| the bystander saw there."""
    w.wait(lambda: w.plant and w.plant[-1][1] * 1e-9 >= at + 0.6, 10, "the plant's statuses after the resumption")
    windows = [float(x[2]["max_torque_step_Nm"]) for x in w.plant if at <= x[1] * 1e-9 <= at + 0.6]
    # The first of them holds the resumption's own period.
    assert windows, "no plant status in the 0.6 s after the resumption"
    a = [x for x in w.applied if at - 0.01 <= x[0] * 1e-9 <= at + 0.5]
    peak = max((max(abs(x[1]), abs(x[2])) for x in a), default=0.0)
    return max(windows), peak


def wait_settled(w, what):
    """Runs until the arm is at q_d: 1 s of joint_states inside the 2 % band (half a second was once
    met on the way in, at 3.5 s of regulation, with the arm still leaving the band after it)."""
    def ok():
        recent = [x for x in w.q if x[0] >= w.q[-1][0] - 1_000_000_000] if w.q else []
        return len(recent) > 800 and all(in_band(a, b) for _, a, b in recent)
    w.wait(ok, 30, what)


def wait_trips(w, n, after):
    """Waits for a plant status stamped after `after` (wall s) that counts `n` watchdog trips, and
    returns it (the statuses come at 10 Hz: one read just after an event may predate it)."""
    w.wait(lambda: w.plant and w.plant[-1][1] * 1e-9 > after and int(w.plant_last("watchdog_trips")) >= n, 10,
           f"a plant status counting {n} watchdog trips")
    return int(w.plant_last("watchdog_trips"))


def report(name, **figures):
    print(f"\n[fault] {name}: " + ", ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}"
                                        for k, v in figures.items()))


def test_two_s_partition_trips_the_watchdog_and_both_resume(launch, net):
    plant, ctrl, w = start_pair(launch, net, files=REG)
    wait_settled(w, "the arm settled at q_d before the partition")
    t0 = time.time()
    net.set_loss(100)
    tripped = wait_log(w, plant, "watchdog: controller silent", t0, 5)
    stale = wait_log(w, ctrl, "stopped commanding until states resume", t0, 5)
    w.wait(lambda: time.time() >= t0 + 2.0, 5, "the 2 s partition")
    t1 = time.time()
    net.set_loss(0)
    resumed = wait_log(w, plant, "running", t1, 10)
    ctrl_resumed = wait_log(w, ctrl, "states resumed", t1, 10)
    wait_settled(w, "the arm back at q_d after the partition")
    trips = wait_trips(w, 1, resumed)
    bound = max_err(w, t0, t1)
    step, peak = resume_step(w, resumed)
    report("partition 2 s", plant_detect_s=tripped - t0, controller_detect_s=stale - t0,
           plant_resume_s=resumed - t1, controller_resume_s=ctrl_resumed - t1, max_err_rad=bound,
           resume_torque_step_Nm=step, trips=trips)
    assert trips == 1
    assert_detected_on_timeout(tripped - t0)
    assert_detected_on_timeout(stale - t0)
    assert bound < 0.05, "braked, the arm stays where it was"
    assert step <= TORQUE_LIMIT and peak <= TORQUE_LIMIT


def test_controller_sigkill_then_a_new_controller_takes_over(launch, net):
    plant, ctrl, w = start_pair(launch, net, files=REG)
    wait_settled(w, "the arm settled at q_d")
    t0 = time.time()
    ctrl.signal(signal.SIGKILL)
    w.procs.remove(ctrl)
    tripped = wait_log(w, plant, "watchdog: controller silent", t0, 5)
    w.wait(lambda: time.time() >= t0 + 1.0, 5, "a second without a controller")
    t1 = time.time()
    ctrl2 = start_node(launch, net, "controller", "controller2", REG)
    w.procs.append(ctrl2)
    resumed = wait_log(w, plant, "running", t1, 30)
    wait_settled(w, "the arm back at q_d under the new controller")
    step, peak = resume_step(w, resumed)
    bound = max_err(w, t0, resumed)
    report("controller SIGKILL", plant_detect_s=tripped - t0, new_controller_to_running_s=resumed - t1,
           max_err_rad=bound, resume_torque_step_Nm=step)
    assert wait_trips(w, 1, resumed) == 1
    assert_detected_on_timeout(tripped - t0)
    assert bound < 0.05
    assert step <= TORQUE_LIMIT and peak <= TORQUE_LIMIT


def test_plant_sigkill_then_a_restarted_plant_is_picked_up(launch, net):
    plant, ctrl, w = start_pair(launch, net, files=REG)
    wait_settled(w, "the arm settled at q_d")
    t0 = time.time()
    plant.signal(signal.SIGKILL)
    w.procs.remove(plant)
    stale = wait_log(w, ctrl, "stopped commanding until states resume", t0, 5)
    w.wait(lambda: time.time() >= t0 + 1.0, 5, "a second without a plant")
    # Stopped commanding: no command leaves the controller after it detected the silence.
    late = [x for x in w.tau if x[0] * 1e-9 > stale]
    assert not late, f"{len(late)} commands after the controller saw the states stop"
    t1 = time.time()
    plant2 = start_node(launch, net, "plant", "plant2", REG)
    w.procs.append(plant2)
    resumed = wait_log(w, ctrl, "states resumed: commanding again (observer restarted)", t1, 30)
    running = wait_log(w, plant2, "running", t1, 30)
    since = int(t1 * 1e9)
    # The new plant starts braked from q(0) = (0, 0) at scenario time 0 and is regulated to q_d.
    w.wait(lambda: w.t() >= 5.0 and w.plant[-1][1] >= since, 30, "the new plant's scenario time 5 s")
    q = w.scenario_q(since)
    settled = settled_from(q, 0.0, 5.0)
    report("plant SIGKILL", controller_detect_s=stale - t0, restarted_plant_to_answered_s=resumed - t1,
           restarted_plant_running_s=running - t1, settled_s=settled if settled is not None else -1.0)
    assert_detected_on_timeout(stale - t0)
    assert w.plant_last("watchdog_trips") == "0"
    # Offline (a fresh controller) regulation settles at 2.75 s; this controller keeps its adaptive
    # estimates from the first plant.
    assert settled is not None and settled <= 4.5, settled


@pytest.mark.parametrize("who", ["controller", "plant"])
def test_sigstop_for_one_s_is_a_missing_peer_then_recovered(launch, net, who):
    plant, ctrl, w = start_pair(launch, net, files=REG)
    wait_settled(w, "the arm settled at q_d")
    target = ctrl if who == "controller" else plant
    t0 = time.time()
    target.signal(signal.SIGSTOP)
    w.wait(lambda: time.time() >= t0 + 1.0, 5, "a second stopped")
    t1 = time.time()
    target.signal(signal.SIGCONT)
    if who == "controller":
        detected = wait_log(w, plant, "watchdog: controller silent", t0, 5)
    else:
        detected = wait_log(w, ctrl, "stopped commanding until states resume", t0, 5)
    # Either the stopped process carries on, or its DDS threads ended on the EINTR that follows
    # SIGCONT (RustDDS, see fjr_ros::sentinel) and it stops with an error; then we are the
    # supervisor that starts it again (`ros2 launch` respawn).
    w.procs.remove(target)
    w.wait(lambda: not target.alive() or log_time(plant, "running", max(t1, detected)) is not None, 15,
           f"the plant running again or the {who} stopping")
    # The loop running again does not tell: the discovery thread may have ended while the event
    # loop carries on, and the node's sentinel looks only once a second. The threads tell: every
    # thread of the stopped process has run since SIGCONT (its epoll_wait returned then).
    if target.alive() and not dds_threads_alive(target.popen.pid):
        w.wait(lambda: not target.alive(), 5, f"the {who} stopping on its ended DDS threads")
    restarted = not target.alive()
    if restarted:
        target.killed = True  # its non-zero exit is the documented reaction
        assert target.popen.returncode == 1, target.popen.returncode
        assert "DDS event loop of this process has ended" in target.stderr()
        t2 = time.time()
        if who == "controller":
            again = start_node(launch, net, "controller", "controller2", REG)
        else:
            again = start_node(launch, net, "plant", "plant2", REG)
            plant = again
        w.procs.append(again)
        resumed = wait_log(w, plant, "running", t2, 30)
    else:
        w.procs.append(target)
        resumed = log_time(plant, "running", max(t1, detected))
    wait_settled(w, "the arm back at q_d")
    if restarted and who == "plant":
        expected = 0  # a new plant
    elif restarted:
        # The silence of the stop, and, when the old controller's event loop outlived its discovery
        # thread and it commanded again until its sentinel stopped it, the silence after that.
        resumed_old = log_time(plant, "running", max(t1, detected))
        expected = 1 + (resumed_old is not None and resumed_old < t2)
    else:
        expected = 1  # the silence of the stop (a stopped plant sees it when it wakes)
    trips = wait_trips(w, expected, resumed)
    report(f"{who} SIGSTOP 1 s", detect_s=detected - t0, resumed_after_cont_s=resumed - t1, trips=trips,
           stopped_on_dead_dds=restarted)
    assert_detected_on_timeout(detected - t0)
    assert trips == expected
    if not (restarted and who == "plant"):
        assert max_err(w, t0, resumed) < 0.05


def test_a_second_controller_is_ignored_and_reported(launch, net):
    plant, ctrl, w = start_pair(launch, net, files=REG)
    wait_settled(w, "the arm settled at q_d")
    t0 = time.time()
    ctrl2 = start_node(launch, net, "controller", "controller2", REG)
    w.procs.append(ctrl2)
    logged = wait_log(w, plant, "torque commands from a second publisher", t0, 30)
    n = len(w.plant)
    w.wait(lambda: any(int(x[2]["ignored_commands_other_publisher"]) > 0 and x[3] == WARN
                       and "from a second publisher ignored" in x[4] for x in w.plant[n:]), 10,
           "/diagnostics warning of the second controller's commands")
    w.wait(lambda: time.time() >= logged + 2.0, 5, "two seconds of both controllers")
    ignored = int(w.plant_last("ignored_commands_other_publisher"))
    assert int(w.plant_last("watchdog_trips")) == 0
    both = max_err(w, logged, logged + 2.0)
    assert both < 0.05, "the first controller keeps the arm at q_d"
    # The followed controller goes: the watchdog trips and the second one takes over.
    t1 = time.time()
    ctrl.signal(signal.SIGKILL)
    w.procs.remove(ctrl)
    tripped = wait_log(w, plant, "watchdog: controller silent", t1, 5)
    resumed = wait_log(w, plant, "running", tripped, 5)
    wait_settled(w, "the arm at q_d under the second controller")
    report("second controller", detected_s=logged - t0, ignored_in_2s=ignored, max_err_with_both_rad=both,
           takeover_after_trip_s=resumed - tripped)
    assert ignored > 1000, "the second controller answered states for two seconds"
    assert wait_trips(w, 1, resumed) == 1


INTRUDER = """
import sys, time, rclpy
from std_msgs.msg import Float64MultiArray, String
rclpy.init()
n = rclpy.create_node("fjr_wrong_type_intruder")
a = n.create_publisher(String, "/fjr/torque_cmd", 10)
b = n.create_publisher(Float64MultiArray, "/fjr/wrench_cmd", 10)
c = n.create_publisher(String, "/dynamic_joint_states", 10)
print("publishing", flush=True)
while True:
    a.publish(String(data="not a torque"))
    b.publish(Float64MultiArray(data=[1e300, float("nan"), 3.0]))
    c.publish(String(data="not a state"))
    time.sleep(0.01)
"""


def test_publishers_of_another_type_on_the_input_topics_are_reported(launch, net, tmp_path):
    plant, ctrl, w = start_pair(launch, net, files=REG)
    wait_settled(w, "the arm settled at q_d")
    script = tmp_path / "intruder.py"
    script.write_text(INTRUDER)
    t0 = time.time()
    intruder = launch.script("intruder", script, prefix=net.robot.enter)
    logged = wait_log(w, plant, "a publisher of another type", t0, 30)
    w.wait(lambda: w.plant_last("other_type_publishers") == "2" and w.plant[-1][3] == WARN
           and "2 publishers of another type" in w.plant[-1][4], 10,
           "/diagnostics warning of both wrong-type publishers")
    w.wait(lambda: w.ctrl and w.ctrl[-1][2].get("other_type_publishers") == "1" and w.ctrl[-1][3] == WARN
           and "1 publishers of another type" in w.ctrl[-1][4], 10,
           "the controller's /diagnostics warning of the wrong-type publisher on /dynamic_joint_states")
    # The intruder's start (a Python process loading rclpy on this 2-core machine) can starve the
    # loop for ~0.1 s and push the arm out of the band: that is load, not its samples. So the proof
    # is not the arm's error but the torques: over a second of the intruder's publishing, once the
    # arm is back at q_d, every torque the plant applied (motor_states effort) is one the controller
    # commanded, bit for bit. The window is judged once the samples 0.2 s past it have arrived.
    wait_settled(w, "the arm at q_d with the wrong-type publishers running")
    since = time.time()
    w.wait(lambda: w.applied and w.applied[-1][0] * 1e-9 >= since + 1.2 and w.tau[-1][0] * 1e-9 >= since + 1.2,
           5, "a second of wrong-type samples")
    assert plant.alive() and ctrl.alive()
    commanded = {(a, b) for s, a, b, _ in w.tau if since - 0.2 <= s * 1e-9 <= since + 1.2}
    applied = [(s, a, b) for s, a, b in w.applied if since <= s * 1e-9 <= since + 1.0]
    assert len(applied) > 800, f"{len(applied)} motor_states samples in a second"
    foreign = [x for x in applied if (x[1], x[2]) not in commanded]
    assert not foreign, f"{len(foreign)} of {len(applied)} applied torques the controller never sent: {foreign[:3]}"
    # The arm's error is load's (reported), and a sample of theirs would throw it far past this.
    bound = max_err(w, since, since + 1.0)
    assert bound < 0.05
    assert w.plant_last("rejected_torque_commands") == "0" and w.plant_last("rejected_wrenches") == "0"
    assert int(w.plant_last("watchdog_trips")) == 0
    intruder.stop()
    w.wait(lambda: w.plant_last("other_type_publishers") == "0" and w.ctrl[-1][2]["other_type_publishers"] == "0",
           30, "the counts back to 0 once they are gone")
    report("wrong-type publishers", reported_after_s=logged - t0, max_err_rad=bound)
