#!/usr/bin/env bash
# Takes a screenshot of a Rerun recording without a display:
#
#   bash scripts/screenshot.sh RECORDING.rrd OUT.png
#
# Runs the viewer of the venv's rerun-sdk (scripts/install-python.sh) in its headless mode
# (an offscreen harness, no X server) on Mesa's software Vulkan driver (lavapipe), and writes
# a 2560x1440 PNG (1280x720 points at 2 pixels per point). Installs the Debian packages it
# needs with apt-get when they are missing: mesa-vulkan-drivers (lavapipe) and libvulkan1
# (the Vulkan loader). Mesa's software OpenGL does not work for this (the viewer panics).
# The startup notification toasts show in the top-right corner of the picture.
set -euo pipefail
CALLER="$(pwd)"
cd "$(dirname "$0")/.."
ROOT="$(pwd)"

APT_PACKAGES=(mesa-vulkan-drivers libvulkan1)
WINDOW_SIZE=1280x720   # the default (1920x1080) fails on lavapipe (wgpu validation errors)
RERUN="$ROOT/.venv/bin/rerun"
TIMEOUT_S=120

if [ "$#" -ne 2 ]; then
    echo "usage: scripts/screenshot.sh RECORDING.rrd OUT.png" >&2
    exit 2
fi
RECORDING="$1"
OUT="$2"
# The arguments are relative to the caller's folder, not the repo root.
case "$RECORDING" in /*) ;; *) RECORDING="$CALLER/$RECORDING" ;; esac
case "$OUT" in /*) ;; *) OUT="$CALLER/$OUT" ;; esac

if [ ! -x "$RERUN" ]; then
    echo "screenshot.sh: $RERUN not found; run scripts/install.sh (it makes the venv with rerun-sdk)" >&2
    exit 1
fi
if [ ! -f "$RECORDING" ]; then
    echo "screenshot.sh: recording $RECORDING not found" >&2
    exit 1
fi

missing=()
for package in "${APT_PACKAGES[@]}"; do
    dpkg -s "$package" >/dev/null 2>&1 || missing+=("$package")
done
if [ "${#missing[@]}" -gt 0 ]; then
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then
        if ! command -v sudo >/dev/null 2>&1; then
            echo "screenshot.sh: needs the Debian packages ${missing[*]}; install them as root" >&2
            exit 1
        fi
        SUDO=sudo
    fi
    echo "screenshot.sh: installing ${missing[*]} (apt-get)"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >/dev/null
fi

mkdir -p "$(dirname "$OUT")"
rm -f "$OUT"
LOG="$(mktemp "${TMPDIR:-/tmp}/screenshot.XXXXXX.log")"
trap 'rm -f "$LOG"' EXIT
# --port auto: never hand the file to a viewer that already listens on 9876;
# --bind 127.0.0.1: the viewer's gRPC server is not reachable from outside.
rc=0
WGPU_BACKEND=vulkan timeout --kill-after=5 "$TIMEOUT_S" "$RERUN" --headless \
    --port auto --bind 127.0.0.1 --window-size "$WINDOW_SIZE" \
    --screenshot-to "$OUT" "$RECORDING" >"$LOG" 2>&1 || rc=$?
if [ "$rc" -ne 0 ] || [ ! -s "$OUT" ]; then
    tail -n 40 "$LOG" >&2
    echo "screenshot.sh: rerun --headless exited with $rc and wrote no $OUT" >&2
    exit 1
fi
echo "screenshot.sh: ok ($OUT)"
