# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Launch the redelta node chain (trajectory, kinematics, distributor, plant) in /delta.

    ros2 launch redelta_bringup chain.launch.py [robot:=<yaml>] [plant_robot:=<yaml>]
        [task:=<yaml>] [cycles:=3] [lockstep:=true] [method:=qp] [weighting:=energy]
        [payload:=0.0] [fail_actuator:=-1] [fail_time:=0.0] [namespace:=delta]

The same executables and parameter files (share/redelta_bringup/config/nodes/*.yaml) as
the demo; the arguments override single parameters.  In lockstep the plant publishes /clock
and the other nodes run on sim time; with lockstep:=false everything runs on the wall clock.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

ARGUMENTS = {
    'namespace': ('delta', 'namespace of every node and topic'),
    'robot': ('4n-3', "controller's robot YAML (path or topology name)"),
    'plant_robot': ('', "plant's robot YAML ('' = the controller's)"),
    'task': ('pick_and_place', 'task YAML (path or name in config/tasks)'),
    'cycles': ('3', 'task cycles (0 = as in the task file)'),
    'lockstep': ('true', 'lockstep simulation (true) or real time (false)'),
    'rate': ('1000.0', 'control and simulation rate, Hz'),
    'method': ('qp', "torque distribution: 'qp' or 'pinv'"),
    'weighting': ('energy', "QP weighting: 'energy' or 'capacity'"),
    'payload': ('0.0', 'payload on the plant only (unknown to the controller), kg'),
    'fail_actuator': ('-1', 'actuator that fails at fail_time (-1: none)'),
    'fail_time': ('0.0', 'failure time, s'),
}


def generate_launch_description():
    config = PathJoinSubstitution([FindPackageShare('redelta_bringup'), 'config'])
    arg = {name: LaunchConfiguration(name) for name in ARGUMENTS}
    lockstep = ParameterValue(arg['lockstep'], value_type=bool)
    rate = ParameterValue(arg['rate'], value_type=float)
    plant_robot = PythonExpression(["'", arg['plant_robot'], "' or '", arg['robot'], "'"])

    def node(name, overrides):
        return Node(package='redelta_nodes', executable=name, name=name,
                    namespace=arg['namespace'], output='screen', emulate_tty=True,
                    parameters=[PathJoinSubstitution([config, 'nodes', f'{name}.yaml']),
                                overrides])

    sim_time = {'use_sim_time': lockstep}
    return LaunchDescription([
        *[DeclareLaunchArgument(name, default_value=default, description=text)
          for name, (default, text) in ARGUMENTS.items()],
        node('plant', {'robot': plant_robot, 'lockstep': lockstep, 'rate': rate,
                       'payload_mass': ParameterValue(arg['payload'], value_type=float),
                       'scheduled_failure_actuator': ParameterValue(arg['fail_actuator'],
                                                                    value_type=int),
                       'scheduled_failure_time': ParameterValue(arg['fail_time'],
                                                                value_type=float)}),
        node('distributor', {'robot': arg['robot'], 'lockstep': lockstep, 'rate': rate,
                             'method': arg['method'], 'weighting': arg['weighting'],
                             **sim_time}),
        node('kinematics', {'robot': arg['robot'], 'lockstep': lockstep, **sim_time}),
        node('trajectory', {'robot': arg['robot'], 'task': arg['task'], 'lockstep': lockstep,
                            'rate': rate,
                            'cycles': ParameterValue(arg['cycles'], value_type=int),
                            **sim_time}),
    ])
