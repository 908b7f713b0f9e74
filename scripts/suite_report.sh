#!/usr/bin/env bash
# The crowd-suite report of a set of policies (docs/reproducing.md,
# "Generalists"): each policy on the §8 set, `dense`, `crowd`, `circle` with
# 20 people and every family of the suite (with the straight-to-goal floor
# on the same seeds), and on the symmetric sets `trio`, `encounter` and `gap`
# with the class-shuffle ablation and the excess over a class-blind
# baseline. Then one Markdown table per kind, from the result files
# (OUT/suite.md, printed too), and the HTML report (OUT/report.html: success
# per set beside the floor, the suite table, and a trajectory thumbnail per
# set of its first episode, every policy drawn over the same scene).
#
#   bash scripts/suite_report.sh OUT SEED EPISODES BASELINE LABEL=CKPT [LABEL=CKPT ...]
#   e.g. bash scripts/suite_report.sh results/generalists 1 500 policies/table1/raw.ckpt \
#          raw=policies/table1/raw.ckpt sz=policies/table1/sz.ckpt dz=policies/table1/dz.ckpt
#
# SETS="paper dense" (or any of the names above) runs a subset; SYMMETRIC=""
# skips the symmetric sets. Seed base 1 is for reporting; choose policies on
# another base (e.g. 777). Existing OUT/LABEL_SET/result.json files are kept,
# so an interrupted report resumes.
set -euo pipefail
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }
case "${1:-}" in -h | --help) usage; exit 0 ;; esac
if [ $# -lt 5 ]; then
  usage >&2
  exit 2
fi
OUT="$1" SEED="$2" EPISODES="$3" BASELINE="$4"
shift 4
cd "$(dirname "$0")/.."
BENCH="${NAVSAFE_BENCH_POLICY:-build/tools/navsafe-bench-policy}"
EVAL="${NAVSAFE_EVAL:-build/evaluator/navsafe-eval}"
SETS="${SETS-paper dense crowd circle20 circle flows standing corridor clutter fast}"
SYMMETRIC="${SYMMETRIC-trio encounter gap}"
mkdir -p "$OUT"
for run in "$@"; do
  label="${run%%=*}" ckpt="${run#*=}"
  [ -f "$ckpt" ] || { echo "suite_report.sh: $ckpt does not exist" >&2; exit 2; }
  for set in $SETS; do
    dir="$OUT/${label}_$set"
    [ -f "$dir/result.json" ] && continue
    args=(--set "$set")
    [ "$set" = circle20 ] && args=(--set circle --humans 20)
    echo "== $label $set" >&2
    "$BENCH" --checkpoint "$ckpt" "${args[@]}" --episodes "$EPISODES" --seed "$SEED" \
      --label "$label" --out-dir "$dir" > /dev/null
    rm -f "$dir/episodes.csv" "$dir/floor/episodes.csv"
  done
  mkdir -p "$OUT/tracks"
  for set in $SETS; do
    rec="$OUT/tracks/${label}_$set.navrec"
    [ -f "$rec" ] && continue
    args=(--set "$set")
    [ "$set" = circle20 ] && args=(--set circle --humans 20)
    "$BENCH" --checkpoint "$ckpt" "${args[@]}" --episodes 1 --seed "$SEED" --label "$label" \
      --floor off --records "$rec" > /dev/null
  done
  for set in $SYMMETRIC; do
    dir="$OUT/${label}_$set"
    [ -f "$dir/true/result.json" ] && continue
    echo "== $label $set (shuffle, baseline)" >&2
    "$BENCH" --checkpoint "$ckpt" --set "$set" --episodes "$EPISODES" --seed "$SEED" \
      --label "$label" --out-dir "$dir" --shuffle-ablation --baseline "$BASELINE" > /dev/null
    rm -f "$dir"/{true,shuffled,baseline}/episodes.csv
  done
done
python3 scripts/suite_table.py "$OUT" | tee "$OUT/suite.md"
report=()
for run in "$@"; do
  label="${run%%=*}"
  for set in $SETS; do
    report+=(--result "$OUT/${label}_$set/result.json" --tracks "$label=$OUT/tracks/${label}_$set.navrec")
    [ -f "$OUT/${label}_$set/floor/result.json" ] && report+=(--floor "$OUT/${label}_$set/floor/result.json")
  done
done
"$EVAL" report "${report[@]}" --title "navsafe crowd-suite report" \
  --subtitle "seed base $SEED, $EPISODES episodes per set, deterministic policies" --out "$OUT/report.html"
