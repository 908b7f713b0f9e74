#!/usr/bin/env bash
# Soak test of the DDS service (issue 28): for SECONDS (default 1800) a
# real-time server and a lockstep server (2 envs each), one example planner
# per env, the live evaluator, and a foreign participant flooding both
# servers with controls under ever-new client ids. Every PERIOD seconds it
# samples each process's RSS and open fds, and each server's DDS counters
# from its heartbeat (reply instances held, steps, episodes, write errors).
#
#   scripts/soak.sh [SECONDS]
#   NAVSAFE_BUILD_DIR=build        the build to run (needs its tests built:
#                                  tests/server/navsafe_test_soak_peer)
#   NAVSAFE_SOAK_WARMUP=S          seconds not judged (default SECONDS/6, >= 20)
#   NAVSAFE_SOAK_PERIOD=S          sampling period (default 5)
#   NAVSAFE_SOAK_FLOOD_HZ=N        controls per second per server (default 200)
#   NAVSAFE_SOAK_OUT=DIR           logs and samples (default: a new /tmp/navsafe-soak-*)
#   NAVSAFE_SOAK_TOLERANCE=0.05    allowed deviation from the post-warm-up level
#
# Passes (exit 0) when, after the warm-up, every sample of every process's
# RSS and fd count and of every server's reply-instance count stays within
# the tolerance of its level at the end of the warm-up (the median of the
# first three samples after it), both servers step in every period, and no
# episode is lost: every episode the servers finished is in the evaluator's
# results and complete, no action timed out, no write failed, no client was
# dropped, and the flood changed nothing. Prints a table; exits 1 otherwise
# (the logs stay in the output dir).
set -euo pipefail
cd "$(dirname "$0")/.."
SRC="$PWD"
SECS="${1:-${NAVSAFE_SOAK_SECONDS:-1800}}"
BUILD="$(cd "${NAVSAFE_BUILD_DIR:-build}" && pwd)"
WARM="${NAVSAFE_SOAK_WARMUP:-$((SECS / 6 > 20 ? SECS / 6 : 20))}"
PERIOD="${NAVSAFE_SOAK_PERIOD:-5}"
FLOOD_HZ="${NAVSAFE_SOAK_FLOOD_HZ:-200}"
TOL="${NAVSAFE_SOAK_TOLERANCE:-0.05}"
OUT="${NAVSAFE_SOAK_OUT:-$(mktemp -d /tmp/navsafe-soak-XXXXXX)}"
mkdir -p "$OUT"
SERVER="$BUILD/server/navsafe-server"
PLANNER="$BUILD/server/navsafe-example-planner"
EVAL="$BUILD/evaluator/navsafe-eval"
PEER="$BUILD/tests/server/navsafe_test_soak_peer"
for x in "$SERVER" "$PLANNER" "$EVAL" "$PEER"; do
  [ -x "$x" ] || { echo "soak: $x is not built" >&2; exit 2; }
done
if [ "$WARM" -ge "$SECS" ]; then
  echo "soak: warm-up ($WARM s) must be shorter than the run ($SECS s)" >&2
  exit 2
fi
# A domain of its own (201..232: the tests use 1..200) and a partition of
# its own, so that parallel tests and soaks never meet.
DOMAIN=$((201 + $$ % 32))
PART="soak-$$-$RANDOM"
export NAVSAFE_DOMAIN_ID="$DOMAIN" NAVSAFE_PARTITION="$PART" NAVSAFE_TRANSPORT=loopback
unset NAVSAFE_SERVER_ID
DDS=(--domain "$DOMAIN" --partition "$PART" --transport loopback)
echo "soak: ${SECS} s (warm-up ${WARM} s, a sample every ${PERIOD} s), domain $DOMAIN," \
  "partition $PART, flood ${FLOOD_HZ} Hz per server; logs in $OUT"

for m in realtime lockstep; do
  {
    echo "env_config: \"$SRC/configs/profiles/paper.pbtxt\""
    echo "scenario_dir: \"$SRC/configs/scenarios\""
    echo "num_envs: 2"
    echo "threads: 1"
    echo "status_period_s: 1"
    echo "world_state_every: 1"
    if [ "$m" = realtime ]; then
      echo "mode: MODE_REALTIME"
      echo "command_timeout_s: 0.5"
      # Episodes start with the planners' RESETs (an autostarted one would
      # be aborted by the first of them).
      echo "realtime_autostart: false"
    else
      echo "mode: MODE_LOCKSTEP"
      echo "auto_reset: false"
      # Finite, so that a lost action shows as a counted timeout instead
      # of a silent stall.
      echo "action_timeout_s: 30"
      echo "timeout_policy: TIMEOUT_HOLD"
    fi
    echo "dds { domain_id: $DOMAIN partition: \"$PART\" transport: TRANSPORT_LOOPBACK }"
  } >"$OUT/$m.pbtxt"
done

PIDS=()
NAMES=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for _ in 1 2 3 4 5; do
    alive=0
    for p in "${PIDS[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 1
  done
  for p in "${PIDS[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap cleanup EXIT
