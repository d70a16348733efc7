# The 25/305/25 mm pick-and-place cycle (pick at x = -152.5 mm, place at +152.5 mm on
# z = -775 mm, corners blended by 12.5 mm arcs) as fast as the robot's torque limits allow:
# the trajectory node computes it at start for its robot (TOPP-RA on the exact torque
# zonotope, then jerk-limited; docs/studies.md).  Base frame; m, kg, m/s^3, rad, s.
kind: time_optimal
name: pick_and_place_time_optimal
cycles: 3
torque_margin: 0.1        # of each torque limit kept for the feedback
payload: 0.0              # kg the cycle is planned for (the plant's payload should match)
jerk_max: 5000.0          # path jerk limit, m/s^3 (null: torque-limited only)
spacing: 0.001            # grid along the path, m
dwell: 0.0                # s at the pick and at the place point
centre: [0.0, 0.0, -0.775]
up: 0.025
across: 0.305
heading: 0.0
blend_radius: 0.0125
