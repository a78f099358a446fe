"""Endurance (issue 8): the node pair as two processes for a long run, a force event every 30 s.

- `test_realtime_with_a_subscriber_on_every_topic`: realtime 1 kHz for `FJR_ENDURANCE_S` seconds
  (whole 30 s cycles, at least 3; default 90 s, 3 events; `.ci/run` sets 600: 10 minutes, 20 events) with
  a user's rclpy listener (rclpy default QoS, as `ros2 topic echo`) on every fjr topic, and `fjr
  record` on `dynamic_joint_states` (no control_msgs wheel exists for rclpy), both at nice 10 as a
  user's tools on a robot. Every event to compliance and back, the arm back in the 2 % band after each
  one unless the plant's /diagnostics said its loop was degraded just before, memory flat, no
  watchdog trip and no stale states (a machine paused as a whole is not a silent peer:
  docs/RELIABILITY.md, Endurance); missed periods and the plant loop's stalls counted and reported.
  Runs in the README's test command (90 s there unless `FJR_ENDURANCE_S` says otherwise).
- `test_soak_one_hour_lockstep`: one hour of simulated time in lockstep (120 events), the same checks,
  no watchdog trip, no stale states, and memory flat: RSS of each node at the end within 10 % of that after the first minute (of
  simulated time and of wall time: see `endurance`).
  Opt-in (`FJR_SOAK=1`, about 15 minutes here; `.ci/run` sets it); its figures are in docs/RELIABILITY.md.
"""
import json
import os
import shutil
import time

import pytest
import yaml

from conftest import BIN_DIR, PAPER, Q_D, Proc, poll_until

PLANT = "fjr_plant_node: simulation loop"
CONTROLLER = "fjr_controller_node: control loop"
LISTENER = os.path.join(os.path.dirname(__file__), "listen.py")
BAND = (0.02 * Q_D[0], 0.02 * Q_D[1])
CYCLE = 30.0
# Eq.(63)'s event of the paper's scenario (config/paper.yaml), repeated at 7 s into each cycle.
EVENT = dict(start=7.0, end=8.5, ramp=0.04, fx=1.5, fy=-2.0)
# Offline the paper's run is back in the band by 12.74 s, 4.2 s after the event ends; judge the arm
# from 16 s of each cycle until the next event starts.
SETTLED_FROM, NEXT_EVENT = 16.0, EVENT["start"]
FIRST_MINUTE = 60.0
# How far back (scenario s) a degraded loop excuses the arm outside its band: offline the arm is back
# in the band 4.2 s after the push ends, and a delay's limit cycle dies out as fast once it ends.
EXCUSE = 10.0
# A plant loop woken this late [s] after a deadline is reported as a stall.
STALL = 0.02
# The user's tools run below the control loop's priority, as on a robot: nice 10 (any user may lower
# a process's priority). At the same priority on 2 vCPUs, the rclpy listener's ~5000 samples a
# second took the CPU the 1 kHz loop needed (docs/RELIABILITY.md, Endurance).
TOOLS = ("nice", "-n", "10")


def events_file(tmp_path, n):
    """A params overlay with `n` copies of the paper's force event, one per 30 s cycle."""
    ev = {k: [] for k in EVENT}
    for i in range(n):
        for k, v in EVENT.items():
            ev[k].append(v + i * CYCLE if k in ("start", "end") else v)
    p = tmp_path / "events.yaml"
    p.write_text(yaml.safe_dump({"/**/fjr_plant_node": {"ros__parameters": {"force_events": ev}}}))
    return p


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError(f"no VmRSS for pid {pid}")