start() {  # NAME CMD...: runs CMD in the background, its log in $OUT/NAME.log
  local name="$1"
  shift
  "$@" >"$OUT/$name.log" 2>&1 &
  PIDS+=("$!")
  NAMES+=("$name")
}

start server-rt "$SERVER" --config "$OUT/realtime.pbtxt" --server-id soak-rt
start server-ls "$SERVER" --config "$OUT/lockstep.pbtxt" --server-id soak-ls
start watch "$PEER" watch "$DOMAIN" "$PART" "$PERIOD" $((SECS + 120))
WATCH_PID="${PIDS[-1]}"
for _ in $(seq 1 60); do
  if grep -q " soak-rt " "$OUT/watch.log" && grep -q " soak-ls " "$OUT/watch.log"; then break; fi
  sleep 1
done
grep -q " soak-ls " "$OUT/watch.log" && grep -q " soak-rt " "$OUT/watch.log" ||
  { echo "soak: the servers did not come up (see $OUT)" >&2; exit 1; }
rm -rf "$OUT/eval"
mkdir -p "$OUT/eval"
start eval "$EVAL" live "${DDS[@]}" --priority normal --port 0 --out-dir "$OUT/eval" \
  --persist "$OUT/eval/episodes.jsonl" --heartbeat-timeout 10
EVAL_PID="${PIDS[-1]}"
sleep 2
PLANNER_PIDS=()
for s in rt ls; do
  for e in 0 1; do
    start "planner-$s-$e" "$PLANNER" "${DDS[@]}" --server-id "soak-$s" --env-id "$e" \
      --client-id "planner-$s-$e" --timeout 60
    PLANNER_PIDS+=("${PIDS[-1]}")
  done
done
start flood "$PEER" flood "$DOMAIN" "$PART" "$FLOOD_HZ" $((SECS + 120))
FLOOD_PID="${PIDS[-1]}"

T0=$(date +%s)
echo "$T0" >"$OUT/t0"
SAMPLES="$OUT/samples.tsv"
echo -e "t\tname\trss_kb\tfds" >"$SAMPLES"
while true; do
  now=$(date +%s)
  el=$((now - T0))
  for i in "${!PIDS[@]}"; do
    p="${PIDS[$i]}"
    n="${NAMES[$i]}"
    case "$n" in watch | flood) continue ;; esac
    if [ ! -d "/proc/$p" ] || ! kill -0 "$p" 2>/dev/null; then
      echo -e "$el\t$n\tdead\tdead" >>"$SAMPLES"
      continue
    fi
    rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$p/status" 2>/dev/null || echo 0)
    fds=$(find "/proc/$p/fd" -mindepth 1 -maxdepth 1 2>/dev/null | wc -l)
    echo -e "$el\t$n\t$rss\t$fds" >>"$SAMPLES"
  done
  [ "$el" -ge "$SECS" ] && break
  sleep "$PERIOD"
done

# Stop in order: the flood, the planners (mid-episode: those episodes stay
# open), then wait for the evaluator to have every finished episode, take
# the servers' last counters, and stop the evaluator (it writes its results).
kill -TERM "$FLOOD_PID" 2>/dev/null || true
wait "$FLOOD_PID" && FLOOD_RC=0 || FLOOD_RC=$?
date +%s.%N >"$OUT/t_stop"
for p in "${PLANNER_PIDS[@]}"; do kill -INT "$p" 2>/dev/null || true; done
for p in "${PLANNER_PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
sleep $((PERIOD * 2 + 3))
kill -INT "$EVAL_PID" 2>/dev/null || true
wait "$EVAL_PID" && EVAL_RC=0 || EVAL_RC=$?
kill -INT "$WATCH_PID" 2>/dev/null || true
trap - EXIT
cleanup

python3 - "$OUT" "$WARM" "$TOL" "$FLOOD_RC" "$EVAL_RC" "$PERIOD" <<'EOF'
import csv, statistics, sys
out, warm, tol = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
flood_rc, eval_rc, period = int(sys.argv[4]), int(sys.argv[5]), float(sys.argv[6])
fails = []
series = {}
dead = set()
for row in csv.DictReader(open(f"{out}/samples.tsv"), delimiter="\t"):
    t = float(row["t"])
    if row["rss_kb"] == "dead":
        dead.add(row["name"])
        continue
    series.setdefault((row["name"], "rss_kb"), []).append((t, float(row["rss_kb"])))
    series.setdefault((row["name"], "fds"), []).append((t, float(row["fds"])))
for n in sorted(dead):
    fails.append(f"{n} died during the soak")
watch = {}
t0 = float(open(f"{out}/t0").read())
secs = max(t for (n, q), pts in series.items() for t, v in pts)
for line in open(f"{out}/watch.log"):
    f = line.split()
    if len(f) != 12 or f[0] != "watch":
        continue
    t = float(f[1]) - t0
    watch.setdefault(f[2], []).append([t] + [int(x) for x in f[3:]])
