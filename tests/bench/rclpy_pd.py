#!/usr/bin/env python3
"""A plain motor PD controller in rclpy, for `scripts/bench`: answers fjr_plant_node like
fjr_controller_node does, so that the plant's in-loop latency measures rclpy's answer path.

    .venv/bin/python tests/bench/rclpy_pd.py [--ros-args -r __ns:=/robot1]

Subscribes `joint_states` and `motor_states` (reliable, keep-last 10, volatile, as the plant
publishes them) and, on each `motor_states` sample (the plant publishes it right after
`joint_states` of the same stamp), publishes on `fjr/torque_cmd` a sensor_msgs/JointState with
names joint1, joint2, effort = tau = K_P (theta_d - theta) - K_D dtheta, theta_d = q_d
(pi/4, pi/6), K_P = 100, K_D = 20 (no gravity term: stable on this plant; the point is the answer
latency, not control quality), header.stamp copied from the state. Runs until SIGINT/SIGTERM,
then prints one line: how many states it answered.
"""
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
THETA_D = (0.785398, 0.523599)
K_P, K_D = 100.0, 20.0
NAMES = ["joint1", "joint2"]


class MotorPd(Node):
    def __init__(self):
        super().__init__("rclpy_pd")
        self.answered = 0
        self.joint_states = 0
        self.pub = self.create_publisher(JointState, "fjr/torque_cmd", QOS)
        self.create_subscription(JointState, "joint_states", self.on_joint, QOS)
        self.create_subscription(JointState, "motor_states", self.on_motor, QOS)

    def on_joint(self, m):
        self.joint_states += 1

    def on_motor(self, m):
        th, dth = m.position, m.velocity
        if len(th) != 2 or len(dth) != 2:
            return
        cmd = JointState()
        cmd.header.stamp = m.header.stamp
        cmd.name = NAMES
        cmd.effort = [K_P * (THETA_D[i] - th[i]) - K_D * dth[i] for i in range(2)]
        self.pub.publish(cmd)
        self.answered += 1


def main():
    rclpy.init(args=sys.argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = MotorPd()
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    stop = []

    def on_signal(signum, frame):
        stop.append(signum)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        while not stop:
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    print(f"rclpy_pd: answered {node.answered} states ({node.joint_states} joint_states received)", flush=True)
    ex.remove_node(node)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
