#!/bin/bash
# Source ROS 2 Jazzy and the redelta workspace, then run the command (default: bash).
set -e
source /opt/ros/jazzy/setup.bash
source /opt/redelta/ros2_ws/install/setup.bash
cd /opt/redelta
exec "$@"
