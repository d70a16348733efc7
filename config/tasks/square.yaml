# A 0.2 m square on the mid-workspace plane, visiting the workspace in all four directions.
name: square
start: [0.1, 0.1, -0.775]
cycles: 1
limits:
  max_velocity: [1.0, 1.0, 1.0]
  max_acceleration: [10.0, 10.0, 10.0]
  max_jerk: [300.0, 300.0, 300.0]
waypoints:
  - {position: [-0.1, 0.1, -0.775], dwell: 0.02}
  - {position: [-0.1, -0.1, -0.775], dwell: 0.02}
  - {position: [0.1, -0.1, -0.775], dwell: 0.02}
  - {position: [0.1, 0.1, -0.775], dwell: 0.02}
