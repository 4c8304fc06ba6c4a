#!/usr/bin/env bash
# Regenerates the README's tables of deterministic figures from the release binary
# (scripts/figures.py says how they are marked), then the pictures of recordings in the
# README and docs/recording.md (scripts/pictures.py, with scripts/screenshot.sh); `--check`
# compares the tables instead and exits 1 with a diff when one is stale (pictures are looked
# at, not compared). Builds the binary first unless BIKELOOP_BIN is set.
#   bash scripts/figures.sh            # write README.md, docs/carrot-study.svg, docs/gallery/, docs/*.png
#   bash scripts/figures.sh --check    # what the system test `readme_figures` runs
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${BIKELOOP_BIN:-}" ]; then
    cargo build --release --locked --bin bikeloop
    BIKELOOP_BIN="${CARGO_TARGET_DIR:-target}/release/bikeloop"
fi
PYTHON=python3
[ -x .venv/bin/python ] && PYTHON=.venv/bin/python
"$PYTHON" scripts/figures.py --bin "$BIKELOOP_BIN" "$@"
case " $* " in
    *" --check "*) ;;
    *) .venv/bin/python scripts/pictures.py --bin "$BIKELOOP_BIN" ;;
esac
