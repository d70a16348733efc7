# visualizer node (redelta_nodes visualizer): ros2 run redelta_nodes visualizer --ros-args
#   --params-file config/nodes/visualizer.yaml
# Markers of the whole linkage on /delta/markers (visualization_msgs/MarkerArray, frame
# base) for RViz2 and Foxglove, the passive joints on /delta/passive_joint_states.
/**:
  ros__parameters:
    robot: config/robots/4n-3.yaml
    lockstep: true            # the QoS of the chain it watches (false: real time)
    rate: 30.0                # marker arrays per second of wall time, Hz
    frame_id: base
    capability: false         # also the force zonotope and the commanded wrench arrow
    capability_scale: 0.0001  # m per N of the zonotope
    wrench_scale: 0.0002      # m per N of the wrench arrow
    path_points: 2000         # reference positions kept for the path
    path_spacing: 0.002       # m between the path's points
    path_period: 0.5          # s: the path is re-sent at most this often (when it grew)
    max_loop_residual: 0.001  # m: joint_states whose angles close the loops worse are dropped
    # joint_command (redelta's stamped topics) | ros2_control (docs/ros2_control.md)
    command_interface: joint_command
    controller_name: effort_controller   # ros2_control: /<controller_name>/commands
