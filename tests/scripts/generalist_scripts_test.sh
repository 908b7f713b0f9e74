#!/usr/bin/env bash
# scripts/train_generalist.sh and scripts/suite_report.sh for real, on a
# scratch copy of the repository, with stages of one update and reports of a
# few episodes. Each check prints FAIL and the test exits 1 at the end if
# any failed.
#   generalist_scripts_test.sh SOURCE_DIR NAVSAFE_AGENT NAVSAFE_BENCH_POLICY NAVSAFE_EVAL
set -uo pipefail
SRC="$1"
AGENT="$2"
BENCH="$3"
EVAL="$4"
TMP="$(mktemp -d /tmp/navsafe_generalist_test_XXXXXX)"
trap 'rm -rf "$TMP"' EXIT
failed=0
fail() { echo "FAIL: $*"; failed=1; }
cp -r "$SRC/scripts" "$SRC/configs" "$TMP/"
mkdir -p "$TMP/policies/table1"
cp -p "$SRC"/policies/table1/raw.ckpt "$SRC"/policies/table1/dz.ckpt "$TMP/policies/table1/"
cd "$TMP"
export NAVSAFE_AGENT="$AGENT" NAVSAFE_STAGE_STEPS=8192

# 1. raw from scratch: stages a–e, R_base only on table1.
timeout 400 bash scripts/train_generalist.sh raw table1 runs/g_raw > raw.log 2>&1 ||
  fail "raw chain exited $?: $(tail -5 raw.log)"
for s in a b c d e; do
  [ -f "runs/g_raw_$s/latest.ckpt" ] || fail "no runs/g_raw_$s/latest.ckpt"
done
grep -q "near_obstacle_penalty: 0" runs/g_raw_e/env_config.pbtxt ||
  fail "raw's env config keeps the near-obstacle term"
grep -q "suite_fraction" runs/g_raw_b/env_config.pbtxt || fail "stage b is not on the suite"
grep -q "suite_fraction" runs/g_raw_a/env_config.pbtxt && fail "stage a is on the suite"
# Run again: every stage is at its total, nothing trains.
before="$(sha256sum runs/g_raw_e/latest.ckpt)"
timeout 200 bash scripts/train_generalist.sh raw table1 runs/g_raw > raw2.log 2>&1 ||
  fail "the chain run again exited $?"
[ "$before" = "$(sha256sum runs/g_raw_e/latest.ckpt)" ] || fail "a finished chain trained again"

# 2. sz warm-started from a dz policy: stages b–e only, its zone overlay.
timeout 400 bash scripts/train_generalist.sh sz table1 runs/g_sz --init policies/table1/dz.ckpt \
  --overlay configs/training/generalist_margins.pbtxt > sz.log 2>&1 ||
  fail "sz chain exited $?: $(tail -5 sz.log)"
[ -d runs/g_sz_a ] && fail "a warm-started chain ran stage a"
[ -f runs/g_sz_e/latest.ckpt ] || fail "no runs/g_sz_e/latest.ckpt"
grep -q "warm start from policies/table1/dz.ckpt" sz.log || fail "sz did not start from dz"
grep -q "k_sz: -0.8" runs/g_sz_b/env_config.pbtxt || fail "sz's zone overlay is missing"
grep -q "reward_zone_m: 3" runs/g_sz_e/env_config.pbtxt || fail "--overlay did not reach stage e"
# Bad command lines.
bash scripts/train_generalist.sh xx table1 runs/bad > bad.log 2>&1
[ $? -eq 2 ] || fail "an unknown variant is not exit 2"
bash scripts/train_generalist.sh raw table1 runs/bad --frobnicate > bad.log 2>&1
[ $? -eq 2 ] || fail "an unknown option is not exit 2"

# 3. The suite report: a set, a family with its floor, a symmetric set with
# the baseline; then the tables.
NAVSAFE_BENCH_POLICY="$BENCH" NAVSAFE_EVAL="$EVAL" SETS="paper crowd" SYMMETRIC="trio" timeout 300 \
  bash scripts/suite_report.sh rep 1 3 policies/table1/raw.ckpt dz=policies/table1/dz.ckpt \
  > report.log 2>&1 || fail "suite_report.sh exited $?: $(tail -5 report.log)"
grep -q "^| paper | dz | 3 | " rep/suite.md || fail "no paper row: $(cat rep/suite.md)"
grep -qE "^\| crowd \| dz \| 3 \| .* \| [0-9.]+ \|$" rep/suite.md || fail "no crowd row with a floor"
grep -q "^| trio | dz | d_elder − d_adult | " rep/suite.md || fail "no trio excess row"
[ -f rep/dz_trio/baseline/result.json ] || fail "no baseline view"
grep -q "<h2>Sets and families</h2>" rep/report.html || fail "the report has no suite section"
[ "$(grep -c 'aria-label="trajectories benchmark7"' rep/report.html)" -eq 1 ] ||
  fail "the report has no thumbnail of the paper set"
[ "$(grep -c 'aria-label="trajectories ' rep/report.html)" -ge 2 ] ||
  fail "the report has no thumbnail of the crowd set"
exit $failed
