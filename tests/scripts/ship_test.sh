#!/usr/bin/env bash
# scripts/train_policies.sh, scripts/ship_policy.sh and the evaluation
# scripts' --ship guard (scripts/eval_args.sh), on a scratch copy of the
# repository with the real navsafe-agent. Each check prints FAIL and the
# test exits 1 at the end if any failed.
#   ship_test.sh SOURCE_DIR NAVSAFE_AGENT
set -uo pipefail
SRC="$1"
AGENT="$2"
TMP="$(mktemp -d /tmp/navsafe_ship_test_XXXXXX)"
trap 'rm -rf "$TMP"' EXIT
failed=0
fail() { echo "FAIL: $*"; failed=1; }
cp -r "$SRC/scripts" "$SRC/configs" "$TMP/"
mkdir -p "$TMP/policies/table1"
for f in "$SRC"/policies/table1/raw.*; do cp -p "$f" "$TMP/policies/table1/"; done
cd "$TMP"
shipped_sum="$(sha256sum policies/table1/raw.ckpt | cut -c1-12)"
shipped_size="$(stat -c %s policies/table1/raw.ckpt)"

# 1. Training writes to runs/ only.
NAVSAFE_AGENT="$AGENT" timeout 200 bash scripts/train_policies.sh 2000 table1:raw > train1.log 2>&1
rc=$?
[ $rc -eq 0 ] || fail "train_policies.sh exited $rc: $(tail -5 train1.log)"
[ -f runs/raw_table1/latest.ckpt ] || fail "no runs/raw_table1/latest.ckpt"
cmp -s policies/table1/raw.ckpt "$SRC/policies/table1/raw.ckpt" ||
  fail "training changed the shipped policies/table1/raw.ckpt"
cmp -s policies/table1/raw.train_log.jsonl "$SRC/policies/table1/raw.train_log.jsonl" ||
  fail "training changed the shipped learning curve"
grep -q "not shipped" train1.log || fail "train_policies.sh did not say the policy was not shipped"

# 2. Shipping is explicit and says what it replaced (old hash and size -> new).
timeout 60 bash scripts/ship_policy.sh runs/raw_table1 policies/table1/raw > ship.log 2>&1
rc=$?
[ $rc -eq 0 ] || fail "ship_policy.sh exited $rc: $(cat ship.log)"
cmp -s policies/table1/raw.ckpt runs/raw_table1/latest.ckpt || fail "ship_policy.sh did not ship"
new_sum="$(sha256sum runs/raw_table1/latest.ckpt | cut -c1-12)"
grep -q "^replaced policies/table1/raw.ckpt: sha256 $shipped_sum, $shipped_size bytes, .* -> sha256 $new_sum, " ship.log ||
  fail "ship_policy.sh did not name the replaced checkpoint: $(cat ship.log)"
grep -q "policies/table1/raw.env_config.pbtxt" ship.log || fail "env config not reported"
ls policies/table1/*.tmp.* > /dev/null 2>&1 && fail "temporary files left behind"
# Shipping again changes nothing, and says so.
bash scripts/ship_policy.sh runs/raw_table1 policies/table1/raw > ship2.log 2>&1
grep -q "^unchanged policies/table1/raw.ckpt" ship2.log || fail "re-ship: $(cat ship2.log)"
# A run without a checkpoint ships nothing (exit 2), the policy untouched.
mkdir -p runs/empty
cp policies/table1/raw.ckpt before.ckpt
bash scripts/ship_policy.sh runs/empty policies/table1/raw > ship3.log 2>&1
rc=$?
[ $rc -eq 2 ] || fail "shipping an empty run exited $rc"
cmp -s policies/table1/raw.ckpt before.ckpt || fail "a failed ship changed the policy"

# 3. train_policies.sh --ship ships after training (a resumed run).
NAVSAFE_AGENT="$AGENT" timeout 200 bash scripts/train_policies.sh --ship 2000 table1:raw \
  > train2.log 2>&1
rc=$?
[ $rc -eq 0 ] || fail "train_policies.sh --ship exited $rc: $(tail -5 train2.log)"
grep -Eq "^(replaced|unchanged) policies/table1/raw.ckpt: sha256" train2.log ||
  fail "--ship did not report the checkpoint: $(tail -8 train2.log)"
cmp -s policies/table1/raw.ckpt runs/raw_table1/latest.ckpt || fail "--ship did not ship"
bash scripts/train_policies.sh --bogus > bad.log 2>&1
[ $? -eq 2 ] || fail "an unknown flag was not refused with exit 2"

# 4. Evaluation scripts: shipped results (tracked by git) only with --ship,
# and a checkpoint that differs from the committed one is named.
git init -q . && git add policies && mkdir -p results/geometry/raw_empty &&
  echo '{}' > results/geometry/raw_empty/result.json && git add results &&
  git -c user.name=t -c user.email=t@t commit -qm shipped || fail "git setup"
NAVSAFE_BENCH_POLICY=/nonexistent/bench bash scripts/geometry_eval.sh results/geometry 1 \
  raw=policies/table1/raw.ckpt > geo1.log 2>&1
rc=$?
[ $rc -eq 2 ] || fail "geometry_eval.sh into shipped results exited $rc (want 2)"
grep -q -- "--ship" geo1.log || fail "the refusal does not name --ship: $(cat geo1.log)"
grep -q '^{}$' results/geometry/raw_empty/result.json || fail "shipped result touched"
echo "changed" >> policies/table1/raw.ckpt
NAVSAFE_BENCH_POLICY=/nonexistent/bench bash scripts/geometry_eval.sh --ship results/geometry 1 \
  raw=policies/table1/raw.ckpt > geo2.log 2>&1
grep -q "replacing shipped results under results/geometry" geo2.log ||
  fail "--ship did not say it replaces shipped results: $(cat geo2.log)"
grep -q "warning: policies/table1/raw.ckpt differs from the committed checkpoint" geo2.log ||
  fail "no warning for a modified checkpoint: $(cat geo2.log)"
# Without --ship the default is runs/geometry, which holds nothing shipped.
NAVSAFE_BENCH_POLICY=/nonexistent/bench bash scripts/geometry_eval.sh > geo3.log 2>&1
grep -q "shipped result" geo3.log && fail "the default OUT was refused: $(cat geo3.log)"

[ $failed -eq 0 ] && echo "PASS"
exit $failed
