#!/usr/bin/env python3
"""Where the CPU of a plant/controller pair goes (issue 20, item 1): runs both node binaries at
1 kHz on the paper scenario, samples them with `perf record --call-graph dwarf`, counts their
system calls and context switches with `perf stat`, and prints a table of CPU share per cause
and the counts per control period.

    scripts/netns --root python3 tests/bench/cpu_profile.py [--bin-dir target/release]
        [--seconds 20] [-p NAME:=VALUE ...]

Needs root (perf with kernel stacks) and the release binaries. Every DDS process runs in the
namespace it is started in: start it under scripts/netns. The cause of a sample is the first of
CAUSES (in that order) that matches any frame of its stack, so an allocation made while
serializing counts as serialization, a `sendto` made by RustDDS's writer as the UDP send.
"""
import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

# (cause, frame pattern), in priority order.
CAUSES = [
    ("plant model and integrator (fjr_core)", re.compile(r"fjr_core::(integrator|plant|model)")),
    ("controller law and observer (fjr_core)", re.compile(r"fjr_core::controller")),
    ("/diagnostics", re.compile(r"diagnostics")),
    ("CDR serialization and deserialization", re.compile(r"cdr_encoding|serde|CDRSerializerAdapter|CdrDeserializeDecoder|to_bytes|decode_bytes")),
    ("building and reading fjr's messages (fjr_msgs)", re.compile(r"fjr_msgs::")),
    ("UDP send (sendto, kernel network stack)", re.compile(r"__sys_sendto|__x64_sys_sendto|udp_sendmsg")),
    ("UDP receive (recvmsg, kernel)", re.compile(r"__sys_recvmsg|__x64_sys_recvmsg|udp_recvmsg|sock_recvmsg")),
    ("wake-ups: epoll, futex, eventfd, timers, scheduling",
     re.compile(r"epoll_wait|do_epoll|futex|eventfd|timerfd|schedule|finish_task_switch|sched_yield|"
                r"clock_nanosleep|__x64_sys_recvfrom|__x64_sys_read\b|__x64_sys_write\b|unix_stream|"
                r"drain_read_notifications|mio_source")),
    ("RTPS processing in RustDDS (caches, writers, readers, messages)", re.compile(r"rustdds::")),
    ("ros2-client", re.compile(r"ros2_client::")),
    ("memory allocation", re.compile(r"malloc|cfree|_int_free|realloc")),
]
OTHER = "other"


def cpu_ticks(pid):
    f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(f[11]) + int(f[12])


def start_pair(bin_dir, params, env, logdir):
    paper = REPO / "config" / "paper.yaml"
    procs = []
    for exe in ("fjr_plant_node", "fjr_controller_node"):
        argv = [str(bin_dir / exe), "--ros-args", "--params-file", str(paper)]
        for p in params:
            argv += ["-p", p]
        log = open(logdir / f"{exe}.log", "w")
        procs.append(subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT))
    return procs


def stop(procs):
    for p in procs:
        p.send_signal(2)
    for p in procs:
        try:
            p.wait(15)
        except subprocess.TimeoutExpired:
            p.kill()


def classify(script_text):
    """Samples per (process, cause) from `perf script` output (one stack per sample)."""
    counts = collections.Counter()
    threads = collections.Counter()
    for block in script_text.split("\n\n"):
        lines = [l for l in block.splitlines() if l.strip()]
        if not lines:
            continue
        head = lines[0]
        comm = head.split()[0]
        frames = "\n".join(lines[1:])
        cause = next((name for name, rx in CAUSES if rx.search(frames)), OTHER)
        counts[cause] += 1
        threads[comm] += 1
    return counts, threads


def perf_stat(pid, seconds):
    out = subprocess.run(["perf", "stat", "-x,", "-e", "context-switches,raw_syscalls:sys_enter",
                          "-p", str(pid), "--", "sleep", str(seconds)],
                         capture_output=True, text=True).stderr
    vals = {}
    for line in out.splitlines():
        parts = line.split(",")
        if len(parts) > 2 and parts[0].replace(".", "").isdigit():
            vals[parts[2]] = float(parts[0])
    return vals


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin-dir", type=Path, default=REPO / "target" / "release")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--frequency", type=int, default=499)
    ap.add_argument("-p", dest="params", action="append", default=[], help="NAME:=VALUE for both nodes")
    ap.add_argument("--domain", type=int, default=90)
    a = ap.parse_args(argv)
    if os.environ.get("FJR_NETNS") != "1":
        print("cpu_profile: run it under scripts/netns --root (DDS stays on the loopback)", file=sys.stderr)
        return 2
    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        procs = start_pair(a.bin_dir, a.params, env, tmp)
        try:
            time.sleep(4.0)  # discovery and the brake release
            pids = [p.pid for p in procs]
            # 1. CPU from /proc over the profile's window.
            t0, c0 = time.monotonic(), [cpu_ticks(p) for p in pids]
            data = tmp / "perf.data"
            subprocess.run(["perf", "record", "-q", "-F", str(a.frequency), "--call-graph", "dwarf,16384",
                            "-o", str(data), "-p", ",".join(map(str, pids)), "--", "sleep", str(a.seconds)],
                           check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            wall = time.monotonic() - t0
            tck = os.sysconf("SC_CLK_TCK")
            cores = [(cpu_ticks(p) - c) / tck / wall for p, c in zip(pids, c0)]
            # 2. System calls and context switches per period (a window of its own: perf stat).
            stat_s = min(a.seconds, 5.0)
            stats = [perf_stat(p, stat_s) for p in pids]
        finally:
            stop(procs)
        text = subprocess.run(["perf", "script", "-i", str(data), "-F", "comm,tid,ip,sym"],
                              capture_output=True, text=True).stdout
    counts, threads = classify(text)
    total = sum(counts.values()) or 1
    pair = sum(cores)
    periods = stat_s * 1000.0
    print(f"# CPU of one pair at 1 kHz, paper scenario ({' '.join(a.params) or 'defaults'}); "
          f"{time.strftime('%Y-%m-%d %H:%M %Z')}, load average {os.getloadavg()[0]:.2f}")
    print(f"plant {cores[0]:.3f} + controller {cores[1]:.3f} = {pair:.3f} cores (/proc, {wall:.0f} s); "
          f"{total} stack samples")
    print()
    print("| cause | share of the pair's CPU | cores |")
    print("|---|---:|---:|")
    for name, _ in CAUSES + [(OTHER, None)]:
        n = counts.get(name, 0)
        print(f"| {name} | {100 * n / total:.1f} % | {pair * n / total:.3f} |")
    print()
    print("| thread | share |")
    print("|---|---:|")
    for comm, n in threads.most_common():
        if n / total >= 0.005:
            print(f"| {comm} | {100 * n / total:.1f} % |")
    print()
    print("| per control period | plant | controller |")
    print("|---|---:|---:|")
    for key, label in (("raw_syscalls:sys_enter", "system calls"), ("context-switches", "context switches")):
        print(f"| {label} | {stats[0].get(key, 0) / periods:.1f} | {stats[1].get(key, 0) / periods:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
