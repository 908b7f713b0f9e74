#!/usr/bin/env bash
# Configures and builds navsafe into build/ (Release, Ninja). Extra CMake
# arguments are passed through, e.g. scripts/build.sh -DNAVSAFE_SANITIZE=ON.
# NAVSAFE_BUILD_TARGETS="a b" builds only those targets (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${NAVSAFE_BUILD_DIR:-build}"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
# shellcheck disable=SC2086
cmake --build "$BUILD_DIR" -j"$(nproc)" ${NAVSAFE_BUILD_TARGETS:+--target $NAVSAFE_BUILD_TARGETS}
