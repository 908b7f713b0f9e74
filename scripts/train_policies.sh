#!/usr/bin/env bash
# Trains the shipped policies from scratch, in process, one after another
# (each run uses both cores), and copies each final checkpoint, its configs
# and its learning curve into policies/<profile>/<variant>.*.
#
#   bash scripts/train_policies.sh [STEPS] [RUNS...]
#   RUNS default: "table1:dz table1:sz table1:raw paper:dz"
# Training seeds are fixed (never the evaluation stream: SeedStream
# kTraining); a run that exists in runs/ resumes from its latest checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS="${1:-6000000}"
shift || true
RUNS=("$@")
[ ${#RUNS[@]} -gt 0 ] || RUNS=(table1:dz table1:sz table1:raw paper:dz)
AGENT="${NAVSAFE_AGENT:-build/agent/navsafe-agent}"
for run in "${RUNS[@]}"; do
  profile="${run%%:*}"
  variant="${run##*:}"
  out="runs/${variant}_${profile}"
  resume=()
  [ -f "$out/latest.ckpt" ] && resume=(--resume "$out/latest.ckpt")
  echo "== training $variant on profile $profile ($STEPS env steps) -> $out"
  start=$(date +%s)
  "$AGENT" train --env "configs/profiles/$profile.pbtxt" --variant "$variant" \
    --agent "configs/agent/$variant.pbtxt" --out "$out" --total-steps "$STEPS" \
    --seed 11 "${resume[@]}"
  end=$(date +%s)
  mkdir -p "policies/$profile"
  cp "$out/latest.ckpt" "policies/$profile/$variant.ckpt"
  cp "$out/train_log.jsonl" "policies/$profile/$variant.train_log.jsonl"
  cp "$out/agent_config.pbtxt" "policies/$profile/$variant.agent_config.pbtxt"
  cp "$out/env_config.pbtxt" "policies/$profile/$variant.env_config.pbtxt"
  echo "$variant $profile: $((end - start)) s wall (this invocation)"
done
