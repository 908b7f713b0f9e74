#!/usr/bin/env bash
# The semantic-margin check (docs/evaluation.md, "Semantic margins"): each
# policy on the encounter and gap sets, with the true classes and with a
# fresh class permutation per episode, in process. Writes
# OUT/<label>_<set>_<true|shuffled>/{result.json,episodes.csv,table1.md} and
# prints the paired class gaps.
#
#   bash scripts/semantic_ablation.sh [OUT] [SEED] [LABEL=CKPT ...]
#   defaults: results/semantic, 1, the shipped table1 policies
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-results/semantic}"
SEED="${2:-1}"
shift 2 || shift $# || true
RUNS=("$@")
[ ${#RUNS[@]} -gt 0 ] ||
  RUNS=(dz=policies/table1/dz.ckpt sz=policies/table1/sz.ckpt raw=policies/table1/raw.ckpt
    dz_semantic=policies/table1/dz_semantic.ckpt dz_crowds=policies/table1/dz_crowds.ckpt
    dz_obstacles=policies/table1/dz_obstacles.ckpt)
BENCH="${NAVSAFE_BENCH_POLICY:-build/tools/navsafe-bench-policy}"
for run in "${RUNS[@]}"; do
  label="${run%%=*}"
  ckpt="${run#*=}"
  for set in encounter gap; do
    for view in true shuffled; do
      extra=()
      [ "$view" = shuffled ] && extra=(--class-shuffle random)
      dir="$OUT/${label}_${set}_${view}"
      "$BENCH" --checkpoint "$ckpt" --set "$set" --episodes 600 --seed "$SEED" \
        --label "$label ($view)" --out-dir "$dir" "${extra[@]}" > /dev/null
      rm -f "$dir/episodes.csv"
      grep -E '\| d_[a-z]+ − d_' "$dir/table1.md" | sed "s/^/| $set /"
    done
  done
done
