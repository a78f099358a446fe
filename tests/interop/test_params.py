"""Parameters: rclpy lists, gets and sets parameters on both nodes through the standard services."""
import math
import subprocess

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from conftest import PAPER, Q_D, REGULATION, binary

D = Parameter.Type.DOUBLE
DA = Parameter.Type.DOUBLE_ARRAY


def client(ros, target):
    c = AsyncParameterClient(ros.node, target)
    assert c.wait_for_services(timeout_sec=20.0), f"parameter services of {target} not found"
    ros.spin_for(0.3)  # the first request right after matching can be lost (ros2-client-facts.md)
    return c


def call(ros, future, what):
    return ros.spin_until_future(future, 15.0, what)


def values(ros, c, names):
    got = call(ros, c.get_parameters(names), f"get {names}").values
    return {n: Parameter.from_parameter_msg(ParameterMsg(name=n, value=v)).value for n, v in zip(names, got)}


def set_one(ros, c, name, ty, value):
    r = call(ros, c.set_parameters([Parameter(name, ty, value)]), f"set {name}").results
    assert len(r) == 1
    return r[0]


def test_parameters_list_get_set(launch, ros):
    files = (PAPER, REGULATION)
    plant = launch("plant", params_files=files)
    ctrl = launch("controller", params_files=files)
    cc = client(ros, "/fjr_controller_node")
    pc = client(ros, "/fjr_plant_node")

    cnames = set(call(ros, cc.list_parameters(), "list controller").result.names)
    pnames = set(call(ros, pc.list_parameters(), "list plant").result.names)
    for n in ["gains.k_p", "gains.k_d", "desired_position", "force_region.radius", "force_region.kappa",
              "control_rate", "clock_mode", "law", "model.stiffness", "torque_limit.max", "state_timeout",
              "use_sim_time"]:
        assert n in cnames, f"controller does not list {n}"
    for n in ["control_rate", "clock_mode", "model.stiffness", "model.link_mass", "wrench_cmd_timeout",
              "force_events.start", "watchdog.timeout", "use_sim_time"]:
        assert n in pnames, f"plant does not list {n}"

    v = values(ros, cc, ["desired_position", "gains.k_p", "force_region.radius", "control_rate", "law"])
    assert list(v["desired_position"]) == [Q_D[0], Q_D[1]]
    assert list(v["gains.k_p"]) == [10.0, 10.0]
    assert v["force_region.radius"] == 2.0 and v["control_rate"] == 1000.0 and v["law"] == "unified"
    types = call(ros, cc.get_parameter_types(["desired_position", "control_rate", "law"]), "types").types
    assert list(types) == [ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_DOUBLE,
                           ParameterType.PARAMETER_STRING]
    pv = values(ros, pc, ["model.stiffness", "wrench_cmd_timeout", "force_events.start"])
    assert list(pv["model.stiffness"]) == [100.0, 100.0] and pv["wrench_cmd_timeout"] == 0.5
    assert list(pv["force_events.start"]) == []  # regulation.yaml overlay

    # Invalid value: refused with the same message as in a params file; value unchanged.
    r = set_one(ros, cc, "gains.k_p", DA, [10.0, -1.0])
    assert not r.successful
    assert "parameter 'gains.k_p[1]' = -1.0: must be finite and > 0" in r.reason, r.reason
    assert list(values(ros, cc, ["gains.k_p"])["gains.k_p"]) == [10.0, 10.0]

    # Structural: refused with a reason, on both nodes.
    for c in (cc, pc):
        r = set_one(ros, c, "control_rate", D, 500.0)
        assert not r.successful
        assert "cannot be changed while the node runs" in r.reason, r.reason
    assert values(ros, cc, ["control_rate"])["control_rate"] == 1000.0

    # Type change (integers into a double array) is refused by ros2-client.
    r = set_one(ros, cc, "desired_position", Parameter.Type.INTEGER_ARRAY, [1, 0])
    assert not r.successful and r.reason, r.reason

    # Valid runtime changes: a plant one and a controller retune that must take effect.
    r = set_one(ros, pc, "wrench_cmd_timeout", D, 0.6)
    assert r.successful, r.reason
    assert values(ros, pc, ["wrench_cmd_timeout"])["wrench_cmd_timeout"] == 0.6

    target = (0.5, 0.3)
    last = []

    def keep_last(m):
        last[:] = [m]

    ros.node.create_subscription(JointState, "/joint_states", keep_last, QoSProfile(depth=10))
    ros.wait_for(lambda: last, 10, "joint_states")
    r = set_one(ros, cc, "desired_position", DA, list(target))
    assert r.successful, r.reason
    assert list(values(ros, cc, ["desired_position"])["desired_position"]) == list(target)

    def err():
        q = last[-1].position
        return math.hypot(q[0] - target[0], q[1] - target[1])

    ros.wait_for(lambda: err() < 0.01 and math.hypot(*last[-1].velocity) < 0.02, 20,
                 f"joint_states converging to the retuned desired_position {target}", procs=[plant, ctrl])


def test_bad_parameter_on_command_line_exits_2(ros_env):
    """Not DDS-related, but the same binaries: a bad -p value ends with exit 2 and a precise message."""
    exe = binary("fjr_controller_node")
    p = subprocess.run([str(exe), "--ros-args", "--params-file", str(PAPER), "-p", "gains.k_p:=[10.0,-1.0]"],
                       env=ros_env, capture_output=True, text=True, timeout=20)
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert "gains.k_p[1]" in p.stderr and "-1" in p.stderr and "> 0" in p.stderr, p.stderr[-2000:]
