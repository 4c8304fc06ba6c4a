#!/usr/bin/env bash
# System test of the Rerun recordings: runs the seed mission in-process and multi-process
# (and under ice, with a stale estimate, and once more with the estimator killed by a fault),
# each writing DIR/recording.rrd, and checks each file against its DIR/summary.json with
# tests/python/check_recording.py (rrd verify, one `bikeloop` recording + blueprint, the
# timelines, RMSE and cross-track maximum recomputed from the recording, truth vs estimate,
# landmarks, and in multi-process mode every node's text log).
#
#   bash tests/python/test_recording.sh
#
# Env: BIKELOOP_BIN (default: $CARGO_TARGET_DIR/debug/bikeloop, else target/debug/bikeloop,
# relative to the repo root), PYTHON (default: .venv/bin/python; scripts/install-python.sh
# creates it when missing, with rerun-sdk==0.36.3).
set -euo pipefail
source "$(dirname "$0")/common.sh"

RUN_DEADLINE=180
CHECK_DEADLINE=300

use_python 'import rerun, datafusion, iceoryx2'

RUN_ID="rectest-$$-$(date +%s)"         # unique: no other run shares its shared memory
TMP="$(mktemp -d "${TMPDIR:-/tmp}/bikeloop-rectest.XXXXXX")"

# Removes the temp dir and whatever the multi-process run left in shared memory
# (the run's processes are gone: each `timeout` below kills its run on the deadline).
cleanup() {
    rm -rf "$TMP"
    reap_run "$RUN_ID"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

show_logs() {
    local name="$1" f
    for f in "$TMP/$name.out" "$TMP/$name.err"; do
        [ -s "$f" ] && { echo "--- $(basename "$f")"; tail -n 30 "$f"; }
    done >&2
    return 0
}

# The seed scenario's landmark count, for the checker's landmark check.
landmarks="$("$BIN" scenario print | grep -c '^\[\[sim\.landmarks\]\]' || true)"
[ "$landmarks" -gt 0 ] || fail "\`bikeloop scenario print\` shows no [[sim.landmarks]]"

# run_and_check NAME CHECKER_ARGS... -- RUN_ARGS...: runs the seed mission into $TMP/NAME,
# then the checker on its recording.rrd and summary.json.
run_and_check() {
    local name="$1" out="$TMP/$1" check_args=() rc=0
    shift
    while [ "$1" != "--" ]; do check_args+=("$1"); shift; done
    shift
    timeout --kill-after=5 "$RUN_DEADLINE" "$BIN" run --out "$out" "$@" \
        >"$TMP/$name.out" 2>"$TMP/$name.err" || rc=$?
    if [ "$rc" -ne 0 ]; then
        show_logs "$name"
        fail "bikeloop run $* exited with $rc (124 = killed after ${RUN_DEADLINE} s)"
    fi
    [ -f "$out/recording.rrd" ] || { show_logs "$name"; fail "bikeloop run $* wrote no recording.rrd"; }
    [ -f "$out/summary.json" ] || { show_logs "$name"; fail "bikeloop run $* wrote no summary.json"; }
    rc=0
    timeout --kill-after=5 "$CHECK_DEADLINE" "$PYTHON" tests/python/check_recording.py \
        "$out/recording.rrd" "$out/summary.json" --landmarks "$landmarks" "${check_args[@]}" \
        >"$TMP/$name.check" 2>&1 || rc=$?
    if [ "$rc" -ne 0 ]; then
        cat "$TMP/$name.check" >&2
        fail "the $name recording failed its checks (check_recording.py exited with $rc)"
    fi
    echo "test_recording: $name: $(tail -n 1 "$TMP/$name.check")"
}

run_and_check in-process -- --in-process
run_and_check multi-process --multi-process -- --run-id "$RUN_ID"

# Ice over 30..40 s: the estimator diverges and re-initialises itself from the lidar (five
# times on the seed); the checker finds one row of /log/estimate per re-initialisation, with
# the position error before and after, and the fault's window on the whole-run time axes.
run_and_check ice -- --in-process --fault "ice@30..40:mu=0.2"

# A fault that starves the controller of estimates (each delayed by 40 control ticks for
# 4 s): the recording passes the same checks, and the controller's log has the stretch it
# braked for want of a fresh estimate, start and end.
run_and_check stale-estimate -- --in-process --fault "delay@20..24:topic=estimate,ticks=40"
braking="$("$PYTHON" - "$TMP/stale-estimate/recording.rrd" <<'BRAKING'
import sys
from rerun.experimental import RrdReader
store = RrdReader(sys.argv[1]).stream().collect()
table = store.reader(index="sim_time", contents=["/log/controller"]).to_arrow_table()
lines = [c[0] for c in table.column("/log/controller:TextLog:text").to_pylist() if c]
print(sum("braking to a stop" in l for l in lines), sum("moving on" in l for l in lines))
BRAKING
)"
read -r braked resumed <<<"$braking"
[ "$braked" -ge 1 ] && [ "$resumed" -ge 1 ] \
    || fail "the stale-estimate run's /log/controller should say when it braked and resumed (braked $braked, resumed $resumed)"
echo "test_recording: stale-estimate: /log/controller says it braked $braked time(s) and resumed $resumed"

# A node killed by a fault: the run fails with exit 3, and the recording it leaves (the
# killed node's part has no footer) still verifies and holds the run up to the kill: the
# killed estimator's data to the kill (it writes out its buffers first; its regular flushes
# come every 20 s), and the sim's truth at least to its regular flush at 20 s (told to stop,
# it flushes the rest too, unless the launcher's 1 s grace runs out on a loaded machine).
KILL_S=25
FLUSH_S=20
KILLED="$TMP/killed"
rc=0
timeout --kill-after=5 "$RUN_DEADLINE" "$BIN" run --out "$KILLED" --run-id "$RUN_ID-k" \
    --fault "kill@$KILL_S:node=estimator" >"$TMP/killed.log" 2>&1 || rc=$?
[ "$rc" -eq 3 ] || { cat "$TMP/killed.log" >&2; fail "a killed estimator must end the run with exit 3 (got $rc)"; }
[ -f "$KILLED/recording.rrd" ] || fail "the killed run left no recording.rrd"
"$ROOT/.venv/bin/rerun" rrd verify "$KILLED/recording.rrd" >"$TMP/killed.verify" 2>&1 \
    || { cat "$TMP/killed.verify" >&2; fail "rerun rrd verify fails on the killed run's recording"; }
last="$("$PYTHON" - "$KILLED/recording.rrd" <<'LAST'
import sys
from rerun.experimental import RrdReader
store = RrdReader(sys.argv[1]).stream().collect()
for entity in ("/world/robot/truth/position", "/world/robot/estimate/position"):
    t = store.reader(index="sim_time", contents=[entity]).to_arrow_table()
    times = t.column("sim_time").cast("int64").to_pylist()
    print(max(times) / 1e9 if times else -1, end=" ")
LAST
)"
read -r truth_s estimate_s <<<"$last"
"$PYTHON" -c "import sys; t, e, k, f = $truth_s, $estimate_s, $KILL_S, $FLUSH_S; sys.exit(0 if f - 0.5 <= t <= k + 1.0 and k - 0.5 <= e <= k + 0.1 else 1)" \
    || fail "the killed run's recording should reach the kill at $KILL_S s (last truth at $truth_s s, last estimate at $estimate_s s)"
echo "test_recording: killed: exit 3, rrd verify ok, truth recorded up to $truth_s s, the killed estimator up to $estimate_s s"

echo "test_recording: ok (recording checks: 5 runs)"
