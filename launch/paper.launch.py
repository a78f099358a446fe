"""The paper's scenario as two ROS 2 processes: fjr_plant_node and fjr_controller_node.

    ros2 launch fjr paper.launch.py [namespace:=/robot1] [params_file:=FILE] [overlay:=FILE]
        [clock_mode:=realtime|lockstep] [use_sim_time:=false] [log_level:=info]

`params_file` (default: the installed config/paper.yaml) and then `overlay` (optional, e.g.
`$(ros2 pkg prefix fjr)/share/fjr/config/scenarios/no_s.yaml`) are given to both nodes, in that
order (the later file wins); `clock_mode` and `use_sim_time`, shared parameters of both nodes, are
applied last. The nodes run until the launch is stopped (Ctrl-C); when either node exits, for
example on a bad parameter (exit code 2), the launch shuts down. paper.launch.xml and
paper.launch.yaml do the same.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction, OpaqueFunction, Shutdown
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, NotEqualsSubstitution
from launch_ros.actions import Node, SetParametersFromFile


def _check_params_files(context):
    # launch_ros would stop with a bare AssertionError on a missing file; say which one instead.
    for arg in ("params_file", "overlay"):
        path = LaunchConfiguration(arg).perform(context)
        if path and not os.path.isfile(path):
            raise RuntimeError(f"{arg}:={path}: no such file")
    return []


def _node(executable, namespace, parameters, log_level):
    return Node(
        package="fjr",
        executable=executable,
        name=executable,
        namespace=namespace,
        parameters=parameters,
        # The SROS2 enclave (used when ROS_SECURITY_ENABLE=true; the keystore comes from the
        # environment, ROS_SECURITY_KEYSTORE): docs/SECURITY.md.
        arguments=["--ros-args", "--log-level", log_level, "--enclave", f"/fjr/{executable}"],
        output="screen",
        on_exit=Shutdown(),  # the pair is incomplete without either node: end the launch
    )


def generate_launch_description():
    paper = os.path.join(get_package_share_directory("fjr"), "config", "paper.yaml")
    namespace = LaunchConfiguration("namespace")
    params_file = LaunchConfiguration("params_file")
    overlay = LaunchConfiguration("overlay")
    log_level = LaunchConfiguration("log_level")
    overrides = {
        "clock_mode": LaunchConfiguration("clock_mode"),
        "use_sim_time": LaunchConfiguration("use_sim_time"),
    }
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="", description="namespace of both nodes"),
        DeclareLaunchArgument("params_file", default_value=paper,
                              description="ROS 2 params file for both nodes"),
        DeclareLaunchArgument("overlay", default_value="",
                              description="optional second params file, applied after params_file"),
        DeclareLaunchArgument("clock_mode", default_value="realtime", choices=["realtime", "lockstep"],
                              description="realtime: wall-clock loop; lockstep: the plant publishes /clock"),
        DeclareLaunchArgument("use_sim_time", default_value="false", choices=["true", "false"],
                              description="realtime plant follows an external /clock"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="log level of both nodes (--ros-args --log-level)"),
        OpaqueFunction(function=_check_params_files),
        # Params files as the launch scope's files, so that an empty overlay is no file at all (a
        # Node's parameters=[''] would only be skipped with a warning) and the order is kept:
        # params_file, overlay, then each Node's own overrides.
        GroupAction([
            SetParametersFromFile(params_file),
            SetParametersFromFile(overlay, condition=IfCondition(NotEqualsSubstitution(overlay, ""))),
            _node("fjr_plant_node", namespace, [overrides], log_level),
            _node("fjr_controller_node", namespace, [overrides], log_level),
        ]),
    ])
