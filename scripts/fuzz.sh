#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang (build-fuzz/; ASan +
# UBSan + coverage) and runs each over its corpus for a bounded time. Any
# crash, sanitizer report, leak or timeout fails (libFuzzer exits non-zero
# and leaves the input as build-fuzz/artifacts/<target>-crash-*).
#
#   NAVSAFE_FUZZ_SECONDS=20     per target (CI); a long run: 600 or more
#   NAVSAFE_FUZZ_TARGETS="a b"  which targets (default: all built)
#
# New interesting inputs go to build-fuzz/corpus/<target>/ (the checked-in
# corpus in tests/fuzz/corpus/ is only read); copy the good ones back by hand.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER="${NAVSAFE_FUZZ_SECONDS:-20}"
CCACHE=()
if command -v ccache >/dev/null; then
  CCACHE=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
ALL="env_config_fuzz scenario_fuzz map_fuzz record_fuzz json_fuzz checkpoint_fuzz samples_fuzz"
TARGETS="${NAVSAFE_FUZZ_TARGETS:-$ALL}"
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DNAVSAFE_FUZZ=ON \
  -DNAVSAFE_BUILD_TESTS=OFF -DNAVSAFE_BUILD_BENCH=OFF "${CCACHE[@]}" >/dev/null
# shellcheck disable=SC2086
cmake --build build-fuzz -j"$(nproc)" --target $TARGETS
mkdir -p build-fuzz/artifacts
export ASAN_OPTIONS="detect_leaks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
for t in $TARGETS; do
  mkdir -p "build-fuzz/corpus/$t"
  echo "[fuzz] $t: ${SECONDS_PER} s"
  # -rss_limit_mb: a parser that allocates more than this on some input is
  # a finding (an unbounded allocation), not an environment problem.
  "build-fuzz/tests/fuzz/$t" -max_total_time="$SECONDS_PER" -timeout=10 -rss_limit_mb=2048 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="build-fuzz/artifacts/$t-" \
    "build-fuzz/corpus/$t" "tests/fuzz/corpus/$t" 2>&1 | tail -n 12
  # pipefail: the fuzzer's exit status decides.
done
echo "[fuzz] no crash, leak or timeout"
