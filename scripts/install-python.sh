#!/usr/bin/env bash
# Installs what the Python examples and nodes (examples/python/, python/bikeloop), the
# recording checks (tests/python/) and the headless screenshots (scripts/screenshot.sh)
# need: a virtual environment `.venv` in the repo root with these PyPI packages at exact
# versions, and the bikeloop package from python/ (editable):
#   iceoryx2==0.10.0    the version the Rust side uses (a different one fails to open the services)
#   rerun-sdk==0.36.3   the Rust side's rerun version; ships the `rerun` CLI and viewer
#   datafusion==54.0.0  rerun-sdk 0.36.3's `datafusion` extra (reading recordings back)
#   pandas==2.3.3       that extra's other half (it asks for pandas>=2; 2.3.3 supports Python 3.9-3.14)
# Idempotent: creates the venv only if missing, installs only the packages whose version
# differs, and turns off rerun's analytics (quietly) every time.
# Called by scripts/install.sh.
set -euo pipefail
cd "$(dirname "$0")/.."

ICEORYX2_VERSION=0.10.0
RERUN_VERSION=0.36.3
DATAFUSION_VERSION=54.0.0
PANDAS_VERSION=2.3.3
PACKAGES=(
    "iceoryx2==$ICEORYX2_VERSION"
    "rerun-sdk==$RERUN_VERSION"
    "datafusion==$DATAFUSION_VERSION"
    "pandas==$PANDAS_VERSION"
)
VENV=.venv
PYTHON="$VENV/bin/python"

if ! command -v python3 >/dev/null 2>&1; then
    echo "install-python.sh: python3 not found; install Python 3.10+ first" >&2
    exit 1
fi

if [ -x "$PYTHON" ]; then
    echo "install-python.sh: $VENV exists"
else
    echo "install-python.sh: creating $VENV (python3 -m venv)"
    python3 -m venv "$VENV"
fi

# Collects the packages whose installed version differs, then installs them in one pip
# call so that pip resolves their dependencies together.
missing=()
for spec in "${PACKAGES[@]}"; do
    name="${spec%%==*}"
    version="${spec#*==}"
    installed="$("$PYTHON" -m pip show "$name" 2>/dev/null | sed -n 's/^Version: //p' || true)"
    if [ "$installed" = "$version" ]; then
        echo "install-python.sh: $spec already installed in $VENV"
    else
        if [ -n "$installed" ]; then
            echo "install-python.sh: replacing $name $installed with $version in $VENV"
        else
            echo "install-python.sh: installing $spec into $VENV"
        fi
        missing+=("$spec")
    fi
done
if [ "${#missing[@]}" -gt 0 ]; then
    "$PYTHON" -m pip install --quiet --disable-pip-version-check "${missing[@]}"
fi

# The bikeloop package (python/bikeloop: write your own node in Python), editable, so the
# venv always has this checkout's version of it.
if ! "$PYTHON" -c "import bikeloop, sys; sys.exit(0 if bikeloop.__file__.startswith('$PWD/python/') else 1)" >/dev/null 2>&1; then
    echo "install-python.sh: installing python/ (the bikeloop package) into $VENV, editable"
    "$PYTHON" -m pip install --quiet --disable-pip-version-check --no-deps -e python/
fi

# The first `rerun` run would print an analytics banner; the setting lives in the user's
# config folder, so set it every time (it is quick and harmless when already off).
"$VENV/bin/rerun" analytics disable >/dev/null 2>&1 \
    || echo "install-python.sh: warning: 'rerun analytics disable' failed" >&2
echo "install-python.sh: ok ($("$PYTHON" --version), rerun-sdk $RERUN_VERSION)"
