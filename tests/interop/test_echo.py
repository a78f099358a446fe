"""Echo: a default-QoS rclpy subscriber receives every fjr topic, well-formed, in realtime mode."""
import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from conftest import MODE_CODES, PAPER, REGULATION, STATE_FIELDS, parse_state, stamp_ns

DEFAULT = QoSProfile(depth=10)  # rclpy's default: reliable, volatile, keep-last 10
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def finite(xs):
    return all(math.isfinite(x) for x in xs)


def test_echo_all_topics_realtime(launch, ros):
    # regulation: no scheduled force event, so the mode stays vibration_suppression however long
    # discovery takes
    plant = launch("plant", params_files=(PAPER, REGULATION))
    ctrl = launch("controller", params_files=(PAPER, REGULATION))
    got = {k: [] for k in ["joint_states", "motor_states", "wrench", "mode", "state", "diagnostics"]}

    def keep(key, limit=400):
        def cb(msg):
            if len(got[key]) < limit:
                got[key].append(msg)
        return cb

    n = ros.node
    subs = [
        n.create_subscription(JointState, "/joint_states", keep("joint_states"), DEFAULT),
        n.create_subscription(JointState, "/motor_states", keep("motor_states"), DEFAULT),
        n.create_subscription(WrenchStamped, "/fjr/wrench", keep("wrench"), DEFAULT),
        n.create_subscription(String, "/fjr/controller/mode", keep("mode"), LATCHED),
        n.create_subscription(Float64MultiArray, "/fjr/controller/state", keep("state"), DEFAULT),
        n.create_subscription(DiagnosticArray, "/diagnostics", keep("diagnostics", 100000), DEFAULT),
    ]
    names_of = lambda arr: {s.name for a in arr for s in a.status}
    ros.wait_for(lambda: all(len(v) >= 50 for k, v in got.items() if k not in ("mode", "diagnostics"))
                 and got["mode"] and len(names_of(got["diagnostics"])) >= 2,
                 20, lambda: "messages on every topic (incl. diagnostics from both nodes); received "
                 + ", ".join(f"{k}: {len(v)}" for k, v in got.items())
                 + f"; diagnostics from {sorted(names_of(got['diagnostics']))}", procs=[plant, ctrl])
    for s in subs:
        n.destroy_subscription(s)

    for key in ("joint_states", "motor_states"):
        msgs = got[key]
        for m in msgs:
            assert list(m.name) == ["joint1", "joint2"], (key, m.name)
            assert len(m.position) == len(m.velocity) == len(m.effort) == 2, key
            assert finite(m.position) and finite(m.velocity) and finite(m.effort), key
        stamps = [stamp_ns(m.header) for m in msgs]
        assert all(b > a for a, b in zip(stamps, stamps[1:])), f"{key} stamps not increasing"
        # realtime: stamps are wall time
        assert abs(stamps[-1] * 1e-9 - time.time()) < 30, f"{key} stamp is not wall-clock time"
    for m in got["wrench"]:
        assert m.header.frame_id == "base_link"
        f, t = m.wrench.force, m.wrench.torque
        assert finite([f.x, f.y, f.z, t.x, t.y, t.z])
    ws = [stamp_ns(m.header) for m in got["wrench"]]
    assert all(b > a for a, b in zip(ws, ws[1:])), "fjr/wrench stamps not increasing"

    assert got["mode"][0].data in ("vibration_suppression", "transition", "compliance")
    assert got["mode"][-1].data == "vibration_suppression"  # no force event in regulation

    labels = [l for l, _ in STATE_FIELDS]
    prev = None
    for m in got["state"]:
        st = parse_state(m)
        assert list(st) == labels, list(st)
        assert [len(v) for v in st.values()] == [n for _, n in STATE_FIELDS]
        assert finite(m.data)
        assert st["mode"][0] in MODE_CODES
        if prev is not None:
            assert st["stamp"][0] > prev, "controller state stamps not increasing"
        prev = st["stamp"][0]

    by_name = {}
    for arr in got["diagnostics"]:
        for s in arr.status:
            by_name.setdefault(s.name, []).append(s)
    assert any("fjr_plant_node" in k for k in by_name), by_name.keys()
    assert any("fjr_controller_node" in k for k in by_name), by_name.keys()

    # Rate: only joint_states subscribed now, count over >= 2 s of receive time.
    count = [0]
    first = []

    def tick(msg):
        count[0] += 1
        if not first:
            first.append(time.monotonic())

    diag = []
    n.create_subscription(JointState, "/joint_states", tick, DEFAULT)
    n.create_subscription(DiagnosticArray, "/diagnostics", diag.append, DEFAULT)
    ros.wait_for(lambda: count[0] > 0, 10, "joint_states (rate phase)")
    ros.spin_for(0.3)  # discard the start-up backlog
    c0, t0 = count[0], time.monotonic()
    ros.spin_for(2.5)
    c1, t1 = count[0], time.monotonic()
    rate = (c1 - c0) / (t1 - t0)
    assert 900 <= rate <= 1100, f"joint_states received at {rate:.1f} Hz, expected 1000 Hz ± 10 %"

    rates = [float(kv.value) for arr in diag for s in arr.status if "fjr_plant_node" in s.name
             for kv in s.values if kv.key == "loop_rate_hz"]
    assert rates, "plant diagnostics carry no loop_rate_hz"
    assert 900 <= rates[-1] <= 1100, f"plant reports loop_rate_hz {rates[-1]}"