class Listener:
    """What listen.py printed so far, read as it comes."""

    def __init__(self, proc, procs):
        self.proc, self.procs = proc, procs
        self._f = open(proc.out_path)
        self._buf = ""
        self.ready = False
        self.seconds = []  # the once-a-second records
        self.plant, self.ctrl = [], []  # (stamp ns, values, level, message)
        self.ctrl_at = []  # the plant's scenario time when each controller status came
        self.modes = []

    def poll(self):
        self._buf += self._f.read()
        *lines, self._buf = self._buf.split("\n")
        for line in lines:
            e = json.loads(line)
            if e["k"] == "second":
                self.seconds.append(e)
            elif e["k"] == "diag" and e["name"] in (PLANT, CONTROLLER):
                (self.plant if e["name"] == PLANT else self.ctrl).append((e["stamp"], e["v"], e["level"], e["msg"]))
                if e["name"] == CONTROLLER:
                    self.ctrl_at.append(self.t())
            elif e["k"] == "mode":
                self.modes.append(e["mode"])
            elif e["k"] == "ready":
                self.ready = True

    def t(self):
        """The plant's scenario time in its latest status (-1 before any)."""
        return float(self.plant[-1][1]["scenario_time_s"]) if self.plant else -1.0

    def wait(self, cond, timeout, what):
        poll_until(self.poll, cond, timeout, what, self.procs, lambda: self.plant[-1][1] if self.plant else None,
                   interval=0.2)

    def scenario_q(self):
        """[(scenario t, q1, q2)] of the once-a-second q samples, their stamps mapped to scenario
        time through the nearest earlier plant status (stamp and scenario time of one moment)."""
        anchors = sorted((s, float(v["scenario_time_s"])) for s, v, *_ in self.plant if v["phase"] == "running")
        out, j = [], 0
        for e in sorted((e for e in self.seconds if e["q"]), key=lambda e: e["q_stamp"]):
            while j + 1 < len(anchors) and anchors[j + 1][0] <= e["q_stamp"]:
                j += 1
            if anchors and anchors[j][0] <= e["q_stamp"]:
                s0, t0 = anchors[j]
                out.append((t0 + (e["q_stamp"] - s0) * 1e-9, *e["q"]))
        return out


def around(w, t, span=3.0):
    """The plant's and the controller's statuses within `span` s of scenario time `t`, for a failure
    message."""
    near = [(v["scenario_time_s"], msg, {k: v[k] for k in ("missed_per_mille", "latency_median_us", "latency_p99_us",
                                                          "watchdog_trips") if k in v})
            for _, v, _, msg in w.plant if abs(float(v["scenario_time_s"]) - t) <= span]
    return near, [(msg, v.get("stale_events")) for _, v, _, msg in w.ctrl][-3:]