# watch columns: t steps episodes reply_instances controls_received
# controls_rejected clients_lost writes_failed actions_foreign action_timeouts
for sid, rows in watch.items():
    # While the flood runs (it stops with the sampler).
    series[(sid, "reply_instances")] = [(r[0], float(r[3])) for r in rows if r[0] <= secs]

def judge(key, pts):
    post = [v for t, v in pts if t >= warm]
    if len(post) < 4:
        fails.append(f"{key}: only {len(post)} samples after the warm-up")
        return None
    base = statistics.median(post[:3])
    lo, hi = min(post), max(post)
    dev = max(abs(hi - base), abs(base - lo)) / base if base > 0 else (0.0 if hi == 0 else 1.0)
    ok = dev <= tol
    if not ok:
        fails.append(f"{key[0]} {key[1]}: {lo:g}..{hi:g} against {base:g} after the warm-up "
                     f"({100*dev:.1f} % > {100*tol:g} %)")
    return base, lo, hi, post[-1], dev, ok

print(f"{'process / server':<14} {'quantity':<16} {'warm-up end':>12} {'min':>10} {'max':>10} "
      f"{'last':>10} {'max dev':>8}")
for key in sorted(series):
    r = judge(key, series[key])
    if r:
        base, lo, hi, last, dev, ok = r
        print(f"{key[0]:<14} {key[1]:<16} {base:>12g} {lo:>10g} {hi:>10g} {last:>10g} "
              f"{100*dev:>7.1f}%{'' if ok else '  FAIL'}")

# Progress: both servers step between consecutive heartbeats after the warm-up.
for sid, rows in watch.items():
    post = [r for r in rows if warm <= r[0] <= secs]
    stalls = sum(1 for a, b in zip(post, post[1:]) if b[1] <= a[1])
    if stalls:
        fails.append(f"{sid}: no step in {stalls} sampling period(s) after the warm-up")
# The counters of the last heartbeat before the planners were stopped:
# nothing failed, nobody was dropped, no lockstep action timed out (on the
# real-time server a timeout is a command older than command_timeout_s, a
# slow planner on a loaded machine: counted, not judged). Episodes: the
# last heartbeat, after the planners stopped.
t_stop = float(open(f"{out}/t_stop").read()) - t0
finished = {}
for sid, rows in watch.items():
    before = [r for r in rows if r[0] < t_stop] or rows[:1]
    last = before[-1]
    finished[sid] = rows[-1][2]
    print(f"{sid}: {last[1]} steps, {rows[-1][2]} episodes finished, {last[4]} controls "
          f"received ({last[5]} refused), reply instances {last[3]}, clients lost {last[6]}, "
          f"writes failed {last[7]}, foreign actions {last[8]}, action timeouts {last[9]}")
    if last[6]: fails.append(f"{sid}: {last[6]} client(s) lost")
    if last[7]: fails.append(f"{sid}: {last[7]} DDS write(s) failed")
    if last[9] and sid == "soak-ls": fails.append(f"{sid}: {last[9]} action timeout(s)")
    if last[4] < 10: fails.append(f"{sid}: the flood did not reach it ({last[4]} controls)")
for sid in ("soak-rt", "soak-ls"):
    if sid not in watch:
        fails.append(f"{sid}: no heartbeat seen")
# Episodes: every episode a server finished is complete in the evaluator's
# results; the only incomplete ones allowed are each env's last, left open
# when its planner was stopped.
rows = list(csv.DictReader(open(f"{out}/eval/episodes.csv"))) if eval_rc == 0 else []
if eval_rc != 0:
    fails.append(f"the evaluator exited {eval_rc}")
last_ep = {}
for r in rows:
    k = (r["server"].split("@")[0], r["env"])
    last_ep[k] = max(last_ep.get(k, -1), int(r["episode"]))
for sid in sorted(finished):
    # The evaluator names a server run "<id>@<instance>".
    mine = [r for r in rows if r["server"].split("@")[0] == sid]
    complete = sum(1 for r in mine if r["complete"] == "1")
    bad = [r for r in mine if r["complete"] != "1" and
           not (int(r["episode"]) == last_ep[(sid, r["env"])] and r["outcome"] == "aborted")]
    lost = finished[sid] - complete
    print(f"{sid}: evaluator has {complete} complete episode(s), {len(mine) - complete} "
          f"incomplete ({len(bad)} not explained by the stop); lost: {lost}")
    if lost != 0:
        fails.append(f"{sid}: {lost} finished episode(s) not complete in the evaluator")
    for r in bad:
        fails.append(f"{sid} env {r['env']} episode {r['episode']}: incomplete "
                     f"({r['incomplete_reason']})")
    if finished[sid] == 0:
        fails.append(f"{sid}: no episode finished")
flood = [l for l in open(f"{out}/flood.log") if l.startswith("flood sent")]
print(flood[-1].strip() if flood else "flood: no summary")
if flood_rc != 0:
    fails.append(f"the flood exited {flood_rc} (a control was accepted, or none answered)")
if fails:
    print("soak: FAIL")
    for f in fails:
        print("  - " + f)
    sys.exit(1)
print("soak: PASS")
EOF
