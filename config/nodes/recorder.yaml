# Parameters of the recorder node (redelta_nodes recorder); see docs/bags.md.
# ros2 run redelta_nodes recorder --ros-args -r __ns:=/delta --params-file config/nodes/recorder.yaml -p output:=output/bag
/**:
  ros__parameters:
    output: ""                 # bag directory to create (required; must not exist)
    storage: mcap              # mcap | sqlite3
    topics: []                 # empty: every topic of `scope` (relative names: node namespace)
    scope: namespace           # namespace | all
    include_topics: ["/clock", "/diagnostics"]   # recorded too, when they exist
    exclude_topics: ["/rosout", "/parameter_events"]
    queue_depth: 1000          # keep-last depth of each subscription
    split_size: 0              # bytes of messages per part; 0 = no split
    split_duration: 0.0        # seconds per part; 0 = no split
    sim_stamp: source          # use_sim_time: /clock in effect when a message was sent | reception
    flush_period: 0.5          # s (wall): at most this much is lost if the recorder is killed
    discovery_period: 0.5      # s (wall): re-check the graph for new topics
    poll_period: 0.005         # s (wall): take what came every this often, in one wake-up; 0 = per message
