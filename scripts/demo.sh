#!/usr/bin/env bash
# One command on a fresh Debian 12 machine: installs dependencies, builds,
# and runs the demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
if [ -x build/navsafe ] || [ -x build/tools/navsafe ]; then
  exec "$(ls build/navsafe build/tools/navsafe 2>/dev/null | head -1)" demo "$@"
fi
# Until the DDS demo is built: a headless run of the paper's six scenarios and
# 50 benchmark episodes with the straight-to-goal planner.
build/common/navsafe-sim --config configs/profiles/table1.pbtxt \
  --scenario configs/scenarios/side_3.json --scenario configs/scenarios/side_6.json \
  --scenario configs/scenarios/side_9.json --scenario configs/scenarios/front_3.json \
  --scenario configs/scenarios/front_6.json --scenario configs/scenarios/front_9.json
build/common/navsafe-sim --config configs/profiles/table1.pbtxt --benchmark --eval --episodes 50
