# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Launch the simulated plant alone (e.g. to drive it from your own controller).

    ros2 launch redelta_bringup plant.launch.py [robot:=4n-3] [lockstep:=true]
        [payload:=0.0] [namespace:=delta]

The parameters come from config/nodes/plant.yaml, these arguments override them.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    config = PathJoinSubstitution([FindPackageShare('redelta_bringup'), 'config'])
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='delta'),
        DeclareLaunchArgument('robot', default_value='4n-3'),
        DeclareLaunchArgument('lockstep', default_value='true'),
        DeclareLaunchArgument('payload', default_value='0.0'),
        Node(package='redelta_nodes', executable='plant', name='plant',
             namespace=LaunchConfiguration('namespace'), output='screen',
             parameters=[PathJoinSubstitution([config, 'nodes', 'plant.yaml']),
                         {'robot': LaunchConfiguration('robot'),
                          'lockstep': ParameterValue(LaunchConfiguration('lockstep'),
                                                     value_type=bool),
                          'payload_mass': ParameterValue(LaunchConfiguration('payload'),
                                                         value_type=float)}]),
    ])
