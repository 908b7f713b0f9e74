#!/usr/bin/env bash
# Configures and builds navsafe into build/ (Release, Ninja). Extra CMake
# arguments are passed through, e.g. scripts/build.sh -DNAVSAFE_SANITIZE=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${NAVSAFE_BUILD_DIR:-build}"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)"
