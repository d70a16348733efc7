# redelta robot description: topology 4n-1 (4 arms) on the reference geometry.
# Units SI (m, kg, kg m^2, N m, N m/A, Ohm, m/s^2); angles in rad. Schema: docs/config.md.
#
# Assumed values (the reference studies do not publish theirs), plausible for a Delta with a
# 0.4 m upper arm and a 0.9 m carbon-fibre parallelogram:
#   platform_mass 1.0 kg        platform + gripper, no payload
#   upper_arm_mass 1.2 kg       aluminium arm with its clamp, centre of mass 0.16 m out
#   upper_arm_inertia 0.118     about the joint axis: arm structure 0.064 (uniform 0.4 m
#                               beam, m l^2/3) + reflected rotor 6e-5 kg m^2 x 30^2 gear
#   forearm_rod_mass 0.12 kg    ONE carbon rod of 0.9 m (each parallelogram has two)
#   elbow_mass 0.15 kg          ball joints, cross bar and springs at the elbow
# Actuators (torque at the joint, gear included), by nominal torque:
#   100 N m: torque_constant 10.0 N m/A, winding_resistance 1.2 Ohm  (120 W copper at 100 N m)
#    50 N m: torque_constant  6.0 N m/A, winding_resistance 1.5 Ohm, rotor inertia 0.027
#    10 N m: torque_constant  2.0 N m/A, winding_resistance 3.0 Ohm, rotor inertia 0.006
# Arms with a smaller motor override upper_arm_inertia (smaller reflected rotor inertia).

name: 4n-1
arms:
  - {angle: 0.0, torque_max: 100.0, torque_constant: 10.0, winding_resistance: 1.2}   # 0
  - {angle: 1.5707963267948966, torque_max: 10.0, torque_constant: 2.0, winding_resistance: 3.0, upper_arm_inertia: 0.07}   # pi/2
  - {angle: 3.141592653589793, torque_max: 100.0, torque_constant: 10.0, winding_resistance: 1.2}   # pi
  - {angle: 4.71238898038469, torque_max: 10.0, torque_constant: 2.0, winding_resistance: 3.0, upper_arm_inertia: 0.07}   # 3pi/2
geometry: {base_radius: 0.2, platform_radius: 0.05, upper_arm_length: 0.4, forearm_length: 0.9}
inertia: {platform_mass: 1.0, upper_arm_mass: 1.2, upper_arm_com: 0.16, upper_arm_inertia: 0.118,
          forearm_rod_mass: 0.12, elbow_mass: 0.15}
gravity: [0.0, 0.0, -9.81]
