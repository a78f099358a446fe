"""Foreign peers: an rclpy motor-PD controller drives our plant; our controller drives an rclpy plant."""
import math
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from conftest import Q_D, parse_state, stamp_ns

QOS = QoSProfile(depth=10)
# The paper's robot (Table 1) as far as the baseline needs it.
M1 = M2 = 2.0
L1, R1, R2, G, K = 0.5, 0.2, 0.2, 9.81, 100.0
KP, KD = 100.0, 20.0


def gravity(q1, q2):
    g1 = (M1 * R1 + M2 * L1) * G * math.cos(q1) + M2 * R2 * G * math.cos(q1 + q2)
    g2 = M2 * R2 * G * math.cos(q1 + q2)
    return np.array([g1, g2])


def test_rclpy_motor_pd_controls_our_plant(launch, ros):
    plant = launch("plant", params={"clock_mode": "lockstep"})
    g_d = gravity(*Q_D)
    theta_ref = np.array(Q_D) + g_d / K
    answered, q_hist = [], []

    def on_motor(m):
        th, dth = np.array(m.position), np.array(m.velocity)
        tau = KP * (theta_ref - th) - KD * dth + g_d
        cmd = JointState()
        cmd.header.stamp = m.header.stamp
        cmd.name = ["joint1", "joint2"]
        cmd.effort = [float(tau[0]), float(tau[1])]
        pub.publish(cmd)
        answered.append(stamp_ns(m.header))

    pub = ros.node.create_publisher(JointState, "/fjr/torque_cmd", QOS)
    ros.node.create_subscription(JointState, "/motor_states", on_motor, QOS)
    ros.node.create_subscription(JointState, "/joint_states", lambda m: q_hist.append(
        (stamp_ns(m.header), math.hypot(m.position[0] - Q_D[0], m.position[1] - Q_D[1]))), QOS)
    # Lockstep: the plant advances only on our answers; 3 s of sim time.
    ros.wait_for(lambda: q_hist and q_hist[-1][0] >= 3 * 10**9, 60, "the plant to advance to 3 s under rclpy control",
                 procs=[plant])
    stamps = [s for s, _ in q_hist]
    assert all(b >= a for a, b in zip(stamps, stamps[1:])), "joint_states stamps went back"
    assert all(s % 10**6 == 0 for s in stamps), "stamps not on the 1 ms grid"
    e0 = q_hist[0][1]
    e_end = q_hist[-1][1]
    assert e0 > 0.5, e0  # starts at (0, 0)
    assert e_end < 0.2 * e0, f"q did not converge towards q_d: error {e0:.3f} -> {e_end:.3f} rad"


def test_our_controller_controls_rclpy_plant(launch, ros):
    # An rclpy plant publishes the three sensor_msgs/geometry_msgs topics (control_msgs is not
    # installed here): the controller's `state_input: separate_topics` matches them by stamp.
    ctrl = launch("controller", params={"state_input": "separate_topics"})
    # Stand-in plant: one link + one motor per axis, linear spring K, gravity of the paper's robot.
    I_L, B, D_L, D_M, DT = 0.6, 1.5, 0.2, 0.2, 0.001
    q = np.zeros(2)
    dq = np.zeros(2)
    th = q + gravity(*q) / K
    dth = np.zeros(2)
    tau = np.zeros(2)
    pj = ros.node.create_publisher(JointState, "/joint_states", QOS)
    pm = ros.node.create_publisher(JointState, "/motor_states", QOS)
    pw = ros.node.create_publisher(WrenchStamped, "/fjr/wrench", QOS)
    answers, states, modes = {}, [], []
    ros.node.create_subscription(JointState, "/fjr/torque_cmd", lambda m: answers.setdefault(stamp_ns(m.header), m), QOS)
    ros.node.create_subscription(Float64MultiArray, "/fjr/controller/state", lambda m: states.append(parse_state(m)), QOS)
    ros.node.create_subscription(String, "/fjr/controller/mode", lambda m: modes.append(m.data),
                                 QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    ros.wait_for(lambda: pj.get_subscription_count() and pm.get_subscription_count() and pw.get_subscription_count(),
                 15, "our controller to subscribe", procs=[ctrl])

    def publish(k):
        t = k * 1_000_000
        for pub, pos, vel, eff in ((pj, q, dq, K * (th - q)), (pm, th, dth, tau)):
            m = JointState()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 10**9)
            m.name = ["joint1", "joint2"]
            m.position, m.velocity, m.effort = [float(x) for x in pos], [float(x) for x in vel], [float(x) for x in eff]
            pub.publish(m)
        w = WrenchStamped()
        w.header.stamp.sec, w.header.stamp.nanosec = divmod(t, 10**9)
        w.header.frame_id = "base_link"
        pw.publish(w)
        return t

    def answered(t, timeout):
        end = time.monotonic() + timeout
        while t not in answers and time.monotonic() < end:
            ros.executor.spin_once(timeout_sec=0.005)
        return t in answers

    # State 0 is resent until answered (volatile QoS: samples before matching are lost); then each
    # state k is published once and must be answered with its stamp before the model steps.
    n_steps = 800
    for _ in range(100):
        if answered(publish(0), 0.05):
            break
    for k in range(n_steps):
        t = publish(k) if k else 0
        assert answered(t, 2.0), f"our controller did not answer state {k} (stamp {t} ns)"
        cmd = answers[t]
        assert list(cmd.name) == ["joint1", "joint2"] and len(cmd.effort) == 2
        assert all(math.isfinite(x) for x in cmd.effort)
        tau = np.array(cmd.effort)
        spring = K * (th - q)
        ddq = (spring - D_L * dq - gravity(*q)) / I_L
        ddth = (tau - spring - D_M * dth) / B
        dq, q = dq + DT * ddq, q + DT * (dq + DT * ddq)
        dth, th = dth + DT * ddth, th + DT * (dth + DT * ddth)
    assert sorted(answers) == [k * 1_000_000 for k in range(n_steps)], "an answer with a stamp we never sent"
    ros.wait_for(lambda: len(states) >= 0.9 * n_steps and modes, 5, "controller state and mode")
    st_stamps = [round(s["stamp"][0] * 1e9) for s in states]
    assert set(st_stamps) <= set(answers), "controller state stamps that are not our states' stamps"
    assert modes[-1] == "vibration_suppression", modes
    assert all(s["mode"][0] == 2 for s in states)
    assert all(math.isfinite(x) for s in states for v in s.values() for x in v)
