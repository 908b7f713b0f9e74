#!/usr/bin/env bash
# The cost of a live evaluator on training (issue: "a live evaluator costs
# <= 5 % of training throughput"): DDS training (one navsafe-server x 64
# envs, dz, table1) with and without `navsafe-eval live` (live page and
# /metrics on, scans subscribed) on the same partition, alternated REPS
# times; prints env steps/s of each run and the ratio of the means.
#
#   bash scripts/bench_live_eval.sh [STEPS] [REPS]     (defaults 400000, 2)
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS="${1:-400000}"
REPS="${2:-2}"
B=build
TMP="$(mktemp -d /tmp/navsafe_live_cost_XXXXXX)"
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$TMP"
}
trap cleanup EXIT
export NAVSAFE_DOMAIN_ID=$((20 + $$ % 150))
export NAVSAFE_TRANSPORT=shm_udp
"$B/agent/navsafe-agent" env-config --env configs/profiles/table1.pbtxt --variant dz \
  --out "$TMP/env.pbtxt" > /dev/null
ROWS="$TMP/rows"
: > "$ROWS"
for rep in $(seq 1 "$REPS"); do
  for mode in none live; do
    export NAVSAFE_PARTITION="livecost-$$-$rep-$mode"
    "$B/server/navsafe-server" --config configs/server/lockstep.pbtxt --env-config "$TMP/env.pbtxt" \
      --num-envs 64 > "$TMP/server-$rep-$mode.log" 2>&1 &
    srv=$!
    PIDS+=("$srv")
    ev=""
    if [ "$mode" = live ]; then
      "$B/evaluator/navsafe-eval" live --variant dz --config configs/profiles/table1.pbtxt ${EVAL_FLAGS:-} \
        --out-dir "$TMP/eval-$rep" > "$TMP/eval-$rep.log" 2>&1 &
      ev=$!
      PIDS+=("$ev")
    fi
    "$B/agent/navsafe-agent" train --env configs/profiles/table1.pbtxt --variant dz \
      --agent configs/agent/dz.pbtxt --out "$TMP/run-$rep-$mode" --total-steps "$STEPS" \
      --seed 11 --quiet --backend dds --servers 1 > "$TMP/train-$rep-$mode.log" 2>&1
    # Steady state: env steps / elapsed over the updates after the first.
    sps=$(awk -F'[:,]' '
      { for (i = 1; i < NF; i++) { if ($i ~ /"env_steps"/) s = $(i+1); if ($i ~ /"elapsed_s"/) e = $(i+1) } }
      NR == 1 { s0 = s; e0 = e } END { printf "%.0f", (s - s0) / (e - e0) }' \
      "$TMP/run-$rep-$mode/train_log.jsonl")
    # The server first: the evaluator sees it stop and closes its episodes.
    kill "$srv" 2>/dev/null || true
    wait "$srv" 2>/dev/null || true
    kept="-"
    if [ -n "$ev" ]; then
      sleep 2
      kill "$ev" 2>/dev/null || true
      wait "$ev" 2>/dev/null || true
      # Did it keep up? Episodes it measured completely / all it saw.
      kept=$(python3 -c 'import json,sys; a=json.load(open(sys.argv[1])); print("%d/%d" % (a["complete"], a["episodes"]))' \
        "$TMP/eval-$rep/result.json" 2>/dev/null || echo "?")
    fi
    echo "$rep $mode $sps $kept" >> "$ROWS"
  done
done
echo "| rep | beside DDS training | env steps/s | episodes measured completely |"
echo "|---|---|---|---|"
awk '{ printf "| %d | %s | %d | %s |\n", $1, ($2 == "live" ? "live evaluator" : "nothing"), $3, $4 }' "$ROWS"
awk '{ s[$2] += $3; n[$2]++ }
  END { printf "\nmean: %.0f steps/s alone, %.0f with the live evaluator: %.1f %% cost (target <= 5 %%)\n",
        s["none"] / n["none"], s["live"] / n["live"], 100 * (1 - (s["live"] / n["live"]) / (s["none"] / n["none"])) }' "$ROWS"
