# A swarm across container hosts: the world (with its Zenoh router, REST and
# the run directory on a volume), three hosts each on its own network link to
# the world (each a Zenoh router linked to the world's, and the agents of its
# vehicles), and the live view. Build the image first (README, "Across
# machines"):
#
#   deploy/container/build.sh && docker-compose -f deploy/compose.yaml up -d
#   target/release/scentswarm status                # through the published router
#   docker-compose -f deploy/compose.yaml logs view  # the view's address with its token
#
# Everything a run varies is an environment variable with a default; the
# tests give each run its own project name (-p), ports and run name.
# Published ports are on the machine's loopback only.

x-common: &common
  image: ${SCENTSWARM_IMAGE:-scentswarm:latest}
  environment:
    RUST_LOG: ${RUST_LOG:-warn}

services:
  world:
    <<: *common
    hostname: world
    # Killed (a crash, an OOM), it is started again with the same flags, and
    # --or-resume goes on from the checkpoint on the volume.
    restart: on-failure
    command:
      - world
      - --scenario
      - ${SS_SCENARIO:-ring}
      - --agents
      - "${SS_AGENTS:-12}"
      - --duration
      - "${SS_DURATION:-600}"
      - --run
      - ${SS_RUN:-demo}
      - --out
      - /runs/${SS_RUN:-demo}
      - --or-resume
      - --clock
      - ${SS_CLOCK:-realtime}
      - --speed
      - "${SS_SPEED:-1}"
      - --join-timeout-s
      - "300"
      - --listen
      - tcp/0.0.0.0:7447
      - --listen
      - udp/0.0.0.0:7447
      - --rest
      - 0.0.0.0:8000
    volumes:
      - runs:/runs
    networks: [front, link-a, link-b, link-c]
    ports:
      - 127.0.0.1:${SS_ROUTER_PORT:-7447}:7447
      - 127.0.0.1:${SS_REST_PORT:-8000}:8000

  host-a: &host
    <<: *common
    hostname: host-a
    restart: on-failure
    command:
      - scentswarm
      - host
      - --name
      - host-a
      - --ids
      - ${SS_IDS_A:-0-3}
      - --run
      - ${SS_RUN:-demo}
      - --connect
      - ${SS_TRANSPORT:-tcp}/world:7447
      - --router-listen
      - tcp/0.0.0.0:7447
      - --world-timeout-s
      - "300"
      - --dir
      - /tmp/host
    networks: [link-a]

  host-b:
    <<: *host
    hostname: host-b
    command:
      - scentswarm
      - host
      - --name
      - host-b
      - --ids
      - ${SS_IDS_B:-4-7}
      - --run
      - ${SS_RUN:-demo}
      - --connect
      - ${SS_TRANSPORT:-tcp}/world:7447
      - --router-listen
      - tcp/0.0.0.0:7447
      - --world-timeout-s
      - "300"
      - --dir
      - /tmp/host
    networks: [link-b]

  host-c:
    <<: *host
    hostname: host-c
    command:
      - scentswarm
      - host
      - --name
      - host-c
      - --ids
      - ${SS_IDS_C:-8-11}
      - --run
      - ${SS_RUN:-demo}
      - --connect
      - ${SS_TRANSPORT:-tcp}/world:7447
      - --router-listen
      - tcp/0.0.0.0:7447
      - --world-timeout-s
      - "300"
      - --dir
      - /tmp/host
    networks: [link-c]

  view:
    <<: *common
    hostname: view
    restart: on-failure
    # Its address with a random token is in `docker-compose logs view`.
    command:
      - scentswarm
      - view
      - --run
      - ${SS_RUN:-demo}
      - --connect
      - tcp/world:7447
      - --http
      - 0.0.0.0:8080
    networks: [front]
    ports:
      - 127.0.0.1:${SS_VIEW_PORT:-8080}:8080

volumes:
  runs:

# Each host's only link is its own network to the world; `front` carries the
# published ports and the view. Docker gives each its subnet.
networks:
  front:
  link-a:
    internal: true
  link-b:
    internal: true
  link-c:
    internal: true
