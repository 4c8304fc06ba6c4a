#!/usr/bin/env bash
# System test of examples/python/pose_listener.py against a live multi-process run:
# the listener must attach to the run's `pose_estimate` service and print 20 poses with
# increasing ticks and finite numbers, and the run must still succeed.
#
#   bash tests/python/test_pose_listener.sh
#
# Env: BIKELOOP_BIN (default: $CARGO_TARGET_DIR/debug/bikeloop, else target/debug/bikeloop,
# relative to the repo root), PYTHON (default: .venv/bin/python; scripts/install-python.sh
# creates it when missing).
#
# With `bikeloop run --realtime --speed 5` (~15 s) the run starts first and the listener
# attaches to the live services. A binary without --realtime finishes in a few seconds,
# so the listener starts first and waits for the services to appear.
set -euo pipefail
source "$(dirname "$0")/common.sh"

COUNT=20
LISTENER_TIMEOUT=30
RUN_DEADLINE=120

use_python "import iceoryx2"

RUN_ID="pytest-$$-$(date +%s)"          # unique: no other run shares its shared memory
TMP="$(mktemp -d "${TMPDIR:-/tmp}/bikeloop-pytest.XXXXXX")"
OUT="$TMP/out"
RUN_PID=""
LISTENER_PID=""

# Kills what this script started (by pid; the launcher's nodes die with it), removes
# the temp dir and whatever the run id left in shared memory.
cleanup() {
    local pid
    for pid in $LISTENER_PID $RUN_PID; do
        if kill -0 "$pid" 2>/dev/null; then
            kill -TERM "$pid" 2>/dev/null || true
        fi
    done
    for pid in $LISTENER_PID $RUN_PID; do
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$pid" 2>/dev/null || true
    done
    rm -rf "$TMP"
    reap_run "$RUN_ID"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

start_run() {
    timeout --kill-after=5 "$RUN_DEADLINE" "$BIN" run --run-id "$RUN_ID" --out "$OUT" --no-record \
        "$@" >"$TMP/run.out" 2>"$TMP/run.err" &
    RUN_PID=$!
}

start_listener() {
    "$PYTHON" -u examples/python/pose_listener.py --run-id "$RUN_ID" \
        --count "$COUNT" --timeout "$LISTENER_TIMEOUT" >"$TMP/listener.out" 2>"$TMP/listener.err" &
    LISTENER_PID=$!
}

show_logs() {
    local f
    for f in listener.out listener.err run.out run.err; do
        [ -s "$TMP/$f" ] && { echo "--- $f"; tail -n 30 "$TMP/$f"; }
    done >&2
    return 0
}

if "$BIN" run --help 2>/dev/null | grep -q -- '--realtime'; then
    MODE="realtime --speed 5"
    start_run --realtime --speed 5
    start_listener
else
    MODE="lockstep (this binary has no --realtime; listener first)"
    start_listener
    # Start the run once the listener is up and waiting for the services.
    for _ in $(seq 100); do
        grep -q 'waiting for service' "$TMP/listener.err" 2>/dev/null && break
        kill -0 "$LISTENER_PID" 2>/dev/null || break
        sleep 0.1
    done
    start_run
fi
echo "test_pose_listener: run $RUN_ID, mode: $MODE"

# wait_for NAME PID WHAT: waits for PID and fails, showing the logs, unless it exits 0.
wait_for() {
    local rc=0
    wait "$2" || rc=$?
    if [ "$rc" -ne 0 ]; then
        show_logs
        fail "$1 exited with $rc$3"
    fi
}

# Wait for the listener, but fail at once if the run fails first.
run_rc=""
while kill -0 "$LISTENER_PID" 2>/dev/null; do
    if [ -z "$run_rc" ] && ! kill -0 "$RUN_PID" 2>/dev/null; then
        run_rc=0
        wait_for "bikeloop run" "$RUN_PID" " before the listener was done"
        RUN_PID=""
    fi
    sleep 0.1
done
wait_for "the listener" "$LISTENER_PID" ""
LISTENER_PID=""

# 20 lines of the documented format, strictly increasing ticks, finite numbers.
if ! check="$("$PYTHON" - "$TMP/listener.out" "$COUNT" <<'EOF'
import math, re, sys
path, count = sys.argv[1], int(sys.argv[2])
line_re = re.compile(r"tick=(\d+) t=(\S+) x=(\S+) y=(\S+) heading=(\S+) sigma_x=(\S+)")
lines = open(path).read().splitlines()
if len(lines) != count:
    sys.exit(f"expected {count} lines, got {len(lines)}")
last_tick = None
for n, line in enumerate(lines, 1):
    m = line_re.fullmatch(line)
    if not m:
        sys.exit(f"line {n} has the wrong format: {line!r}")
    tick = int(m.group(1))
    try:
        values = [float(v) for v in m.groups()[1:]]
    except ValueError:
        sys.exit(f"line {n} has a non-number: {line!r}")
    if not all(math.isfinite(v) for v in values):
        sys.exit(f"line {n} has a non-finite number: {line!r}")
    if last_tick is not None and tick <= last_tick:
        sys.exit(f"line {n}: tick {tick} does not increase (previous {last_tick})")
    last_tick = tick
print(f"{count} poses, ticks {lines[0].split()[0][5:]}..{last_tick}")
EOF
)"; then
    show_logs
    fail "bad listener output"
fi

if [ -z "$run_rc" ]; then
    wait_for "bikeloop run" "$RUN_PID" " (124 = killed after ${RUN_DEADLINE} s)"
    RUN_PID=""
fi
[ -f "$OUT/summary.json" ] || { show_logs; fail "the run wrote no $OUT/summary.json"; }

echo "test_pose_listener: ok ($check)"
