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
cd "$(dirname "$0")/../.."
ROOT="$(pwd)"

COUNT=20
LISTENER_TIMEOUT=30
RUN_DEADLINE=120

fail() {
    echo "test_pose_listener: FAIL: $*" >&2
    exit 1
}

BIN="${BIKELOOP_BIN:-${CARGO_TARGET_DIR:-target}/debug/bikeloop}"
case "$BIN" in /*) ;; *) BIN="$ROOT/$BIN" ;; esac
[ -x "$BIN" ] || fail "bikeloop binary not found at $BIN (build it, or set BIKELOOP_BIN)"

if [ -z "${PYTHON:-}" ]; then
    PYTHON="$ROOT/.venv/bin/python"
    "$PYTHON" -c 'import iceoryx2' >/dev/null 2>&1 || bash scripts/install-python.sh
fi
if ! "$PYTHON" -c 'import iceoryx2' >/dev/null 2>&1; then
    "$PYTHON" -c 'import iceoryx2' >/dev/null 2>&1 \
        || fail "$PYTHON cannot import iceoryx2 (run scripts/install-python.sh)"
fi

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
    # A killed run leaves its node files behind: creating an iceoryx2 node under the
    # run's prefix removes the resources of its dead nodes (iceoryx2's default).
    if compgen -G "/tmp/iceoryx2/nodes/bikeloop_${RUN_ID}_*" >/dev/null; then
        "$PYTHON" - "$RUN_ID" >/dev/null 2>&1 <<'REAP' || true
import sys, iceoryx2 as iox2
iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
config = iox2.config.default()
config.global_cfg.prefix = iox2.FileName.new(f"bikeloop_{sys.argv[1]}_")
iox2.NodeBuilder.new().config(config).create(iox2.ServiceType.Ipc).try_cleanup_dead_nodes()
REAP
    fi
    # Each prefix leaves a small global_mgmt segment behind even after a clean exit.
    rm -f /dev/shm/bikeloop_"$RUN_ID"_* 2>/dev/null || true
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

# Wait for the listener, but fail at once if the run fails first.
run_rc=""
while kill -0 "$LISTENER_PID" 2>/dev/null; do
    if [ -z "$run_rc" ] && ! kill -0 "$RUN_PID" 2>/dev/null; then
        run_rc=0
        wait "$RUN_PID" || run_rc=$?
        RUN_PID=""
        if [ "$run_rc" -ne 0 ]; then
            show_logs
            fail "bikeloop run exited with $run_rc before the listener was done"
        fi
    fi
    sleep 0.1
done
listener_rc=0
wait "$LISTENER_PID" || listener_rc=$?
LISTENER_PID=""
if [ "$listener_rc" -ne 0 ]; then
    show_logs
    fail "the listener exited with $listener_rc"
fi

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
    run_rc=0
    wait "$RUN_PID" || run_rc=$?
    RUN_PID=""
fi
if [ "$run_rc" -ne 0 ]; then
    show_logs
    fail "bikeloop run exited with $run_rc (124 = killed after ${RUN_DEADLINE} s)"
fi
[ -f "$OUT/summary.json" ] || { show_logs; fail "the run wrote no $OUT/summary.json"; }

echo "test_pose_listener: ok ($check)"
