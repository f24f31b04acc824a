# With deploy/compose.yaml: the same swarm, secure. Every process
# authenticates, and the world's router confines each host to its own
# vehicles' keys (Zenoh's access control); REST is off (it has no
# authentication). Each container gets only its own file of SS_SECURE, a
# directory that `scentswarm secure` writes:
#
#   target/release/scentswarm secure --scenario ring --agents 12 --run demo \
#     --listen tcp/0.0.0.0:7447 --connect tcp/world:7447 \
#     --host host-a=0-3 --host host-b=4-7 --host host-c=8-11 --out "$PWD/secure"
#   SS_SECURE=$PWD/secure docker-compose -f deploy/compose.yaml -f deploy/compose.secure.yaml up -d
#   target/release/scentswarm status --zenoh-config secure/observer.json5
#
# A host's router listens on its loopback only: its agents are its own
# processes, and present its credentials there (NAME-users.txt); its link to
# the world carries the same credentials.


services:
  world:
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
      - --zenoh-config
      - ${SS_SECURE}/router.json5
      - --session-config
      - ${SS_SECURE}/world.json5
    volumes:
      - ${SS_SECURE}/router.json5:${SS_SECURE}/router.json5:ro
      - ${SS_SECURE}/users.txt:${SS_SECURE}/users.txt:ro
      - ${SS_SECURE}/world.json5:${SS_SECURE}/world.json5:ro

  host-a:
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
      - tcp/127.0.0.1:7447
      - --world-timeout-s
      - "300"
      - --dir
      - /tmp/host
      - --zenoh-config
      - ${SS_SECURE}/host-a.json5
    volumes:
      - ${SS_SECURE}/host-a.json5:${SS_SECURE}/host-a.json5:ro
      - ${SS_SECURE}/host-a-users.txt:${SS_SECURE}/host-a-users.txt:ro

  host-b:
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
      - tcp/127.0.0.1:7447
      - --world-timeout-s
      - "300"
      - --dir
      - /tmp/host
      - --zenoh-config
      - ${SS_SECURE}/host-b.json5
    volumes:
      - ${SS_SECURE}/host-b.json5:${SS_SECURE}/host-b.json5:ro
      - ${SS_SECURE}/host-b-users.txt:${SS_SECURE}/host-b-users.txt:ro

  host-c:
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
      - tcp/127.0.0.1:7447
      - --world-timeout-s
      - "300"
      - --dir
      - /tmp/host
      - --zenoh-config
      - ${SS_SECURE}/host-c.json5
    volumes:
      - ${SS_SECURE}/host-c.json5:${SS_SECURE}/host-c.json5:ro
      - ${SS_SECURE}/host-c-users.txt:${SS_SECURE}/host-c-users.txt:ro

  view:
    command:
      - scentswarm
      - view
      - --run
      - ${SS_RUN:-demo}
      - --connect
      - tcp/world:7447
      - --http
      - 0.0.0.0:8080
      - --zenoh-config
      - ${SS_SECURE}/observer.json5
    volumes:
      - ${SS_SECURE}/observer.json5:${SS_SECURE}/observer.json5:ro
