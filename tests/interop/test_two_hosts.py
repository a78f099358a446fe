"""The node pair across two hosts: plant and controller in two network namespaces joined by a veth pair,
realtime at 1 kHz, through link loss, a partition and process faults (issue 8; docs/RELIABILITY.md).

The robot's host runs fjr_plant_node and a bystander (observe.py, rclpy) that reads what a user's script
there would read: /joint_states, /diagnostics, fjr/torque_cmd, fjr/controller/mode. The control host
runs fjr_controller_node. Faults: nftables loss on the veth (twohosts.py), signals to the processes.
Every namespace, veth and nftables table is gone when the test ends, pass or fail (checked).
"""
import json
import math
import os
import signal
import time

import pytest

from conftest import PAPER, Q_D, REPO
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
        self.modes = []  # (mode, monotonic s)
        self.plant = []  # (monotonic s at reading, stamp ns, values)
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
            elif k == "mode":
                self.modes.append((e["mode"], e["at"]))
            elif k == "diag" and e["name"] == PLANT:
                self.plant.append((now, e["stamp"], e["v"]))
            elif k == "diag" and e["name"] == CONTROLLER:
                self.ctrl.append((now, e["stamp"], e["v"]))
            elif k == "ready":
                self.ready = True

    def wait(self, cond, timeout, what):
        end = time.monotonic() + timeout
        while True:
            self.poll()
            if cond():
                return
            for p in self.procs:
                if not p.alive():
                    pytest.fail(f"{p.name} exited ({p.popen.returncode}) while waiting for {what}:\n"
                                + p.stderr()[-3000:], pytrace=False)
            if time.monotonic() > end:
                pytest.fail(f"timed out after {timeout} s waiting for {what}; last plant status: "
                            f"{self.plant[-1][2] if self.plant else None}", pytrace=False)
            time.sleep(0.02)

    def t(self):
        """The plant's scenario time in its latest status (-1 before any)."""
        return float(self.plant[-1][2]["scenario_time_s"]) if self.plant else -1.0

    def wait_t(self, t, timeout, what=None):
        self.wait(lambda: self.t() >= t, timeout, what or f"scenario time {t} s")

    def plant_sum(self, key, since=0):
        return sum(int(v[key]) for _, _, v in self.plant[since:])

    def plant_last(self, key):
        return self.plant[-1][2][key]

    def scenario_q(self):
        """[(scenario t, q1, q2)]: stamps mapped to scenario time through the statuses (each carries
        the wall stamp and scenario time of one moment; the nearest earlier status is used)."""
        anchors = sorted((s, float(v["scenario_time_s"])) for _, s, v in self.plant
                         if v["phase"] != "braked, waiting for the first torque command")
        out, j = [], 0
        for stamp, q1, q2 in self.q:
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


def start_pair(launch, net, plant_params=None, ctrl_params=None):
    plant = launch("plant", name="plant", params_files=(PAPER,), params={**FAST_DIAG, **(plant_params or {})},
                   prefix=net.robot.enter)
    obs = launch.script("observer", OBSERVER, prefix=net.robot.enter)
    w = Watch(obs, [plant, obs])
    w.wait(lambda: w.ready and w.plant, 30, "the bystander hearing the plant's status")
    ctrl = launch("controller", name="controller", params_files=(PAPER,),
                  params={**FAST_DIAG, **(ctrl_params or {})}, prefix=net.control.enter)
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
