#!/usr/bin/env bash
# Regenerates the README's tables of deterministic figures from the release binary
# (scripts/figures.py says how they are marked); `--check` compares instead and exits 1
# with a diff when a table is stale. Builds the binary first unless BIKELOOP_BIN is set.
#   bash scripts/figures.sh            # write README.md (and docs/carrot-study.svg, docs/gallery/)
#   bash scripts/figures.sh --check    # what the system test `readme_figures` runs
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${BIKELOOP_BIN:-}" ]; then
    cargo build --release --locked --bin bikeloop
    BIKELOOP_BIN="${CARGO_TARGET_DIR:-target}/release/bikeloop"
fi
PYTHON=python3
[ -x .venv/bin/python ] && PYTHON=.venv/bin/python
exec "$PYTHON" scripts/figures.py --bin "$BIKELOOP_BIN" "$@"
