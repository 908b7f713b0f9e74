#!/usr/bin/env bash
# Static-geometry generalisation (docs/evaluation.md, "Static geometry"):
# each policy on the benchmark set in the empty arena and with each overlay
# of configs/eval/ (random obstacles small and large, the room map), in
# process, and the straight-to-goal planner as a floor. Writes
# OUT/<label>_<world>/{result.json,table1.md} and prints one row each.
#
#   bash scripts/geometry_eval.sh [--ship] [OUT] [SEED] [LABEL=CKPT ...]
#   defaults: runs/geometry (results/geometry with --ship), 1, the shipped
#   table1 dz policies and raw
set -euo pipefail
cd "$(dirname "$0")/.."
DEFAULT_OUT=results/geometry
DEFAULT_RUNS=(raw=policies/table1/raw.ckpt dz=policies/table1/dz.ckpt
    dz_crowds=policies/table1/dz_crowds.ckpt dz_obstacles=policies/table1/dz_obstacles.ckpt)
# shellcheck source=scripts/eval_args.sh
source scripts/eval_args.sh
# A world is configs/eval/ overlays joined by '+' (empty = none); the
# +safety_stop worlds add the robot's safety stop.
WORLDS=(empty clutter_small clutter_large room_map
  empty+safety_stop clutter_large+safety_stop room_map+safety_stop)
echo "| policy | world | success % | collision % | timeout % |"
echo "|---|---|---|---|---|"
for run in "${RUNS[@]}"; do
  label="${run%%=*}"
  ckpt="${run#*=}"
  for world in "${WORLDS[@]}"; do
    overlays=""
    for part in ${world//+/ }; do
      [ "$part" = empty ] || overlays="${overlays:+$overlays,}configs/eval/$part.pbtxt"
    done
    extra=()
    [ -z "$overlays" ] || extra=(--env-overlay "$overlays")
    dir="$OUT/${label}_${world//+/_}"
    "$BENCH" --checkpoint "$ckpt" --episodes 500 --seed "$SEED" --label "$label" \
      --out-dir "$dir" "${extra[@]}" > /dev/null
    rm -f "$dir/episodes.csv"
    grep -E '\| benchmark-7 \|' "$dir/table1.md" | head -1 |
      awk -F'|' -v l="$label" -v w="$world" '{print "| " l " | " w " |" $5 "|" $6 "|" $7 "|"}'
  done
done
