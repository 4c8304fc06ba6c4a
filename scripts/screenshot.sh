#!/usr/bin/env bash
# Takes a picture of a Rerun recording as it opens, without a display:
#
#   bash scripts/screenshot.sh RECORDING.rrd OUT.png [--at SECONDS] [--size WxH]
#
# Starts the venv's viewer (rerun-sdk, scripts/install-python.sh) headless (an offscreen
# harness, no X server) on Mesa's software Vulkan driver (lavapipe), with a gRPC port of its
# own on 127.0.0.1, waits until its start-up notifications have faded, and asks it for the
# picture over that port (rerun.experimental.ViewerClient): the picture shows the recording's
# own layout and nothing over it. The default size is 1920x1080.
#
# --at SECONDS pictures the recording at that sim time: the viewer is given the recording up
# to then (scripts/cut_recording.py; the layout opens with the time cursor at the end of the
# data), so the world shows the robot there and the plots the run up to that moment.
#
# Installs the Debian packages it needs with apt-get when they are missing:
# mesa-vulkan-drivers (lavapipe) and libvulkan1 (the Vulkan loader). Mesa's software OpenGL
# does not work for this (the viewer panics).
set -euo pipefail
CALLER="$(pwd)"
cd "$(dirname "$0")/.."
ROOT="$(pwd)"

APT_PACKAGES=(mesa-vulkan-drivers libvulkan1)
SIZE=1920x1080
RERUN="$ROOT/.venv/bin/rerun"
PYTHON="$ROOT/.venv/bin/python"
START_TIMEOUT_S=60
# The viewer's start-up notifications (software renderer, gRPC port, loading) fade after
# about 10 s; a picture taken sooner has them over the plots.
TOASTS_S=12
PICTURE_TIMEOUT_S=120

usage() {
    echo "usage: scripts/screenshot.sh RECORDING.rrd OUT.png [--at SECONDS] [--size WxH]" >&2
    exit 2
}
[ "$#" -ge 2 ] || usage
RECORDING="$1"
OUT="$2"
shift 2
AT=""
while [ "$#" -gt 0 ]; do
    case "$1" in
        --at) [ "$#" -ge 2 ] || usage; AT="$2"; shift 2 ;;
        --size) [ "$#" -ge 2 ] || usage; SIZE="$2"; shift 2 ;;
        *) usage ;;
    esac
done
# The arguments are relative to the caller's folder, not the repo root.
case "$RECORDING" in /*) ;; *) RECORDING="$CALLER/$RECORDING" ;; esac
case "$OUT" in /*) ;; *) OUT="$CALLER/$OUT" ;; esac

if [ ! -x "$RERUN" ] || [ ! -x "$PYTHON" ]; then
    echo "screenshot.sh: $RERUN not found; run scripts/install.sh (it makes the venv with rerun-sdk)" >&2
    exit 1
fi
if [ ! -f "$RECORDING" ]; then
    echo "screenshot.sh: recording $RECORDING not found" >&2
    exit 1
fi
if [ -n "$AT" ] && ! [[ "$AT" =~ ^[0-9]+([.][0-9]+)?$ ]]; then
    echo "screenshot.sh: --at wants a sim time in seconds (e.g. 42.5), got '$AT'" >&2
    exit 2
fi
if ! [[ "$SIZE" =~ ^[0-9]+x[0-9]+$ ]]; then
    echo "screenshot.sh: --size wants WIDTHxHEIGHT (e.g. 1920x1080), got '$SIZE'" >&2
    exit 2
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

WORK="$(mktemp -d "${TMPDIR:-/tmp}/screenshot.XXXXXX")"
VIEWER_PID=""
cleanup() {
    # The venv's `rerun` starts the real viewer as its child: end the whole group it leads.
    if [ -n "$VIEWER_PID" ]; then
        kill -TERM -- "-$VIEWER_PID" 2>/dev/null || true
        wait "$VIEWER_PID" 2>/dev/null || true
    fi
    rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

SHOWN="$RECORDING"
if [ -n "$AT" ]; then
    SHOWN="$WORK/at.rrd"
    "$PYTHON" scripts/cut_recording.py "$RECORDING" "$AT" "$SHOWN"
fi

# A port that was free a moment ago, on the loopback only.
PORT="$("$PYTHON" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
LOG="$WORK/viewer.log"
WGPU_BACKEND=vulkan setsid "$RERUN" --headless --port "$PORT" --bind 127.0.0.1 \
    --window-size "$SIZE" "$SHOWN" >"$LOG" 2>&1 &
VIEWER_PID=$!

"$PYTHON" - "$PORT" "$OUT" "$START_TIMEOUT_S" "$TOASTS_S" "$PICTURE_TIMEOUT_S" "$VIEWER_PID" "$WORK" <<'PICTURE' || { tail -n 40 "$LOG" >&2; echo "screenshot.sh: no picture of $RECORDING" >&2; exit 1; }
import os, shutil, socket, sys, threading, time
port, out, start_timeout, toasts, picture_timeout, pid, work = sys.argv[1:]
deadline = time.monotonic() + float(start_timeout)
while True:
    try:
        socket.create_connection(("127.0.0.1", int(port)), timeout=1).close()
        break
    except OSError:
        if time.monotonic() > deadline:
            sys.exit(f"screenshot.sh: the viewer did not listen on port {port} within {start_timeout} s")
        try:
            os.kill(int(pid), 0)
        except OSError:
            sys.exit("screenshot.sh: the viewer exited")
        time.sleep(0.2)
time.sleep(float(toasts))
from rerun.experimental import ViewerClient
# The picture is written by this process; give up rather than hang on a wedged viewer.
threading.Timer(float(picture_timeout), lambda: os._exit(3)).start()
# The viewer writes the picture into the work folder (removed at exit): it may write the file
# again after the call returns, which beside OUT left a stray `.partial.png` behind.
tmp = os.path.join(work, "picture.png")
ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy").save_screenshot(tmp)
# The viewer may still be writing the file when the call returns: wait for a whole PNG (it
# ends with the IEND chunk) before it gets its name.
deadline = time.monotonic() + float(picture_timeout)
while True:
    try:
        with open(tmp, "rb") as f:
            f.seek(-12, os.SEEK_END)
            if f.read(12)[4:8] == b"IEND":
                break
    except OSError:
        pass
    if time.monotonic() > deadline:
        sys.exit("screenshot.sh: the viewer wrote no whole picture")
    time.sleep(0.1)
partial = out + ".partial"
shutil.copyfile(tmp, partial)
os.replace(partial, out)
os._exit(0)
PICTURE
echo "screenshot.sh: ok ($OUT)"
