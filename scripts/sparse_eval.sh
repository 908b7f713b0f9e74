#!/usr/bin/env bash
# Sparse scenes (docs/evaluation.md, "Sparse scenes"): each policy on SPEC
# §8's benchmark set with 0, 1, 3 and 7 people (navsafe-bench-policy
# --humans N: the same seeds, so the same start, heading and goal per
# episode, fewer people) and on the hard set, in process. Writes
# OUT/<label>_<humans>/{result.json,table1.md} and prints one row each.
#
#   bash scripts/sparse_eval.sh [--ship] [OUT] [SEED] [LABEL=CKPT ...]
#   defaults: runs/sparse (results/sparse with --ship), 1, the shipped policies
set -euo pipefail
cd "$(dirname "$0")/.."
DEFAULT_OUT=results/sparse
DEFAULT_RUNS=(raw=policies/table1/raw.ckpt sz=policies/table1/sz.ckpt dz=policies/table1/dz.ckpt
    dz_crowds=policies/table1/dz_crowds.ckpt dz_obstacles=policies/table1/dz_obstacles.ckpt
    paper_dz=policies/paper/dz.ckpt)
# shellcheck source=scripts/eval_args.sh
source scripts/eval_args.sh
echo "| policy | people | success % | collision % | timeout % | time s |"
echo "|---|---|---|---|---|---|"
for run in "${RUNS[@]}"; do
  label="${run%%=*}"
  ckpt="${run#*=}"
  for humans in 0 1 3 7 hard; do
    args=(--humans "$humans")
    [ "$humans" != hard ] || args=(--set hard)
    dir="$OUT/${label}_${humans}"
    "$BENCH" --checkpoint "$ckpt" --episodes 500 --seed "$SEED" --label "$label" \
      --out-dir "$dir" "${args[@]}" > /dev/null
    rm -f "$dir/episodes.csv"
    grep -E '\| (benchmark|hard)-[0-9]+ \|' "$dir/table1.md" | head -1 |
      awk -F'|' -v l="$label" -v h="$humans" \
        '{gsub(/ \[[^]]*\]/, ""); print "| " l " | " (h == "hard" ? "15 (hard)" : h) " |" $5 "|" $6 "|" $7 "|" $8 "|"}'
  done
done
