# Distributed training in containers: N navsafe-servers (training seed
# stream, lockstep), one learner (navsafe-agent learn: PPO updates, publishes
# weights and normaliser statistics) and M rollout workers (navsafe-agent
# act: inference with the latest weights, rollout fragments tagged with the
# policy version), a Fast DDS Discovery Server, checkpoints on the named
# volume `checkpoints`, and a live evaluator (metrics for
# docker/compose.monitoring.yml, live page on a host port).
#
#   docker-compose -f docker/compose.train.yml up --build --scale server=2 --scale worker=2
#
# Keep servers × num_envs of docker/configs/server-train.pbtxt (16) equal to
# ppo.num_envs of the learner's config (32 = 2 × 16 in
# docker/configs/agent-dz-table1.pbtxt). The learner resumes from
# latest.ckpt on the volume when there is one, so `up` after `down` (or after
# a crash) continues the run; `docker-compose -f docker/compose.train.yml down -v`
# deletes the checkpoints. Copy them out with
#   docker cp "$(docker-compose -f docker/compose.train.yml ps -q learner)":/var/lib/navsafe/checkpoints ./out/train
# Variables: NAVSAFE_VARIANT (dz), NAVSAFE_AGENT_CONFIG, NAVSAFE_ENV_CONFIG,
# NAVSAFE_DOMAIN_ID (0), NAVSAFE_PARTITION (train), NAVSAFE_EVAL_PORT (8081).
version: "2.4"

x-navsafe: &navsafe
  image: ${NAVSAFE_IMAGE:-navsafe:0.1.0}
  build:
    context: ..
    dockerfile: docker/Dockerfile
  init: true
  stop_grace_period: 30s
  environment:
    NAVSAFE_TRANSPORT: discovery
    NAVSAFE_DISCOVERY_HOST: discovery:11811
    NAVSAFE_DOMAIN_ID: ${NAVSAFE_DOMAIN_ID:-0}
    NAVSAFE_PARTITION: ${NAVSAFE_PARTITION:-train}

services:
  discovery:
    <<: *navsafe
    command: ["fast-discovery-server", "-i", "0", "-p", "11811"]

  # Two replicas unless --scale server=N; each derives its own server id.
  server:
    <<: *navsafe
    scale: 2
    depends_on: [discovery]
    # The learner's env: the table1 profile with dz's rewards and observation
    # (what `navsafe-agent env-config --env table1.pbtxt --variant dz` writes;
    # the shipped dz policy's env is exactly that). A learner refuses servers
    # whose reward variant or zone model differ from its own.
    command: ["navsafe-server", "--config", "/opt/navsafe/configs/docker/server-train.pbtxt",
              "--env-config", "/opt/navsafe/policies/table1/dz.env_config.pbtxt"]

  learner:
    <<: *navsafe
    depends_on: [discovery]
    volumes:
      - checkpoints:/var/lib/navsafe/checkpoints
    # Resumes from the volume's latest.ckpt when it exists.
    command:
      - sh
      - -c
      - >-
        set --;
        if [ -f /var/lib/navsafe/checkpoints/latest.ckpt ]; then
        set -- --resume /var/lib/navsafe/checkpoints/latest.ckpt; fi;
        exec navsafe-agent learn
        --env "${NAVSAFE_ENV_CONFIG:-/opt/navsafe/configs/profiles/table1.pbtxt}"
        --variant "${NAVSAFE_VARIANT:-dz}"
        --agent "${NAVSAFE_AGENT_CONFIG:-/opt/navsafe/configs/docker/agent-dz-table1.pbtxt}"
        --out /var/lib/navsafe/checkpoints
        "$$@"

  # Two replicas unless --scale worker=M; each drives the envs the learner
  # assigns it (a share of every server's envs). The learner listens on
  # 127.0.0.1 only (never on a container network), so workers share the
  # learner's network namespace: loopback reaches it, and DDS reaches the
  # servers through the learner's interface.
  worker:
    <<: *navsafe
    scale: 2
    network_mode: "service:learner"
    depends_on: [discovery, learner]
    command: ["navsafe-agent", "act", "--backend", "dds"]

  evaluator:
    <<: *navsafe
    depends_on: [discovery]
    # --config: the servers' env, for the live page's walls and zones.
    command: ["navsafe-eval", "live", "--bind", "0.0.0.0", "--port", "8080",
              "--config", "/opt/navsafe/policies/table1/dz.env_config.pbtxt"]
    ports:
      - "${NAVSAFE_EVAL_BIND:-127.0.0.1}:${NAVSAFE_EVAL_PORT:-8081}:8080"

volumes:
  checkpoints:
