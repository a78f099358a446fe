"""Replay: a rosbags-written bag of wrench commands, played back by rclpy at its recorded timing,
reproduces the compliance transition."""
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from conftest import PAPER, Q_D, REGULATION

T0 = 1_700_000_000 * 10**9  # bag time of the first sample


def write_wrench_bag(path, typestore):
    WS = typestore.types["geometry_msgs/msg/WrenchStamped"]
    Header = typestore.types["std_msgs/msg/Header"]
    Time = typestore.types["builtin_interfaces/msg/Time"]
    Wrench = typestore.types["geometry_msgs/msg/Wrench"]
    Vector3 = typestore.types["geometry_msgs/msg/Vector3"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/fjr/wrench_cmd", "geometry_msgs/msg/WrenchStamped", typestore=typestore)
        for i in range(100):  # 1 s at 100 Hz
            t = T0 + i * 10_000_000
            msg = WS(header=Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id="base_link"),
                     wrench=Wrench(force=Vector3(x=0.0, y=-3.0, z=0.0), torque=Vector3(x=0.0, y=0.0, z=0.0)))
            w.write(conn, t, typestore.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped"))


def test_replay_wrench_bag(launch, ros, tmp_path):
    typestore = get_typestore(Stores.ROS2_JAZZY)
    bag = tmp_path / "wrench_bag"
    write_wrench_bag(bag, typestore)

    files = (PAPER, REGULATION)
    plant = launch("plant", params_files=files)
    ctrl = launch("controller", params_files=files)
    modes, last = [], []
    ros.node.create_subscription(String, "/fjr/controller/mode", lambda m: modes.append(m.data),
                                 QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))

    def keep(m):
        last[:] = [m]

    ros.node.create_subscription(JointState, "/joint_states", keep, QoSProfile(depth=10))
    injected = []

    def on_diag(arr):
        for st in arr.status:
            if "fjr_plant_node" in st.name:
                injected.extend(int(kv.value) for kv in st.values if kv.key == "injected_wrenches")

    ros.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, QoSProfile(depth=10))
    pub = ros.node.create_publisher(WrenchStamped, "/fjr/wrench_cmd", QoSProfile(depth=10))
    ros.wait_for(lambda: last and abs(last[0].position[0] - Q_D[0]) < 0.01 and abs(last[0].position[1] - Q_D[1]) < 0.01
                 and pub.get_subscription_count() > 0, 20, "arm settled and the plant subscribed", procs=[plant, ctrl])
    n_modes = len(modes)
    assert modes[-1] == "vibration_suppression"

    # Play back: raw CDR from the bag, published at the recorded timing (like `ros2 bag play`).
    sent = 0
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/fjr/wrench_cmd"]
        assert conns and conns[0].msgtype == "geometry_msgs/msg/WrenchStamped"
        start, first = time.monotonic(), None
        for conn, t, raw in reader.messages(connections=conns):
            first = t if first is None else first
            delay = start + (t - first) * 1e-9 - time.monotonic()
            if delay > 0:
                ros.spin_for(delay)
            pub.publish(bytes(raw))  # rclpy publishes serialized bytes as they are
            sent += 1
    assert sent == 100

    ros.wait_for(lambda: "compliance" in modes[n_modes:], 10, "compliance after the replayed push", procs=[plant, ctrl])
    ros.wait_for(lambda: "vibration_suppression" in modes[modes.index("compliance", n_modes):], 15,
                 "back to vibration_suppression", procs=[plant, ctrl])
    # The plant took (nearly) every replayed sample (a few may go to discovery: volatile QoS).
    ros.wait_for(lambda: injected and injected[-1] >= 90, 5, "plant diagnostics counting >= 90 injected wrenches")
    assert injected[-1] <= 100, injected[-1]
