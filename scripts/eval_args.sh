# shellcheck shell=bash disable=SC2034  # sets OUT, SEED, RUNS, BENCH for the sourcing script
# Sourced by the evaluation scripts (sparse_eval.sh, geometry_eval.sh,
# semantic_ablation.sh): their shared command line
#   [OUT] [SEED] [LABEL=CKPT ...]
# Before sourcing, a script sets DEFAULT_OUT and DEFAULT_RUNS (an array of
# LABEL=CKPT). After it: OUT, SEED, RUNS (the policies to play) and BENCH
# (navsafe-bench-policy, or $NAVSAFE_BENCH_POLICY). -h / --help prints the
# script's header comment and exits 0; a bad argument exits 2.
eval_usage() { sed -n '2,/^set -euo/p' "scripts/$(basename "$0")" | sed '$d' | sed 's/^# \{0,1\}//'; }
for arg in "$@"; do
  case "$arg" in
    -h | --help)
      eval_usage
      exit 0
      ;;
  esac
done
OUT="${1:-$DEFAULT_OUT}"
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
