#!/usr/bin/env bash
# Ships a trained policy: copies a training run's final checkpoint, its
# configs and its learning curve into the shipped policies (what `navsafe
# demo`, `navsafe eval` and the evaluation scripts play by default), and
# says what it replaced. Training never does this by itself
# (scripts/train_policies.sh writes to runs/ only; --ship calls this).
#
#   bash scripts/ship_policy.sh RUN_DIR DEST
#   e.g. bash scripts/ship_policy.sh runs/dz_table1 policies/table1/dz
#
# RUN_DIR holds latest.ckpt, train_log.jsonl, agent_config.pbtxt and
# env_config.pbtxt (navsafe-agent train --out RUN_DIR); DEST.ckpt,
# DEST.train_log.jsonl, DEST.agent_config.pbtxt and DEST.env_config.pbtxt
# are written, each through a temporary file and a rename. For each one a
# line: "replaced DEST.x: sha256 OLD, N bytes, DATE -> sha256 NEW, M bytes"
# (or "new DEST.x: ..." / "unchanged DEST.x: ..."). Exit 2 on a bad command
# line or a missing source file, before anything is written.
set -euo pipefail
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }
case "${1:-}" in -h | --help) usage; exit 0 ;; esac
if [ $# -ne 2 ]; then
  echo "ship_policy.sh: expected RUN_DIR DEST, got $# argument(s)" >&2
  usage >&2
  exit 2
fi
RUN="$1"
DEST="$2"
PAIRS=("latest.ckpt:ckpt" "train_log.jsonl:train_log.jsonl"
  "agent_config.pbtxt:agent_config.pbtxt" "env_config.pbtxt:env_config.pbtxt")
for pair in "${PAIRS[@]}"; do
  if [ ! -f "$RUN/${pair%%:*}" ]; then
    echo "ship_policy.sh: $RUN/${pair%%:*} does not exist: nothing shipped" >&2
    exit 2
  fi
done
# "sha256 <first 12 hex digits>, N bytes, YYYY-MM-DD HH:MM UTC" of a file.
describe() {
  local sum size date
  sum="$(sha256sum "$1" | cut -c1-12)"
  size="$(stat -c %s "$1")"
  date="$(date -u -r "$1" '+%Y-%m-%d %H:%M UTC')"
  echo "sha256 $sum, $size bytes, $date"
}
mkdir -p "$(dirname "$DEST")"
for pair in "${PAIRS[@]}"; do
  src="$RUN/${pair%%:*}"
  dst="$DEST.${pair##*:}"
  new="$(describe "$src")"
  if [ -f "$dst" ] && cmp -s "$src" "$dst"; then
    echo "unchanged $dst: $(describe "$dst")"
    continue
  fi
  if [ -f "$dst" ]; then
    msg="replaced $dst: $(describe "$dst") -> $new"
  else
    msg="new $dst: $new"
  fi
  tmp="$dst.tmp.$$"
  cp -p "$src" "$tmp"
  mv -f "$tmp" "$dst"
  echo "$msg"
done
