# plant node: the simulated robot.  It is the clock in lockstep (use_sim_time must be false).
/**:
  ros__parameters:
    robot: config/robots/4n-3.yaml
    engine: model             # model (redelta_core, RK4) | mujoco (the linkage: docs/mujoco.md)
    payload_mass: 0.0         # kg unknown to the controller
    rate: 1000.0
    lockstep: true
    initial_position: [-0.1525, 0.0, -0.775]
    viscous_friction: 0.0
    coulomb_friction: 0.0
    torque_limit_scale: 1.0
    position_noise: 0.0
    velocity_noise: 0.0
    noise_seed: 0
    scheduled_failure_actuator: -1
    scheduled_failure_time: 0.0
    command_timeout: 0.02           # real time: older commands engage the safe stop (s)
    stamp_tolerance: 0.005          # real time: commands stamped further ahead are dropped (s)
    safe_stop_damping: 40.0         # 1/s
    safe_stop_stiffness: 400.0      # 1/s^2: the position hold after the braking
    max_external_force: 1000.0      # N: larger external_wrench forces are dropped
    resend_period: 0.2
    clock_period_steps: 25          # lockstep: /clock every 25 steps (40 Hz sim clock): the
                                    # sim-time nodes wake 25x less; the trajectory's lookahead
                                    # (50) must exceed it
    wait_for_subscribers: 0         # lockstep: joint_states subscribers needed before step 0
    wait_for_pose_subscribers: 0    # lockstep: platform_pose subscribers needed before step 0
    max_steps: 0                    # lockstep: stop after this many steps (0: never)
    # joint_command (redelta's stamped topics) | ros2_control (docs/ros2_control.md)
    command_interface: joint_command
    controller_name: effort_controller   # ros2_control: /<controller_name>/commands
