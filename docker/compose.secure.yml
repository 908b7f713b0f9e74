# The demo of docker/compose.demo.yml with DDS Security on (docs/security.md):
# a one-shot `security-init` service writes the CA, one identity per role
# and the signed governance and permissions documents into the named volume
# `security` (`navsafe security init --reuse-ca`: a new CA the first time,
# later runs keep it and rotate the identities), and every navsafe process
# joins with NAVSAFE_SECURITY=/var/lib/navsafe/security: the server as
# `server`, the agent as `learner`, the evaluator as `evaluator`.
#
#   docker-compose -f docker/compose.secure.yml up --build --abort-on-container-exit --exit-code-from evaluator
#
# Discovery is simple discovery over UDP on the project's network
# (NAVSAFE_TRANSPORT=udp): Fast DDS's Discovery Server would need an
# identity and permissions of its own. The volume holds every role's key
# and the CA's key: fine for one host; for a deployment give each container
# only its role's directory and keep ca/key.pem offline. Live page:
# http://127.0.0.1:8083/ (NAVSAFE_EVAL_PORT). Results on the volume
# `results`:
#   docker cp "$(docker-compose -f docker/compose.secure.yml ps -q evaluator)":/var/lib/navsafe/results ./out/secure
# Variables: NAVSAFE_EPISODES (50), NAVSAFE_POLICY (the shipped dz policy),
# NAVSAFE_DOMAIN_ID (0), NAVSAFE_PARTITION (secure), NAVSAFE_IMAGE.
version: "2.4"

x-navsafe: &navsafe
  image: ${NAVSAFE_IMAGE:-navsafe:0.1.0}
  build:
    context: ..
    dockerfile: docker/Dockerfile
  init: true
  stop_grace_period: 15s
  environment: &dds
    NAVSAFE_TRANSPORT: udp
    NAVSAFE_DOMAIN_ID: ${NAVSAFE_DOMAIN_ID:-0}
    NAVSAFE_PARTITION: ${NAVSAFE_PARTITION:-secure}
    NAVSAFE_SECURITY: /var/lib/navsafe/security
  volumes:
    - security:/var/lib/navsafe/security

services:
  security-init:
    <<: *navsafe
    # Exits 0 once the directory is written; the others start after it.
    command:
      - sh
      - -c
      - >-
        if [ -f /var/lib/navsafe/security/ca/cert.pem ];
        then exec navsafe security init /var/lib/navsafe/security --reuse-ca;
        else exec navsafe security init /var/lib/navsafe/security; fi

  server:
    <<: *navsafe
    depends_on:
      security-init:
        condition: service_completed_successfully
    command: ["navsafe-server", "--config", "/opt/navsafe/configs/server/evaluation.pbtxt",
              "--env-config", "/opt/navsafe/policies/table1/dz.env_config.pbtxt"]

  agent:
    <<: *navsafe
    depends_on:
      security-init:
        condition: service_completed_successfully
      server:
        condition: service_started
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
    depends_on:
      security-init:
        condition: service_completed_successfully
      agent:
        condition: service_started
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
      - "${NAVSAFE_EVAL_BIND:-127.0.0.1}:${NAVSAFE_EVAL_PORT:-8083}:8080"
    volumes:
      - security:/var/lib/navsafe/security
      - results:/var/lib/navsafe/results

volumes:
  security:
  results:
