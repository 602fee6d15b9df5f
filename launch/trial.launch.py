"""Start one trial of a named scenario on a full ROS 2 install.

    ros2 launch quadftc_ros trial.launch.py scenario:=ch4_rotor_1_loss50

It runs the four nodes with the thesis parameter files in config/ and the scenario's faults;
`quadftc trial NAME --engine ros` does the same and also maps every scenario setting onto the
parameters (use it when the scenario changes gains, rates or the vehicle).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("quadftc_ros")
    params = os.path.join(share, "config", "thesis_defaults.yaml")
    scenario = LaunchConfiguration("scenario")
    bag = LaunchConfiguration("bag")
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "scenario",
                default_value="ch4_rotor_1_loss50",
                description="scenario name (config/scenarios) or YAML file",
            ),
            DeclareLaunchArgument("bag", default_value="", description="bag folder to record ('' = none)"),
            Node(
                package="quadftc_ros",
                executable="recorder",
                name="recorder",
                parameters=[{"scenario": scenario, "output": bag}],
            ),
            Node(
                package="quadftc_ros",
                executable="fault_injector",
                name="fault_injector",
                parameters=[params, {"scenario": scenario}],
            ),
            Node(package="quadftc_ros", executable="controller", name="controller", parameters=[params]),
            Node(package="quadftc_ros", executable="plant", name="plant", parameters=[params]),
        ]
    )
