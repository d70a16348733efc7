# Each redelta node in its own container on one network: a multi-machine deployment in
# miniature (DDS over UDP between containers, like between machines).
#   docker compose -f docker/compose.yaml up --build      (from the repository root)
# The plant runs lockstep and publishes /clock; the others follow it with use_sim_time.
# config/ is shared read-only; the recorder writes output/compose/bag_<date> on the host.
x-node: &node
  image: redelta:jazzy
  build:
    context: ..
    dockerfile: docker/Dockerfile
  environment:
    ROS_DOMAIN_ID: "42"
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
    # containers do not share /dev/shm: use UDP only, as separate machines would
    FASTDDS_BUILTIN_TRANSPORTS: UDPv4
    PYTHONUNBUFFERED: "1"
  volumes:
    - ../config:/opt/redelta/config:ro
  networks: [redelta]
  init: true                  # forwards SIGTERM from `docker compose stop` to the node

services:
  recorder:
    <<: *node
    volumes:
      - ../config:/opt/redelta/config:ro
      - ../output:/opt/redelta/output
    # the executable itself (not `ros2 run`), so SIGTERM reaches it and it closes the bag
    command: >-
      bash -c 'exec ros2_ws/install/redelta_nodes/lib/redelta_nodes/recorder --ros-args
      --params-file config/nodes/recorder.yaml -p use_sim_time:=true
      -p output:=output/compose/bag_$$(date +%Y%m%d_%H%M%S)'
  trajectory:
    <<: *node
    command: >-
      ros2 run redelta_nodes trajectory --ros-args --params-file config/nodes/trajectory.yaml
      -p use_sim_time:=true -p robot:=config/robots/4n-3.yaml
      -p task:=config/tasks/pick_and_place.yaml
  kinematics:
    <<: *node
    command: >-
      ros2 run redelta_nodes kinematics --ros-args --params-file config/nodes/kinematics.yaml
      -p use_sim_time:=true -p robot:=config/robots/4n-3.yaml
  distributor:
    <<: *node
    command: >-
      ros2 run redelta_nodes distributor --ros-args --params-file config/nodes/distributor.yaml
      -p use_sim_time:=true -p robot:=config/robots/4n-3.yaml
  plant:
    <<: *node
    depends_on: [recorder, trajectory, kinematics, distributor]
    # step 0 only once the distributor and the recorder listen (joint_states) and the
    # recorder has platform_pose: the bag holds the whole run
    command: >-
      ros2 run redelta_nodes plant --ros-args --params-file config/nodes/plant.yaml
      -p robot:=config/robots/4n-3.yaml -p wait_for_subscribers:=2
      -p wait_for_pose_subscribers:=1

networks:
  redelta:
    driver: bridge
