#!/usr/bin/env bash
# CI's sanitizer job (.ci/run runs it after scripts/test.sh): the test suite
# under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/), the
# DDS service's tests (server, client, evaluator) under ThreadSanitizer
# (build-tsan/), then the bounded fuzz run (scripts/fuzz.sh). Any report
# fails the job: UBSan does not recover, ASan/LSan and TSan exit non-zero.
#
#   NAVSAFE_SANITIZE_JOBS=asan,tsan,fuzz   which parts (default: all three)
#   NAVSAFE_ASAN_TESTS=REGEX               ctest -R for the ASan part
#                                          (default: the whole suite)
#   NAVSAFE_TSAN_TESTS=REGEX               ctest -R for the TSan part
#
# Reports go to the test's output (ctest --output-on-failure).
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS="${NAVSAFE_SANITIZE_JOBS:-asan,tsan,fuzz}"
SUPP="$PWD/tests/sanitize"
CCACHE=()
if command -v ccache >/dev/null; then
  CCACHE=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
# Benchmarks and the Python module are not tests; their builds would only
# cost time.
COMMON=(-DNAVSAFE_BUILD_BENCH=OFF "${CCACHE[@]}")

if [[ ",$JOBS," == *,asan,* ]]; then
  echo "[sanitize] ASan + UBSan build (build-asan/)"
  NAVSAFE_BUILD_DIR=build-asan bash scripts/build.sh -DNAVSAFE_SANITIZE=ON "${COMMON[@]}"
  (
    cd build-asan
    export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=23:strict_string_checks=1"
    export LSAN_OPTIONS="suppressions=$SUPP/lsan.supp:print_suppressions=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$SUPP/ubsan.supp"
    ctest --output-on-failure --timeout 600 -j2 ${NAVSAFE_ASAN_TESTS:+-R "$NAVSAFE_ASAN_TESTS"}
  )
fi

if [[ ",$JOBS," == *,tsan,* ]]; then
  echo "[sanitize] TSan build of the DDS service (build-tsan/)"
  NAVSAFE_BUILD_DIR=build-tsan bash scripts/build.sh -DNAVSAFE_TSAN=ON -DNAVSAFE_BUILD_AGENT=OFF \
    "${COMMON[@]}"
  (
    cd build-tsan
    export TSAN_OPTIONS="halt_on_error=1:exitcode=66:suppressions=$SUPP/tsan.supp"
    ctest --output-on-failure --timeout 600 -j2 \
      -R "${NAVSAFE_TSAN_TESTS:-HardeningTest|RobustnessTest|LockstepTest|RealtimeTest|EnvHostTest|ServerConfigTest|ShmChannelTest|DdsEval|Monitor|Evaluator}"
  )
fi

if [[ ",$JOBS," == *,fuzz,* ]]; then
  bash scripts/fuzz.sh
fi
echo "[sanitize] no sanitizer reports"
