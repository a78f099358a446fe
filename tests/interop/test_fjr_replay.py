"""`fjr replay` on real recordings: bags of the two node processes recorded by `fjr record` (lockstep
and realtime) and by `examples/record_bag.py` (rclpy, written with the rosbags library, in a
namespace) replay through the controller's logic offline with 0 difference at every answered period;
the fjr record bags replay through the plant to the recorded q (to 1e-12; in fact bit for bit); other gains give an open-loop what-if
with other commands.
"""
import json
import re
import signal
import subprocess

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from conftest import EXAMPLES, REPO
from test_fjr_record import fjr_binary, start_recorder

BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def replay(*args):
    p = subprocess.run([str(fjr_binary()), "replay", *map(str, args)], cwd=REPO, capture_output=True, text=True,
                       timeout=300)
    print(f"$ fjr replay {' '.join(map(str, args))}  -> exit {p.returncode}\n{p.stdout}{p.stderr}")
    assert "panicked" not in p.stderr, p.stderr
    return p


def exits(p, code):
    """`fjr replay` exited with `code`; the assertion carries its output (a CI report may show only
    the failing line, not the captured stdout)."""
    assert p.returncode == code, p.stdout + p.stderr


def answered(out):
    return int(re.search(r"(\d+) answered states replayed", out).group(1))


def plant_reproduces(bag, *args):
    """The plant replay of `bag` reproduces every recorded q to 1e-12."""
    p = replay(bag, "--node", "plant", "--tolerance", "1e-12", *args)
    exits(p, 0)
    states = int(re.search(r"(\d+) recorded states replayed from the first", p.stdout).group(1))
    assert states > 0, states
    max_dq = [float(x) for x in re.findall(r"^  [12]      (\S+)", p.stdout, re.M)]
    assert len(max_dq) == 2 and max(max_dq) <= 1e-12, max_dq
    return p


def identical(out):
    """The number of periods compared when all are bit for bit identical (the commands, and the
    controller's published terms where recorded), else None."""
    m = re.search(r"identical: (\d+) of (\d+) periods equal bit for bit", out)
    terms = re.search(r"unsaturated τ\): (\d+) of (\d+) answers identical", out)
    if terms and terms.group(1) != terms.group(2):
        return None
    return int(m.group(2)) if m and m.group(1) == m.group(2) else None


def modes_seen(modes, *seq):
    """`seq` occurs in order in the modes received."""
    i = 0
    for m in modes:
        if i < len(seq) and m == seq[i]:
            i += 1
    return i == len(seq)


def stop_recorder(rec):
    rec.popen.send_signal(signal.SIGINT)  # Ctrl-C: the bag is closed, exit 0
    assert rec.wait(30) == 0, rec.stderr()


def test_replay_lockstep_bag_bit_for_bit_plant_and_what_if(launch, ros, ros_env, tmp_path):
    bag = tmp_path / "lockstep_bag"
    rec = start_recorder(launch, ros_env, tmp_path, "--output", str(bag), "--duration", "120")
    ros.wait_for(lambda: "fjr record: recording 10 topics" in rec.stdout(), 20, "the recorder to subscribe",
                 procs=[rec])
    sim, seen = {"t": 0.0}, []

    def on_clock(m):
        sim["t"] = m.clock.sec + m.clock.nanosec * 1e-9

    ros.node.create_subscription(Clock, "/clock", on_clock, BEST_EFFORT)
    ros.node.create_subscription(JointState, "/joint_states", lambda m: seen.append(1), BEST_EFFORT)
    lock = {"clock_mode": "lockstep"}
    plant = launch("plant", params=lock)
    # Time stands still until a controller answers (the plant resends state 0): the recorder
    # discovers the plant meanwhile, as rclpy does here.
    ros.wait_for(lambda: seen, 30, "the plant's first state", procs=[rec, plant])
    ros.spin_for(1.0)
    ctrl = launch("controller", params=lock)
    ros.wait_for(lambda: sim["t"] >= 9.0, 120, "9 s of sim time (the push and the way back)",
                 procs=[rec, plant, ctrl])
    ros.let_writers_repair(procs=[rec, plant, ctrl])
    assert ctrl.stop() == 0
    ros.spin_for(1.0)
    stop_recorder(rec)

    # Through the controller: every recorded command again, bit for bit, and the same transitions.
    p = replay(bag)
    exits(p, 0)
    n = answered(p.stdout)
    compared = identical(p.stdout)
    # Every answer in the bag compared (the first few may lack their recorded command: fed only).
    assert n > 0 and compared is not None and compared >= n - 5, p.stdout
    assert "states from /dynamic_joint_states" in p.stdout
    assert re.search(r"modes replayed: vibration_suppression \(0\.0000 s\) -> transition \(7\.0\d+ s\) -> "
                     r"compliance .* -> vibration_suppression .* — the same", p.stdout), p.stdout
    assert "reproduced bit for bit" in p.stdout

    # Through the plant: the recorded torques and forces reproduce the recorded q to 1e-12 (in fact
    # bit for bit: the same code on the same inputs).
    p = plant_reproduces(bag)
    assert "the bag starts at the configured initial state" in p.stdout

    # What would other gains have commanded on this run? Open loop; every period changes.
    csv = tmp_path / "what_if.csv"
    p = replay(bag, "-p", "controller:gains.k_p:=[12.0,12.0]", "--csv", csv)
    exits(p, 4)
    assert "open-loop what-if" in p.stdout
    m = re.search(r"(\d+) of (\d+) periods differ, (\d+) beyond the tolerance", p.stdout)
    assert m and int(m.group(1)) >= 0.9 * int(m.group(2)), p.stdout
    assert re.search(r"^  1      ([0-9.]+e-?\d+)", p.stdout, re.M)
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("t,q1,q2,") and len(rows) == n + 1


