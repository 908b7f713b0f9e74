#!/usr/bin/env bash
# ctest driver of the MCAP recording tests: a navsafe program records
# episodes to MCAP, then the official reader (@mcap/core, installed by
# scripts/setup.sh with `npm ci` in this folder) reads them back
# (check_recording.js). Bounded by `timeout`; works in a scratch folder it
# removes.
#   run_check.sh sim|sim-format|bench-policy|example-cpp|full-disk|full-disk-bench|killed
#                SOURCE_DIR PROGRAM
set -euo pipefail
mode="$1" src="$2" prog="$3"
here="$(cd "$(dirname "$0")" && pwd)"
if [ ! -f "$here/node_modules/@mcap/core/package.json" ]; then
  echo "FAIL: @mcap/core is not installed in $here: run scripts/setup.sh (npm ci there)" >&2
  exit 1
fi
tmp="$(mktemp -d /tmp/navsafe_mcap_reader.XXXXXX)"
trap 'rm -rf "$tmp"' EXIT
check() { timeout 120 node "$here/check_recording.js" "$@"; }
case "$mode" in
  sim)  # by the file name
    timeout 120 "$prog" --config "$src/configs/profiles/paper.pbtxt" --episodes 2 \
      --record "$tmp/sim.mcap" > /dev/null
    [ ! -e "$tmp/sim.mcap.partial" ] || { echo "FAIL: a .partial file is left" >&2; exit 1; }
    check "$tmp/sim.mcap" --episodes 2 --beams 360
    ;;
  sim-format)  # --record-format mcap on any name; the benchmark set's people
    timeout 120 "$prog" --config "$src/configs/profiles/table1.pbtxt" --benchmark --episodes 3 \
      --record "$tmp/episodes.rec" --record-format mcap > /dev/null
    check "$tmp/episodes.rec" --episodes 3 --beams 360
    ;;
  bench-policy)  # the evaluator's in-process benchmark with a shipped policy
    timeout 120 "$prog" --checkpoint "$src/policies/table1/dz.ckpt" --episodes 2 \
      --records "$tmp/dz.mcap" > /dev/null 2> "$tmp/err.log" || { cat "$tmp/err.log" >&2; exit 1; }
    check "$tmp/dz.mcap" --episodes 2 --beams 360
    ;;
  example-cpp)  # examples/cpp/use_it_from.cpp as docs/use-it-from.md runs it
    (cd "$src" && timeout 120 "$prog" policies/table1/dz.ckpt "$tmp/dz_episode.mcap") \
      > "$tmp/out.log"
    grep -q "recorded to $tmp/dz_episode.mcap" "$tmp/out.log" || { cat "$tmp/out.log" >&2; exit 1; }
    check "$tmp/dz_episode.mcap" --episodes 1 --beams 360
    ;;
  killed)  # SIGKILL mid-run: no file at the name, the .partial keeps the finished episodes
    # The program itself in the background (not under timeout, whose kill
    # would orphan it); the loop below bounds it.
    "$prog" --config "$src/configs/profiles/paper.pbtxt" --episodes 100000 \
      --record "$tmp/long.mcap" > /dev/null 2>&1 &
    pid=$!
    trap 'kill -9 "$pid" 2> /dev/null || true; rm -rf "$tmp"' EXIT
    # Until two episodes are flushed (~3 MB each), bounded.
    for _ in $(seq 600); do
      size=$(stat -c %s "$tmp/long.mcap.partial" 2>/dev/null || echo 0)
      [ "$size" -lt 7000000 ] || break
      sleep 0.1
    done
    kill -9 "$pid"
    wait "$pid" 2> /dev/null || true
    [ ! -e "$tmp/long.mcap" ] || { echo "FAIL: a killed run left $tmp/long.mcap" >&2; exit 1; }
    check "$tmp/long.mcap.partial" --partial
    ;;
  full-disk|full-disk-bench)  # a write error: non-zero exit naming the file
    set +e
    if [ "$mode" = full-disk ]; then
      timeout 120 "$prog" --config "$src/configs/profiles/paper.pbtxt" --episodes 2 \
        --record /dev/full --record-format mcap > /dev/null 2> "$tmp/err.log"
    else
      timeout 120 "$prog" --checkpoint "$src/policies/table1/dz.ckpt" --episodes 2 \
        --records /dev/full --record-format mcap > /dev/null 2> "$tmp/err.log"
    fi
    rc=$?
    set -e
    err="$(cat "$tmp/err.log")"
    [ "$rc" -ne 0 ] || { echo "FAIL: exit 0 on a full disk" >&2; exit 1; }
    grep -q "/dev/full" <<< "$err" || { echo "FAIL: the error does not name the file: $err" >&2; exit 1; }
    grep -q "MCAP write failed" <<< "$err" || { echo "FAIL: not a write error: $err" >&2; exit 1; }
    echo "ok: exit $rc: $err"
    ;;
  *) echo "unknown mode $mode" >&2; exit 2 ;;
esac
