# shellcheck shell=bash disable=SC2034  # sets OUT, SEED, RUNS, BENCH for the sourcing script
# Sourced by the evaluation scripts (sparse_eval.sh, geometry_eval.sh,
# semantic_ablation.sh): their shared command line
#   [--ship] [OUT] [SEED] [LABEL=CKPT ...]
# Before sourcing, a script sets DEFAULT_OUT (its shipped results folder,
# results/NAME) and DEFAULT_RUNS (an array of LABEL=CKPT). After it: OUT,
# SEED, RUNS (the policies to play) and BENCH (navsafe-bench-policy, or
# $NAVSAFE_BENCH_POLICY). -h / --help prints the script's header comment and
# exits 0; a bad argument exits 2.
# Shipped results are never overwritten by accident: OUT defaults to
# runs/NAME; results/NAME (or any OUT holding files tracked by git) only with
# --ship, which says how many shipped files it replaces. A checkpoint that
# differs from the committed one is named in a warning before the run.
eval_usage() { sed -n '2,/^set -euo/p' "scripts/$(basename "$0")" | sed '$d' | sed 's/^# \{0,1\}//'; }
SHIP=0
EVAL_ARGS=()
for arg in "$@"; do
  case "$arg" in
    -h | --help)
      eval_usage
      exit 0
      ;;
    --ship) SHIP=1 ;;
    *) EVAL_ARGS+=("$arg") ;;
  esac
done
set -- "${EVAL_ARGS[@]+"${EVAL_ARGS[@]}"}"
if [ "$SHIP" = 1 ]; then
  OUT="${1:-$DEFAULT_OUT}"
else
  OUT="${1:-runs/${DEFAULT_OUT#results/}}"
fi
SEED="${2:-1}"
if ! [[ "$SEED" =~ ^[0-9]+$ ]]; then
  echo "$(basename "$0"): SEED must be a non-negative integer, got '$SEED'" >&2
  eval_usage >&2
  exit 2
fi
shift 2 || shift $# || true
RUNS=("$@")
[ ${#RUNS[@]} -gt 0 ] || RUNS=("${DEFAULT_RUNS[@]}")
for run in "${RUNS[@]}"; do
  if [[ "$run" != ?*=?* ]]; then
    echo "$(basename "$0"): a policy is LABEL=CKPT, got '$run'" >&2
    exit 2
  fi
  if [ ! -f "${run#*=}" ]; then
    echo "$(basename "$0"): no checkpoint '${run#*=}'" >&2
    exit 2
  fi
done
BENCH="${NAVSAFE_BENCH_POLICY:-build/tools/navsafe-bench-policy}"
# Files of OUT that git tracks: shipped results, replaced only with --ship.
tracked=0
if git rev-parse --is-inside-work-tree > /dev/null 2>&1 && [ -d "$OUT" ]; then
  tracked="$(git ls-files -- "$OUT" | wc -l)"
fi
if [ "$tracked" -gt 0 ]; then
  if [ "$SHIP" != 1 ]; then
    echo "$(basename "$0"): $OUT holds $tracked shipped result file(s) (tracked by git):" \
      "pass --ship to replace them, or give another OUT (default runs/${DEFAULT_OUT#results/})" >&2
    exit 2
  fi
  echo "$(basename "$0"): --ship: replacing shipped results under $OUT ($tracked tracked" \
    "file(s); 'git diff --stat -- $OUT' shows what changed)" >&2
fi
# A checkpoint that is not the committed one (a training run copied over
# it, say) is played, but named.
if git rev-parse --is-inside-work-tree > /dev/null 2>&1; then
  for run in "${RUNS[@]}"; do
    ckpt="${run#*=}"
    if git ls-files --error-unmatch -- "$ckpt" > /dev/null 2>&1 &&
      ! git diff --quiet HEAD -- "$ckpt" 2> /dev/null; then
      echo "$(basename "$0"): warning: $ckpt differs from the committed checkpoint" \
        "($(stat -c '%s bytes, modified %y' "$ckpt" | cut -c1-60))" >&2
    fi
  done
fi
