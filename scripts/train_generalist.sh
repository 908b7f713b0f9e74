#!/usr/bin/env bash
# Trains a generalist policy (raw, sz or dz) for a profile on the crowd
# suite's distribution, the recipe behind the shipped generalists
# (docs/reproducing.md, "Generalists"). Stages, each resumed from the one
# before, every stage's log and checkpoints in OUT_a … OUT_e:
#   a  from scratch, 12 M env steps on the broad overlays (standing people,
#      1–15 people, crossers, 0–10 obstacles), the variant's agent config;
#   b–e 12 M steps each with 60 % of the episodes from the suite's families
#      (configs/training/suite.pbtxt), a constant learning rate of 1e-4.
# raw trains on R_base only (configs/training/raw_base_only.pbtxt on table1);
# sz's zone penalty is raised as semantic.pbtxt raises dz's
# (configs/training/sz_zone.pbtxt).
# With --init CKPT, stage a is replaced by a warm start from CKPT's weights
# (a policy with the same network, e.g. a dz generalist for sz) and the
# chain runs b–e only. --until STAGE stops after that stage (the shipped sz:
# --init the dz generalist --until b).
#
# --overlay FILE adds an env overlay to stages b–e (the shipped generalists:
# configs/training/generalist_margins.pbtxt, margins per class).
#
#   bash scripts/train_generalist.sh VARIANT PROFILE OUT [--init CKPT]
#        [--overlay FILE] [--threads 1|2] [--from a|b|c|d|e] [--until a|b|c|d|e]
#   e.g. bash scripts/train_generalist.sh raw table1 runs/gen_raw
#
# Training seeds only (31, 33, … per stage); nothing is shipped
# (scripts/ship_policy.sh OUT_e policies/PROFILE/VARIANT does that). A
# stage whose OUT_x/latest.ckpt already holds its total is skipped, so a
# killed chain is resumed by running the same command again.
# NAVSAFE_STAGE_STEPS (default 12000000) sets the steps of a stage.
set -euo pipefail
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }
case "${1:-}" in -h | --help) usage; exit 0 ;; esac
if [ $# -lt 3 ]; then
  usage >&2
  exit 2
fi
VARIANT="$1" PROFILE="$2" OUT="$3"
shift 3
INIT="" THREADS=1 FROM=a UNTIL=e EXTRA=""
while [ $# -gt 0 ]; do
  case "$1" in
    --init) INIT="$2"; shift 2 ;;
    --threads) THREADS="$2"; shift 2 ;;
    --overlay) EXTRA="$EXTRA,$2"; shift 2 ;;
    --from) FROM="$2"; shift 2 ;;
    --until) UNTIL="$2"; shift 2 ;;
    *) echo "train_generalist.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
case "$VARIANT" in raw | sz | dz) ;; *) echo "train_generalist.sh: variant raw|sz|dz, got $VARIANT" >&2; exit 2 ;; esac
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
AGENT_BIN="${NAVSAFE_AGENT:-$ROOT/build/agent/navsafe-agent}"
[ -f "$ROOT/configs/profiles/$PROFILE.pbtxt" ] || { echo "train_generalist.sh: no profile $PROFILE" >&2; exit 2; }
T=configs/training
E="configs/profiles/$PROFILE.pbtxt,$T/semantic.pbtxt,$T/standing_on_path.pbtxt,$T/varied_crowds.pbtxt,$T/step_cost.pbtxt,$T/crossing.pbtxt,$T/obstacles.pbtxt"
if [ "$VARIANT" = raw ] && [ "$PROFILE" = table1 ]; then E="$E,$T/raw_base_only.pbtxt"; fi
if [ "$VARIANT" = sz ]; then E="$E,$T/sz_zone.pbtxt"; fi
cd "$ROOT"
stage() {  # name seed total agent_config env resume_or_init flag
  local name="$1" seed="$2" total="$3" agent="$4" env="$5" from_flag="$6" from_ckpt="$7"
  local dir="${OUT}_$name"
  if [[ "$name" < "$FROM" ]] || [[ "$name" > "$UNTIL" ]]; then return 0; fi
  local args=(train --env "$env" --variant "$VARIANT" --agent "$agent" --out-dir "$dir"
    --total-steps "$total" --seed "$seed" --threads "$THREADS")
  if [ -f "$dir/latest.ckpt" ]; then
    args+=(--resume "$dir/latest.ckpt")
  elif [ -n "$from_flag" ]; then
    args+=("$from_flag" "$from_ckpt")
  fi
  echo "== stage $name: $AGENT_BIN ${args[*]}"
  local t0=$SECONDS
  "$AGENT_BIN" "${args[@]}"
  echo "== stage $name done in $((SECONDS - t0)) s"
}
FINE="configs/agent/${VARIANT}_finetune.pbtxt"
[ -f "$FINE" ] || { echo "train_generalist.sh: no $FINE" >&2; exit 2; }
M=$((${NAVSAFE_STAGE_STEPS:-12000000} / 12))  # a stage is 12 M; NAVSAFE_STAGE_STEPS scales it (tests)
if [ -z "$INIT" ]; then
  stage a 31 $((12 * M)) "configs/agent/$VARIANT.pbtxt" "$E" "" ""
  stage b 33 $((24 * M)) "$FINE" "$E,$T/suite.pbtxt$EXTRA" --resume "${OUT}_a/latest.ckpt"
else
  stage b 33 $((12 * M)) "$FINE" "$E,$T/suite.pbtxt$EXTRA" --init "$INIT"
fi
base=$([ -z "$INIT" ] && echo 24 || echo 12)
stage c 35 $(((base + 12) * M)) "$FINE" "$E,$T/suite.pbtxt$EXTRA" --resume "${OUT}_b/latest.ckpt"
stage d 37 $(((base + 24) * M)) "$FINE" "$E,$T/suite.pbtxt$EXTRA" --resume "${OUT}_c/latest.ckpt"
stage e 39 $(((base + 36) * M)) "$FINE" "$E,$T/suite.pbtxt$EXTRA" --resume "${OUT}_d/latest.ckpt"
echo "== chain done: ${OUT}_$UNTIL/latest.ckpt"
