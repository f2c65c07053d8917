# The helix graph, one node per service, on the image of docker/Dockerfile (docker/README.md).
# Not exercised by CI. From the repository root:
#
#   docker compose -f docker/compose.yaml up --build         simulator, controller, bridge
#   docker compose -f docker/compose.yaml exec controller /helix_entrypoint.sh \
#     ros2 run helix_control goal --position -0.010 -0.015 0.020 --approach 4 7 -4 --wait
#   open http://127.0.0.1:9090/?url=rerun+http://127.0.0.1:9876/proxy     the web viewer
#   docker compose -f docker/compose.yaml run --rm main_job  the main job (out/main_job/)
#
# Networking: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keeps DDS discovery on the loopback
# interface of one network namespace. The node services therefore share one: that of
# rerun_bridge (network_mode: service:...), which also publishes the viewer's two ports.
# They share its IPC namespace too, because Fast DDS takes participants whose network
# interfaces match for processes on one host and talks to them through shared memory in
# /dev/shm. Nothing leaves the project's network: no host networking, no multicast out.
name: helix

x-helix: &helix
  image: helix:jazzy
  build:
    context: ..
    dockerfile: docker/Dockerfile
  environment:
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-0}
    ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
  init: true
  stop_signal: SIGINT

services:
  rerun_bridge:
    <<: *helix
    # The gRPC data server must bind all interfaces of the container for the published port
    # to reach it; the web viewer page then connects to it at 127.0.0.1:9876 on your side.
    command: [helix, run, helix_rerun, rerun_bridge, --ros-args, -r, __ns:=/helix,
              -p, use_sim_time:=true, -p, sink:=serve, -p, serve_bind_ip:=0.0.0.0,
              -p, web_port:=9090, -p, grpc_port:=9876]
    ports:
      - "127.0.0.1:9090:9090"   # Rerun web viewer (HTTP)
      - "127.0.0.1:9876:9876"   # Rerun gRPC data server the viewer reads
    ipc: shareable

  simulator:
    <<: *helix
    command: [helix, run, helix_sim, simulator, --ros-args, -r, __ns:=/helix,
              -p, "real_time_factor:=${HELIX_REAL_TIME_FACTOR:-1.0}"]
    network_mode: service:rerun_bridge
    ipc: service:rerun_bridge
    depends_on: [rerun_bridge]

  controller:
    <<: *helix
    command: [helix, run, helix_control, controller, --ros-args, -r, __ns:=/helix,
              -p, use_sim_time:=true]
    network_mode: service:rerun_bridge
    ipc: service:rerun_bridge
    depends_on: [rerun_bridge]

  # The main job starts its own simulator, controller and bridge (in a private domain of its
  # own container) and exits with the summary; the recording lands in out/main_job/.
  main_job:
    <<: *helix
    profiles: [job]
    command: [main_job, --out, /helix/out/main_job]
    volumes:
      - ../out:/helix/out
