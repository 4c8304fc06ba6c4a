#!/usr/bin/env bash
# The test command: installs what the tests need, then runs the whole test suite.
# Extra arguments go to `cargo test` (e.g. `scripts/test.sh -p estimator`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
if [ "$#" -eq 0 ]; then
    set -- --workspace
fi
cargo test --locked "$@"
