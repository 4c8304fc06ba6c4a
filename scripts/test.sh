#!/usr/bin/env bash
# The test command: installs what the tests need, then runs the whole test suite in the
# release profile (the one `cargo run --release` builds, so a newcomer compiles the
# dependency tree once, and the system tests' missions run at full speed).
# Extra arguments go to `cargo test` (e.g. `scripts/test.sh -p estimator`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
if [ "$#" -eq 0 ]; then
    set -- --workspace
fi
cargo test --release --locked "$@"
