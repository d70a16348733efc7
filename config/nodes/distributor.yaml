# distributor node: task-space feedback (gains scaled by M(p)) + feedforward, then the QP.
# Runtime parameters: kp, kd, method, weighting, disabled_actuators, failure_*.
/**:
  ros__parameters:
    robot: config/robots/4n-3.yaml
    payload_mass: 0.0
    lockstep: true
    kp: 15000.0               # 1/s^2  (about 19.5 Hz natural frequency)
    kd: 250.0                 # 1/s    (damping ratio about 1)
    method: qp                # qp | pinv
    weighting: energy         # energy | capacity
    failure_detection: true
    failure_samples: 10
    failure_tolerance: 0.5
    failure_min_effort: 1.0
    use_sim_time: true
