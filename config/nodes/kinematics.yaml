# kinematics node: IK, Jacobian and inverse dynamics of the controller's model.
/**:
  ros__parameters:
    robot: config/robots/4n-3.yaml
    payload_mass: 0.0         # kg the controller assumes
    poll_period: 0.005        # real time: references taken this often (s)
    use_sim_time: true
