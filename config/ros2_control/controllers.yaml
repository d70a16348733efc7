# An example controller manager configuration for redelta on a robot driven by ros2_control
# (docs/ros2_control.md).  Joint names: those of config/robots/4n-3.yaml; the distributor's
# controller_joints parameter must list the effort controller's joints in the same order.
#
#   ros2 run redelta_nodes distributor --ros-args -r __ns:=/delta \
#     --params-file config/nodes/distributor.yaml -p lockstep:=false -p use_sim_time:=false \
#     -p command_interface:=ros2_control -p controller_name:=effort_controller \
#     -p "controller_joints:=[arm_1_joint,arm_2_joint,arm_3_joint,arm_4_joint]"
controller_manager:
  ros__parameters:
    update_rate: 1000   # Hz: /joint_states and the effort writes; the distributor answers each
    # /joint_states: every state interface of every joint; redelta reads the robot's joints
    # by name (position, velocity and effort: the hardware must export all three) and
    # ignores the others
    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster
    effort_controller:
      # deprecated after Jazzy: forward_command_controller/ForwardCommandController with
      # interface_name: effort takes the same Float64MultiArray on the same topic
      type: effort_controllers/JointGroupEffortController

effort_controller:
  ros__parameters:
    joints:
      - arm_1_joint
      - arm_2_joint
      - arm_3_joint
      - arm_4_joint
