"""config/ros2_control/controllers.yaml against the nodes: its effort controller is the one
the nodes command by default, of the type whose topic and message they use, on joints the
distributor accepts as controller_joints (in the order the file's command line gives)."""

import re

import yaml
from conftest import REPO

from redelta_core import load_robot

CONTROLLERS = REPO / 'config' / 'ros2_control' / 'controllers.yaml'


def test_the_example_controllers_drive_the_robot_the_nodes_command():
    from redelta_nodes.command_interface import CommandInterface, interface_specs
    config = yaml.safe_load(CONTROLLERS.read_text())
    manager = config['controller_manager']['ros__parameters']
    assert manager['update_rate'] == 1000
    defaults = {spec.name: spec.default for spec in interface_specs()}
    name = defaults['controller_name']
    assert manager[name]['type'] == 'effort_controllers/JointGroupEffortController'
    assert manager['joint_state_broadcaster']['type'] == \
        'joint_state_broadcaster/JointStateBroadcaster'
    joints = config[name]['ros__parameters']['joints']
    robot = load_robot(REPO / 'config' / 'robots' / '4n-3.yaml')
    interface = CommandInterface.from_parameters(robot.joint_names, {
        'command_interface': 'ros2_control', 'controller_name': name,
        'controller_joints': joints})
    assert interface.command_topic == f'/{name}/commands'
    # the command line in the file's comment passes the same joints, in the same order
    given = re.search(r'controller_joints:=\[([^\]]*)\]', CONTROLLERS.read_text()).group(1)
    assert given.split(',') == joints
