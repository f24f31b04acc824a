# The swarm on Docker Swarm across several machines: the world (its Zenoh
# router, REST and the run directory on a volume), a `host` service of K
# tasks that each take their share of the vehicles (`scentswarm host --share
# SLOT/K`, the slot from Swarm's {{.Task.Slot}}), and the live view. On a
# swarm's manager, with the image on every node (docs/hosts.md, "On Docker
# Swarm"):
#
#   docker stack deploy --resolve-image never -c deploy/stack.yaml ss       # deploy
#   docker service update --replicas 4 \
#     --env-add 'SCENTSWARM_HOST_SHARE={{.Task.Slot}}/4' ss_host           # scale to 4 hosts
#   docker stack rm ss                                                     # tear down
#
# Everything a run varies is an environment variable with a default, read
# when the stack is deployed. The world and the view run on the manager and
# publish their ports there, in host mode: the manager's address reaches the
# world's router, REST and the view from outside the swarm (on every address
# of the manager: Swarm takes no host address). Any node reaches them over
# the overlay network: docker run --network ss_swarm IMAGE scentswarm status
# --connect tcp/world:7447. No service uses Swarm's virtual IPs or routing
# mesh (endpoint_mode dnsrr, host-mode ports): both need the kernel's IPVS,
# which not every machine has (docs/hosts.md, "On Docker Swarm").

x-common: &common
  image: ${SCENTSWARM_IMAGE:-scentswarm:latest}
  networks: [swarm]

services:
  world:
    <<: *common
    hostname: world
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
      - --rest
      - 0.0.0.0:8000
    environment:
      RUST_LOG: ${RUST_LOG:-warn}
    volumes:
      - runs:/runs
    ports:
      - { target: 7447, published: "${SS_ROUTER_PORT:-7447}", protocol: tcp, mode: host }
      - { target: 8000, published: "${SS_REST_PORT:-8000}", protocol: tcp, mode: host }
    deploy:
      replicas: 1
      endpoint_mode: dnsrr
      # The run directory's volume is a node's own: the world stays on the
      # manager, so that started again (a crash, an OOM) it resumes from
      # its checkpoint. Its last word ends the run: done, it is not started
      # again.
      placement:
        constraints: [node.role == manager]
      restart_policy:
        condition: on-failure
        delay: 1s

  host:
    <<: *common
    # Task K is host-K: a task started again (its node back, or moved to
    # another) has the same name, and its own old claims are no clash.
    hostname: "host-{{.Task.Slot}}"
    command:
      - scentswarm
      - host
      - --run
      - ${SS_RUN:-demo}
      - --connect
      - tcp/world:7447
      - --router-listen
      - tcp/0.0.0.0:7447
      - --world-timeout-s
      - "300"
      - --dir
      - /tmp/host
    environment:
      RUST_LOG: ${RUST_LOG:-warn}
      # Swarm fills in the slot of each task (templates work in the
      # environment, not in the command); K is the number of tasks.
      SCENTSWARM_HOST_SHARE: "{{.Task.Slot}}/${SS_HOSTS:-3}"
    deploy:
      replicas: ${SS_HOSTS:-3}
      endpoint_mode: dnsrr
      placement:
        # 1: one host task per node (a node away, its task waits for it
        # rather than doubling up on another); 0: no limit.
        max_replicas_per_node: ${SS_HOSTS_PER_NODE:-0}
      restart_policy:
        condition: on-failure
        delay: 1s
      # A new count of shares moves vehicles between tasks: every task is
      # stopped, then every one started with its new share, so that an old
      # share and a new one never both run a vehicle.
      update_config:
        parallelism: 0
        order: stop-first
        failure_action: continue

  view:
    <<: *common
    hostname: view
    # Its address with a random token: docker service logs ss_view.
    command:
      - scentswarm
      - view
      - --run
      - ${SS_RUN:-demo}
      - --connect
      - tcp/world:7447
      - --http
      - 0.0.0.0:8080
    ports:
      - { target: 8080, published: "${SS_VIEW_PORT:-8080}", protocol: tcp, mode: host }
    deploy:
      endpoint_mode: dnsrr
      placement:
        constraints: [node.role == manager]
      restart_policy:
        condition: on-failure
        delay: 1s

volumes:
  runs:

# One overlay network across the nodes; attachable, so that a container
# started by hand (docker run --network ss_swarm ...) reaches the world too.
networks:
  swarm:
    driver: overlay
    attachable: true
