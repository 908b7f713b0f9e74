#!/usr/bin/env bash
# Trains the shipped policies from scratch, in process, one after another
# (each run uses both cores), into runs/<variant>_<profile>/. Training never
# touches the shipped policies/: --ship then copies each final checkpoint,
# its configs and its learning curve into policies/<profile>/<variant>.*
# (scripts/ship_policy.sh), saying what it replaced.
#
#   bash scripts/train_policies.sh [--ship] [STEPS] [RUNS...]
#   RUNS default: "table1:dz table1:sz table1:raw paper:dz"
#   e.g. bash scripts/train_policies.sh 20000 table1:dz   (a short run, runs/ only)
# Training seeds are fixed (never the evaluation stream: SeedStream
# kTraining); a run that exists in runs/ resumes from its latest checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }
SHIP=0
ARGS=()
for arg in "$@"; do
  case "$arg" in
    -h | --help) usage; exit 0 ;;
    --ship) SHIP=1 ;;
    -*) echo "train_policies.sh: unknown flag '$arg'" >&2; usage >&2; exit 2 ;;
    *) ARGS+=("$arg") ;;
  esac
done
set -- "${ARGS[@]+"${ARGS[@]}"}"
STEPS="${1:-6000000}"
if ! [[ "$STEPS" =~ ^[0-9]+$ ]]; then
  echo "train_policies.sh: STEPS must be a positive integer, got '$STEPS'" >&2
  usage >&2
  exit 2
fi
shift || true
RUNS=("$@")
[ ${#RUNS[@]} -gt 0 ] || RUNS=(table1:dz table1:sz table1:raw paper:dz)
for run in "${RUNS[@]}"; do
  if [[ "$run" != ?*:?* ]]; then
    echo "train_policies.sh: a run is PROFILE:VARIANT, got '$run'" >&2
    exit 2
  fi
done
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
    --seed 11 "${resume[@]+"${resume[@]}"}"
  end=$(date +%s)
  echo "$variant $profile: $((end - start)) s wall (this invocation); checkpoint $out/latest.ckpt"
  if [ "$SHIP" = 1 ]; then
    bash scripts/ship_policy.sh "$out" "policies/$profile/$variant"
  else
    echo "not shipped (policies/$profile/$variant.ckpt untouched); to ship it:" \
      "bash scripts/ship_policy.sh $out policies/$profile/$variant"
  fi
done