def endurance(launch, tmp_path, duration, lockstep, topics, extra=None, prefix=()):
    """Runs the pair for `duration` s of scenario time with an event per cycle; checks and returns
    the figures."""
    n_events = int(duration // CYCLE)
    files = (PAPER, events_file(tmp_path, n_events))
    params = {"clock_mode": "lockstep"} if lockstep else {}
    # In realtime the listener joins the running nodes, as a user's tools do; the first event is 7 s
    # away. A Fast DDS reader started before the nodes sometimes never heard one of their writers
    # (README, Known limits: 3 of 73 such starts under load, 0 of 136 with the listener after the
    # nodes). In lockstep, 7 s of scenario time pass in under a second: the listener comes first.
    def start_listener():
        obs = launch.script("listener", LISTENER, *topics, prefix=prefix)
        w = Listener(obs, [obs])
        w.wait(lambda: w.ready, 30, "the listener")
        return w

    if lockstep:
        w = start_listener()
    plant = launch("plant", name="plant", params_files=files, params=params)
    ctrl = launch("controller", name="controller", params_files=files, params=params)
    if not lockstep:
        w = start_listener()
    w.procs += [plant, ctrl, *(extra or [])]
    # Fail in a minute, not at the end of the run, if the listener hears neither node's statuses.
    w.wait(lambda: w.plant and w.ctrl, 60, "the first /diagnostics status of each node")
    wall0 = time.monotonic()
    # RSS of both nodes once a minute of scenario time: [(scenario s, wall s, {name: kiB})].
    series = []

    def sample_rss():
        if w.t() >= FIRST_MINUTE * (len(series) + 1):
            series.append((w.t(), time.monotonic() - wall0, {p.name: rss_kib(p.popen.pid) for p in (plant, ctrl)}))
        return w.t() >= duration and w.ctrl and w.seconds

    timeout = (duration if not lockstep else duration / 2) + 300
    w.wait(sample_rss, timeout, f"{duration} s of scenario time")
    wall = time.monotonic() - wall0
    rss_end = {p.name: rss_kib(p.popen.pid) for p in (plant, ctrl)}
    # The reference: after the first minute, of scenario time and of wall time. RustDDS keeps a
    # reliable writer's acknowledged samples until its cache cleaning, every 6 s of wall time, so
    # with a reliable subscriber a writer holds about 6 s of its samples: in lockstep (~10 kHz) the
    # first simulated minute is over before that cache has filled once.
    rss_first = next((r for t, wt, r in series if wt >= FIRST_MINUTE), series[-1][2])

    last_p, last_c = w.plant[-1][1], w.ctrl[-1][1]
    # Counters over the whole run (cumulative keys).
    trips, stale = int(last_p["watchdog_trips"]), int(last_c["stale_events"])
    # The plant's loop held off its CPU for STALL s or more (a window's worst wake-up after its
    # deadline): when, by scenario time and by the status's stamp, and for how long [ms].
    stalls = [(float(v["scenario_time_s"]), stamp, float(v["max_lateness_us"]) / 1e3) for stamp, v, *_ in w.plant
              if v["phase"] == "running" and float(v.get("max_lateness_us", 0)) >= STALL * 1e6]
    # No watchdog trip and no stale states, in realtime too: with the tools below the loop's
    # priority nothing starves the pair here, and a machine paused as a whole (this VM's host stops
    # both vCPUs for 5–125 ms every ~120 s) is not taken for a silent peer (PlantLogic::held_off,
    # ControllerLogic::held_off; docs/RELIABILITY.md, Endurance).
    first_trip = next((float(v["scenario_time_s"]) for _, v, *_ in w.plant if int(v["watchdog_trips"]) > 0), None)
    assert trips == 0, (f"{trips} watchdog trip(s), the first in the window ending at {first_trip} s; plant loop "
                        f"stalls {stalls}; statuses around it: {around(w, first_trip)}")
    assert stale == 0, f"the controller saw stale states {stale} time(s); plant loop stalls {stalls}"
    assert last_p["phase"] == "running" and last_c["mode"] == "vibration_suppression", (last_p, last_c)
    assert last_p["rejected_torque_commands"] == "0" and last_c["rejected_messages"] == "0"
    # The missed periods, counted per window by the plant.
    running = [v for _, v, *_ in w.plant if v["phase"] == "running"]
    states = sum(int(v["states_published"]) for v in running)
    missed = sum(int(v["missed_periods"]) for v in running)
    worst_window = max(float(v["missed_per_mille"]) for v in running)
    # Every event to compliance and back; the run ends 21.5 s after the last one.
    assert w.modes.count("compliance") == n_events, (w.modes.count("compliance"), n_events)
    assert w.modes[-1] == "vibration_suppression"
    # The arm back in the band after each event, until the next one (and nothing non-finite).
    judged = [(t, a, b) for t, a, b in w.scenario_q()
              if t >= SETTLED_FROM and not (NEXT_EVENT <= t % CYCLE < SETTLED_FROM) and t <= duration]
    cycles = sorted({int(t // CYCLE) for t, *_ in judged})
    assert cycles == list(range(n_events)), f"cycles with a judged q sample: {cycles}"
    out = [(round(t, 2), a, b) for t, a, b in judged
           if not (abs(a - Q_D[0]) <= BAND[0] and abs(b - Q_D[1]) <= BAND[1])]
    # Outside the band only where the plant said its loop was past what the control law tolerates
    # (answers late or missed beyond the limits measured offline: docs/RELIABILITY.md, "Delay and
    # loss"; a starved machine can do that to any 1 kHz loop) or the safety layer acted, in the
    # EXCUSE s before: never silently.
    degraded = [float(v["scenario_time_s"]) for _, v, level, msg in w.plant
                if level >= 2 or "answers late" in msg or "answers missed" in msg]
    stale_counts = [int(v["stale_events"]) for _, v, *_ in w.ctrl]
    degraded += [t for t, n, m in zip(w.ctrl_at[1:], stale_counts[1:], stale_counts) if n > m]
    unexplained = [x for x in out if not any(x[0] - EXCUSE <= t <= x[0] for t in degraded)]
    assert not unexplained, (f"out of the 2 % band at {unexplained[:5]} with the plant's loop within its limits; "
                             f"statuses around the first: {around(w, unexplained[0][0])}")
    last = w.seconds[-1]
    assert all(n == 0 for n in last["nonfinite"].values()), last["nonfinite"]
    return dict(wall_s=wall, events=n_events, states=states, missed=missed, worst_window=worst_window, stale=stale,
                trips=trips, degraded=len(degraded), excused=len(out), stalls=stalls,
                rss_first=rss_first, rss_end=rss_end, rss_series=series, counts=last["counts"], judged=len(judged),
                last_plant=last_p, last_ctrl=last_c)


def report(name, f):
    growth = {k: f["rss_end"][k] / f["rss_first"][k] - 1 for k in f["rss_first"]}
    print(f"\n[endurance] {name}: {f['events']} events in {f['wall_s']:.0f} s wall; missed "
          f"{f['missed']} of {f['states']} periods ({1000 * f['missed'] / max(f['states'], 1):.2f} ‰; worst "
          f"window {f['worst_window']:.1f} ‰); watchdog trips {f['trips']}, controller stale events {f['stale']}; "
          f"plant statuses saying its loop was degraded {f['degraded']}; q judged at {f['judged']} samples, "
          f"{f['excused']} outside the band after such a status, the others in it; RSS kiB after "
          f"1 min {f['rss_first']}, at the end {f['rss_end']} (growth "
          + ", ".join(f"{k} {100 * v:+.1f} %" for k, v in growth.items()) + f"); received {f['counts']}")
    print(f"[endurance] plant loop stalls >= {STALL * 1e3:.0f} ms (scenario s, status stamp s, ms): "
          + ("; ".join(f"{t:.1f} {st * 1e-9:.1f} {ms:.0f}" for t, st, ms in f["stalls"]) or "none"))
    print("[endurance] RSS kiB per simulated minute (scenario s, wall s, plant, controller): "
          + "; ".join(f"{t:.0f} {wt:.0f} {r['plant']} {r['controller']}" for t, wt, r in f["rss_series"]))
    return growth


def test_realtime_with_a_subscriber_on_every_topic(launch, ros_env, tmp_path):
    duration = CYCLE * max(3, int(float(os.environ.get("FJR_ENDURANCE_S", "90")) // CYCLE))
    bag = tmp_path / "djs_bag"
    rec = Proc("fjr_record", [*TOOLS, str(BIN_DIR / "fjr"), "record", "--output", str(bag), "--topics",
                              "/dynamic_joint_states"], dict(ros_env), tmp_path)
    launch.procs.append(rec)
    topics = ["/joint_states", "/motor_states", "/fjr/wrench", "/fjr/torque_cmd", "/fjr/controller/state",
              "/fjr/controller/mode", "/diagnostics"]
    f = endurance(launch, tmp_path, duration, False, topics, extra=[rec], prefix=TOOLS)
    growth = report(f"realtime {duration:.0f} s", f)
    # Every topic delivered throughout: at least one sample per period of the run for the 1 kHz ones.
    for t in ("/joint_states", "/motor_states", "/fjr/wrench", "/fjr/torque_cmd", "/fjr/controller/state"):
        assert f["counts"][t] >= 0.5 * f["states"], (t, f["counts"][t], f["states"])
    assert rec.stop() == 0
    md = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (djs,) = [t["message_count"] for t in md["topics_with_message_count"]]
    print(f"[endurance] fjr record: {djs} dynamic_joint_states samples")
    shutil.rmtree(bag)  # ~0.5 kB a sample
    assert djs >= 0.5 * f["states"]
    assert all(g <= 0.10 for g in growth.values()), growth


@pytest.mark.skipif(os.environ.get("FJR_SOAK") != "1", reason="opt-in one-hour soak: set FJR_SOAK=1")
def test_soak_one_hour_lockstep(launch, tmp_path):
    f = endurance(launch, tmp_path, 3600.0, True, ["/joint_states", "/fjr/controller/mode", "/diagnostics"])
    growth = report("lockstep soak 3600 s", f)
    assert all(g <= 0.10 for g in growth.values()), growth
