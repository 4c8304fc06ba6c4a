#!/usr/bin/env bash
# Installs everything bikeloop's build and tests need on a fresh Debian machine with a
# Rust toolchain. Idempotent: safe to run again. Called by the README and by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."

need_rust_component() {
    rustup component list --installed 2>/dev/null | grep -q "^$1" || rustup component add "$1"
}

if ! command -v cargo >/dev/null 2>&1; then
    echo "install.sh: cargo not found; install Rust (rustup) first" >&2
    exit 1
fi
if command -v rustup >/dev/null 2>&1; then
    need_rust_component rustfmt
    need_rust_component clippy
fi

# The real-data replay test reads ../shared/data/mrclam2_robot1.mat beside the clone.
if [ ! -f ../shared/data/mrclam2_robot1.mat ]; then
    echo "install.sh: warning: ../shared/data/mrclam2_robot1.mat is missing; the real-data replay test will fail" >&2
fi
# The Python example (examples/python/), the recording checks and the Rerun viewer: a venv
# with iceoryx2==0.10.0, rerun-sdk==0.36.3, datafusion and pandas (scripts/install-python.sh).
# Headless screenshots need Mesa's software Vulkan too: scripts/screenshot.sh installs it
# with apt when you first use it (the tests do not need it).
bash scripts/install-python.sh

echo "install.sh: ok"