def test_replay_realtime_bag_of_fjr_record(launch, ros, ros_env, tmp_path):
    bag = tmp_path / "realtime_bag"
    rec = start_recorder(launch, ros_env, tmp_path, "--output", str(bag), "--duration", "120")
    ros.wait_for(lambda: "fjr record: recording 10 topics" in rec.stdout(), 20, "the recorder to subscribe",
                 procs=[rec])
    modes = []
    ros.node.create_subscription(String, "/fjr/controller/mode", lambda m: modes.append(m.data), LATCHED)
    ctrl = launch("controller")
    # The controller waits for states; the recorder and the controller are in one graph before the
    # plant starts the loop, so its first answers are recorded.
    node_names = lambda infos: {i.node_name for i in infos}  # noqa: E731
    ros.wait_for(lambda: "fjr_recorder" in node_names(ros.node.get_subscriptions_info_by_topic("/fjr/torque_cmd"))
                 and "fjr_controller_node" in node_names(ros.node.get_publishers_info_by_topic("/fjr/torque_cmd")),
                 20, "the recorder and the controller in the graph", procs=[rec, ctrl])
    plant = launch("plant")
    ros.wait_for(lambda: modes_seen(modes, "vibration_suppression", "compliance", "vibration_suppression"), 60,
                 "the push and the way back", procs=[rec, plant, ctrl])
    ros.let_writers_repair(procs=[rec, plant, ctrl])
    assert plant.stop() == 0
    ros.spin_for(1.0)
    stop_recorder(rec)

    p = replay(bag)
    exits(p, 0)
    n = answered(p.stdout)
    compared = identical(p.stdout)
    # Every answer in the bag compared (the first few may lack their recorded command: fed only).
    assert n > 0 and compared is not None and compared >= n - 5, p.stdout
    assert "— the same" in p.stdout and "reproduced bit for bit" in p.stdout
    # (If the recorder discovered the plant after its first states, the plant replay starts from
    # the first recorded state, at the scenario time the recorded push gives.)
    plant_reproduces(bag)


def test_replay_rosbags_bag_of_an_rclpy_recorder_in_a_namespace(launch, ros, tmp_path):
    """examples/record_bag.py (rclpy, raw CDR, written by rosbags) records the realtime pair in
    /robot1; it has no control_msgs, so the states come from joint_states + motor_states +
    fjr/wrench, matched by stamp. It subscribes to each topic as its publisher appears: started
    with the controller before the plant, its first states come later than the controller's
    answers, and the controller's state topic holds the measurements of those."""
    bag = tmp_path / "rclpy_bag"
    ns = "/robot1"
    ctrl = launch("controller", ns=ns)
    topics = ["joint_states", "motor_states", "fjr/wrench", "fjr/torque_cmd", "fjr/controller/mode",
              "fjr/controller/state"]
    rec = launch.script("record_bag", EXAMPLES / "record_bag.py", str(bag), "--namespace", ns, "--duration", "10",
                        "--topics", *topics, "--require", *topics, "--depth", "20000", "--timeout", "90")

    def events():
        return [json.loads(l) for l in rec.stdout().splitlines() if l.startswith("{")]

    controller_topics = {f"{ns}/fjr/torque_cmd", f"{ns}/fjr/controller/state", f"{ns}/fjr/controller/mode"}
    ros.wait_for(lambda: controller_topics <= {e.get("matched") for e in events()}, 30,
                 "the recorder to match the controller's topics", procs=[rec, ctrl])
    plant = launch("plant", ns=ns)
    ros.wait_for(lambda: any("done" in e for e in events()), 90, "the recorder to finish", procs=[plant, ctrl])
    assert rec.wait(10) == 0, rec.stderr()

    p = replay(bag, "--namespace", ns)
    exits(p, 0)
    assert f"states matched by stamp from {ns}/joint_states + {ns}/motor_states + {ns}/fjr/wrench" in p.stdout
    n = answered(p.stdout)
    compared = identical(p.stdout)
    # Every answer in the bag compared (the first few may lack their recorded command: fed only).
    assert n > 0 and compared is not None and compared >= n - 5, p.stdout
    assert "— the same" in p.stdout and "reproduced bit for bit" in p.stdout
    # The plant replay runs too; this Python recorder stalls on a loaded machine and loses states
    # no topic kept (the replay starts again after each such gap, and says so), so its q is not
    # checked to 1e-12 here (the fjr record bags above are).
    p = replay(bag, "--namespace", ns, "--node", "plant")
    assert p.returncode in (0, 4) and "recorded states replayed from the first" in p.stdout
    # Outside its namespace the bag has none of the topics: refused, naming them.
    p = replay(bag)
    exits(p, 2)
    assert ("no plant states and no messages on /fjr/torque_cmd: replay needs /dynamic_joint_states "
            "(or /joint_states + /motor_states + /fjr/wrench) and /fjr/torque_cmd") in p.stderr
