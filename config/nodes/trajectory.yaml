# trajectory node (redelta_nodes trajectory): ros2 run redelta_nodes trajectory --ros-args
#   --params-file config/nodes/trajectory.yaml -p use_sim_time:=true
# Paths are relative to the working directory, else looked up in $REDELTA_CONFIG_DIR and
# share/redelta_bringup/config.
/**:
  ros__parameters:
    robot: config/robots/4n-3.yaml
    task: config/tasks/pick_and_place.yaml
    cycles: 0                 # 0: as many as the task file says
    rate: 1000.0              # Hz, = plant rate
    lockstep: true            # follow /clock (needs use_sim_time: true)
    lookahead: 50             # steps published ahead of the clock (> the plant's
                              # clock_period_steps); a goal takes effect this many steps late
    use_task_limits: true
    max_velocity: [2.0, 2.0, 2.0]
    max_acceleration: [20.0, 20.0, 20.0]
    max_jerk: [600.0, 600.0, 600.0]
    reachability_margin: 0.02
    use_sim_time: true
