#!/usr/bin/env bash
# Installs every build and runtime dependency of navsafe from Debian 12's
# archive. Non-interactive, idempotent, --no-install-recommends, starts no
# system service. Run as root (or with sudo available).
set -euo pipefail

PKGS=(
  build-essential cmake ninja-build pkg-config git
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libeigen3-dev libbox2d-dev
  libprotobuf-dev protobuf-compiler
  libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcpp-httplib-dev
  libcli11-dev nlohmann-json3-dev libyaml-cpp-dev
  clang-format
  zlib1g-dev
  pybind11-dev python3-dev python3-numpy python3-pytest
  cyclonedds-dev cyclonedds-tools
  clang libclang-rt-14-dev
)
# Optional extras for the evaluator's tests (real Prometheus scrape, headless
# report rendering, compose validation) and the PyTorch PPO example
# (examples/python/; OpenBLAS, as torch is 10x slower on the reference BLAS).
# Skipped with NAVSAFE_SETUP_MINIMAL=1.
EXTRA_PKGS=(prometheus chromium docker-compose python3-torch libopenblas0-serial)

# node and npm run the MCAP recording tests (tests/tools/mcap_reader): Debian's
# nodejs and npm, unless a node with npm is already there (NodeSource's
# nodejs bundles npm and conflicts with Debian's npm package).
if ! command -v npm >/dev/null 2>&1; then PKGS+=(nodejs npm); fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

want=("${PKGS[@]}")
if [ "${NAVSAFE_SETUP_MINIMAL:-0}" != "1" ]; then want+=("${EXTRA_PKGS[@]}"); fi

missing=()
for p in "${want[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  # Never start services from maintainer scripts (prometheus ships one).
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' | $SUDO tee /usr/sbin/policy-rc.d >/dev/null
    $SUDO chmod +x /usr/sbin/policy-rc.d
    trap '$SUDO rm -f /usr/sbin/policy-rc.d' EXIT
  fi
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "[setup] all packages present"
fi

# The official MCAP reader for the recording tests: @mcap/core from npm,
# pinned by tests/tools/mcap_reader/package-lock.json (`npm ci`; skipped
# when that lockfile is what is installed).
MCAP_READER="$(cd "$(dirname "$0")/.." && pwd)/tests/tools/mcap_reader"
if [ -f "$MCAP_READER/package-lock.json" ]; then
  if cmp -s "$MCAP_READER/package-lock.json" "$MCAP_READER/node_modules/.navsafe-installed-lock"; then
    echo "[setup] @mcap/core present"
  else
    echo "[setup] npm ci in tests/tools/mcap_reader"
    # Not fatal: without it only the MCAP reader tests fail, saying why.
    if (cd "$MCAP_READER" && npm ci --no-audit --no-fund --loglevel=error); then
      cp "$MCAP_READER/package-lock.json" "$MCAP_READER/node_modules/.navsafe-installed-lock"
    else
      echo "[setup] WARNING: npm ci failed: the mcap_reader_* tests will fail" >&2
    fi
  fi
fi
