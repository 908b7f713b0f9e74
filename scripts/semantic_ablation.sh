#!/usr/bin/env bash
# The semantic-margin check (docs/evaluation.md, "Semantic margins"): each
# policy on the encounter and gap sets and on SPEC §8's benchmark set, with
# the true classes and with a fresh class permutation per episode over the
# same seeds, in process (navsafe-bench-policy --shuffle-ablation). Writes
# OUT/<label>_<encounter|gap|benchmark>[_SHUFFLE]/{true,shuffled}/{result.json,table1.md}
# and the set's table1.md beside them, and prints per class pair the true
# gap, the shuffled one and their paired difference.
#
#   bash scripts/semantic_ablation.sh [--ship] [OUT] [SEED] [LABEL=CKPT ...]
#   defaults: runs/semantic (results/semantic with --ship), 1, the shipped
#   table1 policies
#   SHUFFLE=derange (or a fixed permutation such as 2,1,0): the shuffled
#   view's --class-shuffle, and a suffix on the directories (_derange, _2_1_0);
#   default random (a uniform permutation per episode), no suffix
set -euo pipefail
cd "$(dirname "$0")/.."
DEFAULT_OUT=results/semantic
DEFAULT_RUNS=(dz=policies/table1/dz.ckpt sz=policies/table1/sz.ckpt raw=policies/table1/raw.ckpt
    dz_semantic=policies/table1/dz_semantic.ckpt dz_crowds=policies/table1/dz_crowds.ckpt
    dz_obstacles=policies/table1/dz_obstacles.ckpt dz_margins=policies/table1/dz_margins.ckpt)
SUFFIX=""
[ "${SHUFFLE:-random}" = random ] || SUFFIX="_${SHUFFLE//,/_}"
# shellcheck source=scripts/eval_args.sh
source scripts/eval_args.sh
for run in "${RUNS[@]}"; do
  label="${run%%=*}"
  ckpt="${run#*=}"
  for set in encounter gap paper; do
    episodes=600 name=$set
    [ "$set" = paper ] && episodes=500 name=benchmark
    dir="$OUT/${label}_${name}${SUFFIX}"
    "$BENCH" --checkpoint "$ckpt" --set "$set" --episodes "$episodes" --seed "$SEED" \
      --label "$label" --out-dir "$dir" --shuffle-ablation --class-shuffle "${SHUFFLE:-random}" \
      > /dev/null
    rm -f "$dir/true/episodes.csv" "$dir/shuffled/episodes.csv"
    # The ablation's rows: true gap, shuffled gap, the paired difference.
    grep -E "^\| $label \| d_[a-z]+ − d_" "$dir/table1.md" | sed "s/^/| $set /"
  done
done
