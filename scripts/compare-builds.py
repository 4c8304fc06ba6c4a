"""How far two builds of bikeloop differ on the missions the README's figures come from.

A change to the physics' numerics (rapier's stepping, the wheel solve) is a deliberate choice
that must be measured against the build before it (issue 16). This runs both binaries on the
seed mission, on scenarios/slip-wp1.toml and on every fault of the README's fault table
(`FAULTS` in scripts/figures.py), in process and without recording, each with its scenario's
own seed and control law, and prints per mission: the two logs' lengths, the largest
difference of the true position and heading over the rows both logs have, and which
summary.json figures differ and by how much (wall times and the trajectory hash left out).
Counts (updates, gated, re-plans, ...) that differ are listed by name. The README's sweeps
(other seeds, the other control law) are not run: regenerate the figures for those.

Usage: compare-builds.py OLD_BINARY NEW_BINARY
Exits 0 after printing; it judges nothing.
"""

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
from figures import FAULTS  # noqa: E402

MISSIONS = [("seed mission", []), ("scenarios/slip-wp1.toml", [os.path.join(ROOT, "scenarios", "slip-wp1.toml")])]
MISSIONS += [(f"--fault {spec}", ["--fault", spec]) for spec in FAULTS]
UNTIMED = ("wall_time", "real_time", "trajectory_hash")


def run(binary, args, out):
    shutil.rmtree(out, ignore_errors=True)
    subprocess.run([binary, "run", "--in-process", "--no-record", "--out", out, *args],
                   check=True, capture_output=True)
    with open(os.path.join(out, "summary.json")) as file:
        summary = json.load(file)
    with open(os.path.join(out, "log.csv")) as file:
        rows = [line.rstrip("\n").split(",") for line in file if not line.startswith("#")]
    header, rows = rows[0], [[float(x) for x in row] for row in rows[1:]]
    return summary, header, rows


def leaves(value, path=""):
    if isinstance(value, dict):
        for key, inner in value.items():
            yield from leaves(inner, f"{path}.{key}" if path else key)
    elif isinstance(value, list):
        for index, inner in enumerate(value):
            yield from leaves(inner, f"{path}[{index}]")
    else:
        yield path, value


def compare(old, new, args, scratch):
    old_summary, header, old_rows = run(old, args, os.path.join(scratch, "old"))
    new_summary, _, new_rows = run(new, args, os.path.join(scratch, "new"))
    x, y, heading = (header.index(name) for name in ("x_true", "y_true", "th_true"))
    pairs = list(zip(old_rows, new_rows))
    position = max((math.hypot(a[x] - b[x], a[y] - b[y]) for a, b in pairs), default=math.nan)
    angle = max((abs(math.remainder(a[heading] - b[heading], math.tau)) for a, b in pairs),
                default=math.nan)
    lengths = f"{len(old_rows)} / {len(new_rows)}" + ("" if len(old_rows) == len(new_rows) else " (differ)")
    new_leaves = dict(leaves(new_summary))
    relative, counts = [], []
    for key, value in leaves(old_summary):
        other = new_leaves.get(key)
        if value == other or any(word in key for word in UNTIMED):
            continue
        if isinstance(value, float) and isinstance(other, float):
            relative.append((abs(value - other) / max(abs(value), abs(other)), key, value, other))
        else:
            counts.append(f"{key}: {value} -> {other}")
    relative.sort(reverse=True)
    largest = "none" if not relative else "{:.1e} ({}: {:.6g} -> {:.6g})".format(*relative[0])
    return (f"| {lengths} | {position:.1e} | {angle:.1e} | "
            f"{len(relative)}, largest {largest} | {'; '.join(counts) or 'none'} |")


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    old, new = sys.argv[1:]
    print("| mission | log rows old / new | max Δ true position [m] | max Δ true heading [rad] "
          "| summary figures that differ, largest relative difference | counts that differ |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as scratch:
        for name, args in MISSIONS:
            print(f"| {name} {compare(old, new, args, scratch)}", flush=True)


if __name__ == "__main__":
    main()
