"""Sim time: in lockstep, an rclpy node with use_sim_time:=true follows the plant's /clock."""
import time

import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from conftest import stamp_ns


def test_rclpy_follows_our_clock_in_lockstep(launch, ros):
    lock = {"clock_mode": "lockstep"}
    plant = launch("plant", params=lock)
    ctrl = launch("controller", params=lock)
    node = ros.add_node(rclpy.create_node(
        "fjr_sim_time_follower", context=ros.context,
        parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)]))
    clock = node.get_clock()
    samples = []  # (joint_states stamp ns, follower's now() ns)
    clocks = []
    node.create_subscription(JointState, "/joint_states",
                             lambda m: samples.append((stamp_ns(m.header), clock.now().nanoseconds)),
                             QoSProfile(depth=10))
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(stamp_ns(m.clock)), QoSProfile(depth=10))
    ros.wait_for(lambda: samples and samples[-1][0] > 2 * 10**9, 20, "sim time past 2 s", procs=[plant, ctrl])
    assert clock.ros_time_is_active, "use_sim_time did not activate ROS time"
    t_wall0, t_sim0 = time.monotonic(), clock.now().nanoseconds
    ros.wait_for(lambda: clock.now().nanoseconds > t_sim0 + 2 * 10**9, 20, "the follower's clock to advance 2 s")
    wall = time.monotonic() - t_wall0

    # Our clock: 1 ms steps, never going back.
    assert clocks and all(c % 10**6 == 0 for c in clocks), "/clock is not on the 1 ms grid"
    assert all(b >= a for a, b in zip(clocks, clocks[1:])), "/clock went backwards"
    # The follower's now() matches the stamps of the states it receives (same time base, small lag).
    late = [s for s in samples if s[0] > 10**9]
    diffs = sorted(abs(now - st) for st, now in late)
    median = diffs[len(diffs) // 2]
    assert median < 20 * 10**6, f"follower clock differs from joint_states stamps by {median / 1e6:.1f} ms (median)"
    assert diffs[int(0.99 * (len(diffs) - 1))] < 200 * 10**6, "follower clock far from stamps (p99)"
    # lockstep runs faster than real time here (informative bound: at least real time)
    assert 2.0 / wall > 1.0, f"lockstep ran at only {2.0 / wall:.2f}x real time"


def test_plant_follows_rclpy_clock(launch, ros):
    """use_sim_time:=true in realtime mode: the plant follows a rosgraph_msgs/Clock published by rclpy
    (one period per 1 ms of /clock, stamps = /clock time, standing still when the clock stops)."""
    plant = launch("plant", params={"use_sim_time": "true"})
    stamps = []
    ros.node.create_subscription(JointState, "/joint_states", lambda m: stamps.append(stamp_ns(m.header)),
                                 QoSProfile(depth=100))
    pub = ros.node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
    ros.wait_for(lambda: pub.get_subscription_count() >= 1, 15, "the plant to subscribe to /clock", procs=[plant])

    def publish(t_ns):
        c = Clock()
        c.clock.sec, c.clock.nanosec = divmod(t_ns, 10**9)
        pub.publish(c)

    base = 100 * 10**9
    k = 0
    # Publish 1 ms ticks until the plant answers with a state stamped on our clock (discovery),
    # then 300 more.
    deadline = time.monotonic() + 15
    while not stamps or stamps[-1] < base:
        assert time.monotonic() < deadline, "the plant never published a state stamped with our /clock"
        publish(base + k * 10**6)
        k += 1
        ros.spin_for(0.002)
    for _ in range(300):
        publish(base + k * 10**6)
        k += 1
        ros.spin_for(0.001)
    last = base + (k - 1) * 10**6
    ros.wait_for(lambda: stamps[-1] == last, 5, f"a state stamped with the last /clock time {last} ns", procs=[plant])
    ours = [s for s in stamps if s >= base]
    assert all(s % 10**6 == 0 and s <= last for s in ours), "stamps not on our /clock"
    assert all(b >= a for a, b in zip(ours, ours[1:])), "stamps went back"
    n = len(stamps)
    ros.spin_for(0.3)  # the clock stands still: the plant must not advance on its own
    assert all(s <= last for s in stamps[n:]), "the plant advanced without /clock"
