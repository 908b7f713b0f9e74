# Planner swap: the example external planner (navsafe-example-planner, which
# knows only the DDS topics of docs/protocol.md) drives the server's robot
# instead of our agent, and the same evaluator, with the same benchmark
# episodes as docker/compose.demo.yml, judges it by what happens in the world.
#
#   docker-compose -f docker/compose.planner.yml up --build --abort-on-container-exit --exit-code-from evaluator
#
# To judge your own planner, replace the `planner` service's image and
# command: it needs only the DDS domain, partition and discovery server
# below. Live page: http://127.0.0.1:8082/ (NAVSAFE_EVAL_PORT). Results on
# the volume `results`:
#   docker cp "$(docker-compose -f docker/compose.planner.yml ps -q evaluator)":/var/lib/navsafe/results ./out/planner
# Variables: NAVSAFE_EPISODES (50), NAVSAFE_DOMAIN_ID (0),
# NAVSAFE_PARTITION (planner), NAVSAFE_IMAGE.
version: "2.4"

x-navsafe: &navsafe
  image: ${NAVSAFE_IMAGE:-navsafe:0.1.0}
  build:
    context: ..
    dockerfile: docker/Dockerfile
  init: true
  stop_grace_period: 15s
  environment:
    NAVSAFE_TRANSPORT: discovery
    NAVSAFE_DISCOVERY_HOST: discovery:11811
    NAVSAFE_DOMAIN_ID: ${NAVSAFE_DOMAIN_ID:-0}
    NAVSAFE_PARTITION: ${NAVSAFE_PARTITION:-planner}

services:
  discovery:
    <<: *navsafe
    command: ["fast-discovery-server", "-i", "0", "-p", "11811"]

  server:
    <<: *navsafe
    depends_on: [discovery]
    command: ["navsafe-server", "--config", "/opt/navsafe/configs/docker/server-planner.pbtxt"]

  planner:
    <<: *navsafe
    depends_on: [discovery, server]
    # Until stopped (--episodes 0): the evaluator decides when the set is
    # done, and --abort-on-container-exit then stops the planner.
    command: ["navsafe-example-planner", "--episodes", "0"]

  evaluator:
    <<: *navsafe
    depends_on: [discovery, server, planner]
    # Benchmark episodes, then the HTML report from their results.
    command:
      - sh
      - -c
      - >-
        navsafe-eval benchmark --set paper --episodes "${NAVSAFE_EPISODES:-50}"
        --label example-planner --bind 0.0.0.0 --port 8080
        --config /opt/navsafe/configs/profiles/table1.pbtxt
        --out-dir /var/lib/navsafe/results &&
        navsafe-eval report --result /var/lib/navsafe/results/result.json
        --out /var/lib/navsafe/results/report.html
    ports:
      - "${NAVSAFE_EVAL_BIND:-127.0.0.1}:${NAVSAFE_EVAL_PORT:-8082}:8080"
    volumes:
      - results:/var/lib/navsafe/results

volumes:
  results:
