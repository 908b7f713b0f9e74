#!/usr/bin/env bash
# CI's sanitizer job (.ci/run runs it after scripts/test.sh): the test suite
# under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/), the
# DDS service's tests (server, client, evaluator) under ThreadSanitizer
# (build-tsan/), then the bounded fuzz run (scripts/fuzz.sh). Any report
# fails the job: UBSan does not recover, ASan/LSan and TSan exit non-zero.
#
#   NAVSAFE_SANITIZE_JOBS=asan,tsan,fuzz   which parts (default: all three);
#                                          "asan-dds" instead of "asan": the
#                                          ASan part for the DDS service's
#                                          hostile-domain and wire-decode
#                                          tests and the file parsers' tests
#                                          only (a smaller build; CI)
#   NAVSAFE_ASAN_TESTS=REGEX               ctest -R for the ASan part
#                                          (default: the whole suite)
#   NAVSAFE_ASAN_TARGETS="t1 t2"           build only these targets (and
#                                          what they need) for the ASan part;
#                                          pair with NAVSAFE_ASAN_TESTS
#   NAVSAFE_TSAN_TESTS=REGEX               ctest -R for the TSan part
#   NAVSAFE_TSAN_TARGETS="t1 t2"           the same for the TSan part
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
# Benchmarks are not tests; their build would only cost time. The Python
# module is left out too: loaded into the (uninstrumented) interpreter it
# would need the sanitizer runtime preloaded, and LSan would then report
# CPython's own arena allocations; its C++ side is the library the C++
# tests already cover.
COMMON=(-DNAVSAFE_BUILD_BENCH=OFF -DNAVSAFE_BUILD_PYTHON=OFF "${CCACHE[@]}")
if [[ ",$JOBS," == *,asan-dds,* ]]; then
  JOBS="$JOBS,asan"
  : "${NAVSAFE_ASAN_TARGETS:=hardening_test wire_decode_test record_test config_test}"
  : "${NAVSAFE_ASAN_TESTS:=^(HardeningTest|WireDecodeTest|RecordV2Test|FileIoTest|ConfigTest|ConfigOverlayTest|Cases/BadConfigTest)\.}"
fi
T_START=$(date +%s)
took() { echo "[sanitize] $1: $(( $(date +%s) - $2 )) s"; }

if [[ ",$JOBS," == *,asan,* ]]; then
  echo "[sanitize] ASan + UBSan build (build-asan/)"
  t=$(date +%s)
  NAVSAFE_BUILD_DIR=build-asan NAVSAFE_BUILD_TARGETS="${NAVSAFE_ASAN_TARGETS:-}" \
    bash scripts/build.sh -DNAVSAFE_SANITIZE=ON "${COMMON[@]}"
  took "ASan build" "$t"
  t=$(date +%s)
  (
    cd build-asan
    # new_delete_type_mismatch=0: a bug of Fast DDS 2.9.1 itself, not ours.
    # Every DataReader it deletes (at any participant's shutdown) frees its
    # StatisticsReaderImpl (64 bytes, allocated in the library's
    # statistics build) through RTPSReader's destructor as a 56-byte type;
    # ASan reports new-delete-type-mismatch inside libfastrtps.so.2.9 and
    # aborts every DDS process. ASan's suppression files cannot name this
    # check, so it is turned off; every other ASan check stays on.
    export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=23:strict_string_checks=1:new_delete_type_mismatch=0"
    export LSAN_OPTIONS="suppressions=$SUPP/lsan.supp:print_suppressions=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$SUPP/ubsan.supp"
    ctest --output-on-failure --timeout 600 -j2 ${NAVSAFE_ASAN_TESTS:+-R "$NAVSAFE_ASAN_TESTS"}
  )
  took "ASan tests" "$t"
fi

if [[ ",$JOBS," == *,tsan,* ]]; then
  echo "[sanitize] TSan build of the DDS service (build-tsan/)"
  t=$(date +%s)
  NAVSAFE_BUILD_DIR=build-tsan NAVSAFE_BUILD_TARGETS="${NAVSAFE_TSAN_TARGETS:-}" \
    bash scripts/build.sh -DNAVSAFE_TSAN=ON -DNAVSAFE_BUILD_AGENT=OFF "${COMMON[@]}"
  took "TSan build" "$t"
  t=$(date +%s)
  (
    cd build-tsan
    export TSAN_OPTIONS="halt_on_error=1:exitcode=66:suppressions=$SUPP/tsan.supp"
    ctest --output-on-failure --timeout 600 -j2 \
      -R "${NAVSAFE_TSAN_TESTS:-HardeningTest|RobustnessTest|LockstepTest|RealtimeTest|EnvHostTest|ServerConfigTest|ShmChannelTest|DdsEval|Monitor|Evaluator}"
  )
  took "TSan tests" "$t"
fi

if [[ ",$JOBS," == *,fuzz,* ]]; then
  t=$(date +%s)
  bash scripts/fuzz.sh
  took "fuzz" "$t"
fi
took "all ($JOBS)" "$T_START"
echo "[sanitize] no sanitizer reports"
