#!/usr/bin/env bash
# Installs what is missing (idempotent), builds, and runs the whole test
# suite (unit + integration) with ctest. Benchmarks are not run here.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
cd "${NAVSAFE_BUILD_DIR:-build}"
ctest --output-on-failure --timeout 300 -j2 "$@"
