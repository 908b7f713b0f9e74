#!/usr/bin/env bash
# Stages what the runtime image carries into one prefix (the Dockerfile's
# build stage runs it; it also works on a host build for a tarball):
#   bash docker/stage.sh BUILD_DIR PREFIX
#   PREFIX/bin/       navsafe-server, navsafe-agent, navsafe-eval (required),
#                     navsafe-sim, navsafe-ros2-bridge (beside navsafe-server,
#                     where the server finds it), the example planner (also linked as
#                     navsafe-example-planner), the `navsafe` launcher
#                     when the build has it, navsafe-entrypoint
#                     (docker/entrypoint.sh)
#   PREFIX/configs/   configs/ of the repository (profiles, scenarios, maps,
#                     qos, server, ...), docker/configs/ as configs/docker/,
#                     and qos/navsafe_qos_containers.xml (UDP-only Discovery
#                     Server client, from docker/qos-udp-only.awk)
#   PREFIX/policies/  the shipped trained policies (policies/ of the repo)
# Fails, naming what is missing, when a required binary or file is absent.
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 BUILD_DIR PREFIX" >&2
  exit 2
fi
BUILD="$1"
PREFIX="$2"
REPO="$(cd "$(dirname "$0")/.." && pwd)"

mkdir -p "$PREFIX/bin" "$PREFIX/configs" "$PREFIX/policies"

# --- binaries ----------------------------------------------------------------
REQUIRED_BINS=(server/navsafe-server agent/navsafe-agent evaluator/navsafe-eval)
OPTIONAL_BINS=(common/navsafe-sim server/ros2/navsafe-ros2-bridge navsafe tools/navsafe evaluator/navsafe)
missing=0
for b in "${REQUIRED_BINS[@]}"; do
  if [ -x "$BUILD/$b" ]; then
    install -m 0755 "$BUILD/$b" "$PREFIX/bin/"
  else
    echo "[stage] required binary missing: $BUILD/$b" >&2
    missing=1
  fi
done
for b in "${OPTIONAL_BINS[@]}"; do
  if [ -x "$BUILD/$b" ] && [ -f "$BUILD/$b" ] && [ ! -e "$PREFIX/bin/$(basename "$b")" ]; then
    install -m 0755 "$BUILD/$b" "$PREFIX/bin/"
  fi
done
# The example external planner (issue 3): whatever its exact name, it is the
# one executable named navsafe-*planner* in the build tree.
planner="$(find "$BUILD" -maxdepth 3 -type f -perm -u+x -name 'navsafe-*planner*' | sort | head -1)"
if [ -n "$planner" ]; then
  install -m 0755 "$planner" "$PREFIX/bin/"
  if [ "$(basename "$planner")" != navsafe-example-planner ]; then
    ln -sf "$(basename "$planner")" "$PREFIX/bin/navsafe-example-planner"
  fi
else
  echo "[stage] required binary missing: the example planner (navsafe-*planner*)" >&2
  missing=1
fi
# A launcher that is a script in the source tree (not built).
for s in tools/navsafe scripts/navsafe; do
  if [ -f "$REPO/$s" ] && [ ! -e "$PREFIX/bin/navsafe" ]; then
    install -m 0755 "$REPO/$s" "$PREFIX/bin/navsafe"
  fi
done
[ "$missing" -eq 0 ] || exit 1
install -m 0755 "$REPO/docker/entrypoint.sh" "$PREFIX/bin/navsafe-entrypoint"

# --- configs, QoS, policies --------------------------------------------------
cp -a "$REPO/configs/." "$PREFIX/configs/"
mkdir -p "$PREFIX/configs/docker"
cp -a "$REPO/docker/configs/." "$PREFIX/configs/docker/"
awk -f "$REPO/docker/qos-udp-only.awk" "$REPO/configs/qos/navsafe_qos.xml" \
  > "$PREFIX/configs/qos/navsafe_qos_containers.xml"
if [ -d "$REPO/policies" ]; then
  cp -a "$REPO/policies/." "$PREFIX/policies/"
fi

echo "[stage] $PREFIX:"
(cd "$PREFIX" && find bin configs/docker policies -maxdepth 3 | sort | sed 's/^/  /')
