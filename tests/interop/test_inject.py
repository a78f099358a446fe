"""Inject: examples/inject_wrench.py pushes the settled arm; compliance, then back to vibration suppression."""
import math

from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from conftest import EXAMPLES, PAPER, Q_D, REGULATION

DEFAULT = QoSProfile(depth=10)
LATCHED = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def err(q):
    return math.hypot(q[0] - Q_D[0], q[1] - Q_D[1])


def test_inject_wrench_example_realtime(launch, ros):
    files = (PAPER, REGULATION)
    plant = launch("plant", params_files=files)
    ctrl = launch("controller", params_files=files)
    modes = []
    js = []  # (index of mode list at reception, error, velocity norm)
    ros.node.create_subscription(String, "/fjr/controller/mode", lambda m: modes.append(m.data), LATCHED)
    ros.node.create_subscription(
        JointState, "/joint_states",
        lambda m: js.append((len(modes), err(m.position), math.hypot(*m.velocity))), DEFAULT)
    # Settled at q_d: error and speed small (the arm starts at (0, 0) and settles in ~3 s).
    ros.wait_for(lambda: js and js[-1][1] < 0.01 and js[-1][2] < 0.01, 20, "arm settled at q_d",
                 procs=[plant, ctrl])
    assert modes and modes[-1] == "vibration_suppression", modes
    settled_at = len(js)
    n_modes = len(modes)

    script = launch.script("inject_wrench", EXAMPLES / "inject_wrench.py", "--fx", "0", "--fy", "-3",
                           "--duration", "1.0", "--rate", "100")
    ros.wait_for(lambda: "compliance" in modes[n_modes:], 15, "mode compliance after the push", procs=[plant, ctrl])
    ros.wait_for(lambda: "vibration_suppression" in modes[modes.index("compliance", n_modes):], 15,
                 "mode back to vibration_suppression", procs=[plant, ctrl])
    assert script.wait(15) == 0, script.stderr()
    assert "published" in script.stdout()
    seq = modes[n_modes:]
    assert seq[0] in ("transition", "compliance") and seq[-1] == "vibration_suppression", seq

    after = js[settled_at:]
    peak_i = max(range(len(after)), key=lambda i: after[i][1])
    peak = after[peak_i][1]
    assert peak > 0.1, f"the push moved the links only {peak:.3f} rad from q_d"
    # Returning: the error shrinks well below the peak after the force is gone.
    ros.wait_for(lambda: js[-1][1] < 0.5 * peak, 15, f"error shrinking below half the excursion {peak:.3f} rad",
                 procs=[plant, ctrl])
