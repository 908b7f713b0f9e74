# The demo in containers: a navsafe-server (configs/server/evaluation.pbtxt:
# table1 profile, lockstep, envs waiting for the evaluator's resets), the
# shipped `dz` policy driving its robots (navsafe-agent run), and the
# evaluator running the benchmark episodes, with its live page on a host
# port; at the end it prints the Table I comparison and writes the report.
#
#   docker-compose -f docker/compose.demo.yml up --build --abort-on-container-exit --exit-code-from evaluator
#
# Live page: http://127.0.0.1:8080/ (NAVSAFE_EVAL_PORT, NAVSAFE_EVAL_BIND).
# Results (episodes.csv, result.json, table.md, report.html) are on the
# volume `results`:
#   docker cp "$(docker-compose -f docker/compose.demo.yml ps -q evaluator)":/var/lib/navsafe/results ./out/demo
# Variables: NAVSAFE_EPISODES (50), NAVSAFE_POLICY (the shipped dz policy),
# NAVSAFE_DOMAIN_ID (0), NAVSAFE_PARTITION (demo), NAVSAFE_IMAGE.
# All DDS traffic between the containers is UDP through the Fast DDS
# Discovery Server `discovery` (docs/deployment.md).
version: "2.4"

x-navsafe: &navsafe
  image: ${NAVSAFE_IMAGE:-navsafe:0.1.0}
  build:
    context: ..
    dockerfile: docker/Dockerfile
  init: true
  stop_grace_period: 15s
  environment: &dds
    NAVSAFE_TRANSPORT: discovery
    NAVSAFE_DISCOVERY_HOST: discovery:11811
    NAVSAFE_DOMAIN_ID: ${NAVSAFE_DOMAIN_ID:-0}
    NAVSAFE_PARTITION: ${NAVSAFE_PARTITION:-demo}

services:
  discovery:
    <<: *navsafe
    command: ["fast-discovery-server", "-i", "0", "-p", "11811"]

  server:
    <<: *navsafe
    depends_on: [discovery]
    # The env the dz policy was trained on (its dynamic zone radii in the
    # observation); navsafe-agent run refuses a server that observes otherwise.
    command: ["navsafe-server", "--config", "/opt/navsafe/configs/server/evaluation.pbtxt",
              "--env-config", "/opt/navsafe/policies/table1/dz.env_config.pbtxt"]

  agent:
    <<: *navsafe
    depends_on: [discovery, server]
    command:
      - navsafe-agent
      - run
      - --backend
      - dds
      - --checkpoint
      - ${NAVSAFE_POLICY:-/opt/navsafe/policies/table1/dz.ckpt}
      - --deterministic

  evaluator:
    <<: *navsafe
    depends_on: [discovery, server, agent]
    # Benchmark episodes, then the HTML report from their results.
    command:
      - sh
      - -c
      - >-
        navsafe-eval benchmark --set paper --episodes "${NAVSAFE_EPISODES:-50}"
        --label dz --bind 0.0.0.0 --port 8080
        --config /opt/navsafe/policies/table1/dz.env_config.pbtxt
        --out-dir /var/lib/navsafe/results &&
        navsafe-eval report --result /var/lib/navsafe/results/result.json
        --out /var/lib/navsafe/results/report.html
    ports:
      - "${NAVSAFE_EVAL_BIND:-127.0.0.1}:${NAVSAFE_EVAL_PORT:-8080}:8080"
    volumes:
      - results:/var/lib/navsafe/results

volumes:
  results:
