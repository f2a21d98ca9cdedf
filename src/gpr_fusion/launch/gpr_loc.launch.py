"""ROS 2 launch file for a real Jazzy install: the gpr-loc graph with one parameters file.

    ros2 launch gpr_fusion gpr_loc.launch.py [params:=FILE] [use_sim_time:=true]

It starts the same nodes as `gpr-loc launch` (tools/gpr_graph/graph.py; a test checks the two
lists agree). Not runnable on machines without the `launch` packages (none on PyPI), so it is
untested here.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# (package, executable, node name) -- keep in step with tools/gpr_graph/graph.py
NODES = [
    ("gpr_preproc", "gpr_preproc_node", "gpr_preproc"),
    ("gpr_saliency", "gpr_saliency_node", "gpr_saliency"),
    ("gpr_odom", "gpr_odom_node", "gpr_odom"),
    ("gpr_fusion", "gpr_fusion_node", "gpr_fusion"),
]


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory("gpr_fusion"), "config", "gpr_loc.yaml")
    params = LaunchConfiguration("params")
    use_sim_time = LaunchConfiguration("use_sim_time")
    return LaunchDescription(
        [
            DeclareLaunchArgument("params", default_value=default_params, description="parameters YAML"),
            DeclareLaunchArgument("use_sim_time", default_value="false", description="follow /clock"),
            *[
                Node(
                    package=package,
                    executable=executable,
                    name=name,
                    parameters=[params, {"use_sim_time": use_sim_time}],
                    output="screen",
                )
                for package, executable, name in NODES
            ],
        ]
    )
