# Parameters of the replay node (redelta_nodes replay); see docs/bags.md.
# ros2 run redelta_nodes replay --ros-args --params-file config/nodes/replay.yaml -p bag:=output/demo/bag
/**:
  ros__parameters:
    bag: ""                    # rosbag2 bag to replay (required)
    rate: 1.0                  # playback speed factor (> 0)
    start_offset: 0.0          # s skipped from the bag start
    loop: false
    topics: []                 # bag topic names to replay; empty: all
    remap: []                  # 'from:=to' renames, e.g. ["/delta/reference:=/test/reference"]
    queue_depth: 1000
    wait_for_subscribers: 0    # start only when every topic has this many subscribers
    sim_time_origin: first_clock   # under use_sim_time: first_clock | bag
    exit_at_end: true
