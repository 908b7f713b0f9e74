# navsafe image: build on Debian 12 with the project's own scripts, run on
# debian:12-slim with only the runtime libraries, the binaries, the configs
# (profiles, scenarios, maps, QoS profiles, server/agent configs) and the
# shipped policies. Runs as the unprivileged user `navsafe` (uid 10001).
#
#   docker build -f docker/Dockerfile -t navsafe:latest .
#
# The build context is the repository root (.dockerignore keeps build trees
# and VCS data out). Build arguments:
#   NAVSAFE_ARCH  -march level of every target (default x86-64-v3, as the
#                 project's CMake: the determinism golden values hold only
#                 at the level they were recorded at; the image then needs
#                 an AVX2 host)
#
# DDS in containers: the image points NAVSAFE_QOS_FILE at
# configs/qos/navsafe_qos_containers.xml, equal to configs/qos/navsafe_qos.xml
# except that the Discovery Server client profile uses UDPv4 only (no shared
# memory across containers). The compose files select it with
# NAVSAFE_TRANSPORT=discovery and NAVSAFE_DISCOVERY_SERVER=<ip>:<port>; see
# docs/deployment.md.

FROM debian:12 AS build
ARG NAVSAFE_ARCH=x86-64-v3
WORKDIR /src
# Dependencies first (a layer that survives source edits): the same script
# CI runs, without the test-only extras (prometheus, chromium, compose).
COPY scripts/setup.sh scripts/setup.sh
RUN NAVSAFE_SETUP_MINIMAL=1 bash scripts/setup.sh \
 && rm -rf /var/lib/apt/lists/*
COPY . .
RUN NAVSAFE_BUILD_DIR=build bash scripts/build.sh \
      -DNAVSAFE_BUILD_TESTS=OFF -DNAVSAFE_BUILD_BENCH=OFF -DNAVSAFE_ARCH="${NAVSAFE_ARCH}" \
 && bash docker/stage.sh build /opt/navsafe

FROM debian:12-slim AS runtime
# Runtime libraries only (their own dependencies come along: tinyxml2,
# foonathan-memory, OpenSSL for Fast DDS; zlib, brotli for cpp-httplib, which
# Debian ships compiled); yaml-cpp reads map files (CLI11 and nlohmann-json
# are header-only); fastdds-tools brings fast-discovery-server.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libfastrtps2.9 libfastcdr1 libbox2d2 libprotobuf32 libspdlog1.10 libfmt9 \
      libcpp-httplib0.11 libyaml-cpp0.7 fastdds-tools \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /opt/navsafe /opt/navsafe
# Every binary's shared libraries resolve in this stage (a missing runtime
# package fails the build here, not at `docker run`).
RUN set -e; for b in /opt/navsafe/bin/*; do \
      if ldd "$b" 2>/dev/null | grep -q "not found"; then ldd "$b"; exit 1; fi; \
    done
# Unprivileged user; its home holds the named volumes' mount points so that
# fresh volumes are created owned by it.
RUN useradd --system --uid 10001 --user-group --create-home --home-dir /var/lib/navsafe \
      --shell /usr/sbin/nologin navsafe \
 && install -d -o navsafe -g navsafe /var/lib/navsafe/checkpoints /var/lib/navsafe/results \
      /var/lib/navsafe/logs /var/lib/navsafe/security
ENV PATH=/opt/navsafe/bin:$PATH \
    NAVSAFE_HOME=/opt/navsafe \
    NAVSAFE_QOS_FILE=/opt/navsafe/configs/qos/navsafe_qos_containers.xml
USER navsafe
WORKDIR /var/lib/navsafe
# The evaluator's live page and metrics (when started with --http 0.0.0.0:8080).
EXPOSE 8080
# Resolves NAVSAFE_DISCOVERY_HOST (a service name) into
# NAVSAFE_DISCOVERY_SERVER, then runs the command.
ENTRYPOINT ["/opt/navsafe/bin/navsafe-entrypoint"]
CMD ["navsafe-server", "--help"]
