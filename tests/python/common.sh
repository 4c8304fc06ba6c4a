# Sourced by the system-test scripts beside it (`source "$(dirname "$0")/common.sh"`). It
# moves to the repository root and gives them:
# - TEST_NAME: the script's name, the prefix of its messages;
# - fail MESSAGE: print "TEST_NAME: FAIL: MESSAGE" to stderr and exit 1;
# - BIN: the bikeloop binary, from BIKELOOP_BIN (default: $CARGO_TARGET_DIR/debug/bikeloop,
#   else target/debug/bikeloop, relative to the repo root);
# - use_python IMPORTS: PYTHON (default: .venv/bin/python, made by
#   scripts/install-python.sh when it cannot run IMPORTS), failing if it still cannot;
# - reap_run RUN_ID: remove what a run left in shared memory, even a killed one.

cd "$(dirname "$0")/../.."
ROOT="$(pwd)"
TEST_NAME="$(basename "$0" .sh)"

fail() {
    echo "$TEST_NAME: FAIL: $*" >&2
    exit 1
}

BIN="${BIKELOOP_BIN:-${CARGO_TARGET_DIR:-target}/debug/bikeloop}"
case "$BIN" in /*) ;; *) BIN="$ROOT/$BIN" ;; esac
[ -x "$BIN" ] || fail "bikeloop binary not found at $BIN (build it, or set BIKELOOP_BIN)"

use_python() {
    local imports="$1"
    if [ -z "${PYTHON:-}" ]; then
        PYTHON="$ROOT/.venv/bin/python"
        "$PYTHON" -c "$imports" >/dev/null 2>&1 || bash scripts/install-python.sh
    fi
    "$PYTHON" -c "$imports" >/dev/null 2>&1 \
        || fail "$PYTHON cannot run \`$imports\` (run scripts/install-python.sh)"
}

reap_run() {
    local run_id="$1"
    # A killed run leaves its node files behind: creating an iceoryx2 node under the
    # run's prefix removes the resources of its dead nodes (iceoryx2's default).
    if compgen -G "/dev/shm/bikeloop-$(id -u)/nodes/bikeloop_${run_id}_*" >/dev/null; then
        "$PYTHON" - "$run_id" >/dev/null 2>&1 <<'REAP' || true
import sys, iceoryx2 as iox2
iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
config = iox2.config.default()
config.global_cfg.prefix = iox2.FileName.new(f"bikeloop_{sys.argv[1]}_")
config.global_cfg.root_path = iox2.Path.new(f"/dev/shm/bikeloop-{__import__('os').getuid()}/")
iox2.NodeBuilder.new().config(config).create(iox2.ServiceType.Ipc).try_cleanup_dead_nodes()
REAP
    fi
    # Each prefix leaves a small global_mgmt segment behind even after a clean exit.
    rm -f /dev/shm/bikeloop_"$run_id"_* 2>/dev/null || true
}
