"""A suspended reader must not stop the loop.

A user's `ros2 topic echo /joint_states` suspended with Ctrl-Z keeps its DDS participant alive but
never acknowledges again. RustDDS then holds every sample for it and, once 8192 are outstanding
(8 s at 1 kHz), refuses new ones for *every* reader: without fjr's resilient publishers the plant
and the controller stop hearing each other until the suspended participant's lease expires. Here an
rclpy process subscribes to every high-rate fjr topic and is stopped with SIGSTOP (its lease set to
5 minutes, so expiry cannot rescue the loop); the lockstep scenario must still run through three
windows' worth of periods.
"""
import signal
import textwrap

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from conftest import stamp_ns

STUCK_READER = textwrap.dedent("""
    import sys
    import rclpy
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from geometry_msgs.msg import WrenchStamped
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node("fjr_suspended_echo")
    topics = [(JointState, "/joint_states"), (JointState, "/motor_states"), (WrenchStamped, "/fjr/wrench"),
              (JointState, "/fjr/torque_cmd"), (Float64MultiArray, "/fjr/controller/state"), (Clock, "/clock")]
    seen = set()
    for ty, name in topics:
        node.create_subscription(ty, name, lambda m, name=name: seen.add(name), QoSProfile(depth=10))
    while len(seen) < len(topics):
        rclpy.spin_once(node, timeout_sec=0.1)
    print("ready", flush=True)
    try:
        rclpy.spin(node)
    except Exception:  # SIGTERM at teardown shuts the context down under spin
        pass
""")

LONG_LEASE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="long_lease" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>300</sec></leaseDuration>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
"""

WINDOW = 8192  # RustDDS's reliable send window (samples)


def test_suspended_reader_does_not_stop_the_loop(launch, ros, tmp_path):
    lock = {"clock_mode": "lockstep"}
    plant = launch("plant", params=lock)
    ctrl = launch("controller", params=lock)
    script = tmp_path / "suspended_echo.py"
    script.write_text(STUCK_READER)
    profile = tmp_path / "long_lease.xml"
    profile.write_text(LONG_LEASE)
    reader = launch.script("suspended_echo", script,
                           env={"FASTRTPS_DEFAULT_PROFILES_FILE": str(profile)})
    ros.wait_for(lambda: "ready" in reader.stdout() and "fjr_suspended_echo" in ros.node.get_node_names(), 30,
                 "the reader to receive every topic and to be in the graph", procs=[plant, ctrl, reader])
    reader.popen.send_signal(signal.SIGSTOP)
    try:
        clock = []
        rebuilds = {}
        ros.node.create_subscription(Clock, "/clock", lambda m: clock.append(stamp_ns(m.clock)),
                                     QoSProfile(depth=10))

        def diag(arr):
            for s in arr.status:
                for kv in s.values:
                    if kv.key == "writer_rebuilds":
                        rebuilds[s.name] = int(kv.value)

        ros.node.create_subscription(DiagnosticArray, "/diagnostics", diag, QoSProfile(depth=10))
        ros.wait_for(lambda: clock, 20, "/clock", procs=[plant, ctrl])
        start = clock[-1]
        target = start + 3 * WINDOW * 10**6  # three windows of 1 ms periods past the suspension
        ros.wait_for(lambda: clock[-1] >= target, 120,
                     lambda: f"sim time to pass {target / 1e9:.1f} s with the reader suspended "
                             f"(reached {clock[-1] / 1e9:.3f} s)", procs=[plant, ctrl])
        # the suspended participant is still in the graph: its lease did not expire
        assert "fjr_suspended_echo" in ros.node.get_node_names(), ros.node.get_node_names()
        ros.wait_for(lambda: any(v > 0 for k, v in rebuilds.items() if "fjr_plant_node" in k)
                     and any(v > 0 for k, v in rebuilds.items() if "fjr_controller_node" in k),
                     20, lambda: f"diagnostics reporting replaced writers on both nodes ({rebuilds})")
    finally:
        reader.popen.send_signal(signal.SIGCONT)
