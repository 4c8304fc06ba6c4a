#!/usr/bin/env bash
# Installs what the Python example (examples/python/) and its test need: a virtual
# environment `.venv` in the repo root with the PyPI package iceoryx2 at the exact version
# the Rust side uses (0.10.0; a different version fails to open the services).
# Idempotent: creates the venv only if missing, installs only if the version differs.
# Called by scripts/install.sh.
set -euo pipefail
cd "$(dirname "$0")/.."

ICEORYX2_VERSION=0.10.0
VENV=.venv
PYTHON="$VENV/bin/python"

if ! command -v python3 >/dev/null 2>&1; then
    echo "install-python.sh: python3 not found; install Python 3.8+ first" >&2
    exit 1
fi

if [ -x "$PYTHON" ]; then
    echo "install-python.sh: $VENV exists"
else
    echo "install-python.sh: creating $VENV (python3 -m venv)"
    python3 -m venv "$VENV"
fi

installed="$("$PYTHON" -m pip show iceoryx2 2>/dev/null | sed -n 's/^Version: //p' || true)"
if [ "$installed" = "$ICEORYX2_VERSION" ]; then
    echo "install-python.sh: iceoryx2==$ICEORYX2_VERSION already installed in $VENV"
else
    if [ -n "$installed" ]; then
        echo "install-python.sh: replacing iceoryx2 $installed with $ICEORYX2_VERSION in $VENV"
    else
        echo "install-python.sh: installing iceoryx2==$ICEORYX2_VERSION into $VENV"
    fi
    "$PYTHON" -m pip install --quiet --disable-pip-version-check "iceoryx2==$ICEORYX2_VERSION"
fi
echo "install-python.sh: ok ($("$PYTHON" --version))"
