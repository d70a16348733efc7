# The classic 25/305/25 mm pick-and-place cycle on the mid-workspace plane z = -0.775 m:
# lift 25 mm, traverse 305 mm, lower 25 mm, dwell, and back.  Base frame, m and s.
# Each move is a jerk-limited rest-to-rest ruckig segment (the community ruckig has no
# intermediate waypoints).  Limits are per axis; the trajectory node's parameters override
# them only when its `use_task_limits` parameter is false.
name: pick_and_place
start: [-0.1525, 0.0, -0.775]
cycles: 3
limits:
  max_velocity: [2.0, 2.0, 2.0]         # m/s
  max_acceleration: [20.0, 20.0, 20.0]  # m/s^2
  max_jerk: [600.0, 600.0, 600.0]       # m/s^3
waypoints:
  - {position: [-0.1525, 0.0, -0.750], dwell: 0.0}   # lift at the pick place
  - {position: [0.1525, 0.0, -0.750], dwell: 0.0}    # traverse 305 mm
  - {position: [0.1525, 0.0, -0.775], dwell: 0.05}   # lower and place
  - {position: [0.1525, 0.0, -0.750], dwell: 0.0}    # lift
  - {position: [-0.1525, 0.0, -0.750], dwell: 0.0}   # traverse back
  - {position: [-0.1525, 0.0, -0.775], dwell: 0.05}  # lower and pick
