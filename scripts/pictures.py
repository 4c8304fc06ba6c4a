"""Regenerates the pictures of recordings that README.md and docs/recording.md show.

    .venv/bin/python scripts/pictures.py --bin PATH/TO/bikeloop [--only NAME...]

Each picture is a run of the built-in seed mission (in process, recorded) pictured as its
recording opens, with scripts/screenshot.sh (1920x1080, toast-free), or at a chosen sim time
(--at). PICTURES says which runs and which files. scripts/figures.sh calls this after the
tables (not with --check: a picture is looked at, not compared byte for byte; the software
renderer's pixels are not an interface).
"""

import argparse
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# name -> (runs: [(folder, run flags)], what to picture, --at seconds or None, file in the repo).
# A picture of two runs is of their `bikeloop compare` recording.
PICTURES = {
    "seed": ([("seed", [])], None, "docs/seed-mission.png"),
    "ice": ([("ice", ["--fault", "ice@30..40:mu=0.2"])], None, "docs/recording-ice.png"),
    "ice-at-43s": ([("ice", ["--fault", "ice@30..40:mu=0.2"])], 43, "docs/recording-ice-at-43s.png"),
    "kidnap": ([("kidnap", ["--fault", "kidnap@30:dx_m=5"])], None, "docs/recording-kidnap.png"),
    "compare": (
        [("fault-free", []), ("ice", ["--fault", "ice@30..40:mu=0.2"])],
        None,
        "docs/recording-compare.png",
    ),
}


def call(args, **kwargs):
    done = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)
    if done.returncode != 0:
        sys.exit(f"pictures.py: `{' '.join(args)}` exited {done.returncode}:\n{done.stderr}")
    return done


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", required=True, help="the bikeloop binary")
    parser.add_argument("--only", nargs="*", choices=sorted(PICTURES), help="only these pictures")
    args = parser.parse_args()
    binary = os.path.abspath(args.bin)
    with tempfile.TemporaryDirectory() as scratch:
        recorded = {}
        for name in args.only or PICTURES:
            runs, at, target = PICTURES[name]
            for folder, flags in runs:
                if folder not in recorded:
                    out = os.path.join(scratch, folder)
                    call([binary, "run", "--in-process", "--out", out, *flags])
                    recorded[folder] = out
            if len(runs) == 1:
                recording = os.path.join(recorded[runs[0][0]], "recording.rrd")
            else:
                recording = os.path.join(scratch, f"{name}.rrd")
                call([binary, "compare", *[recorded[f] for f, _ in runs], "--out", recording,
                      "--labels", ",".join(f for f, _ in runs)])
            shot = ["bash", os.path.join(ROOT, "scripts", "screenshot.sh"), recording,
                    os.path.join(ROOT, target)]
            if at is not None:
                shot += ["--at", str(at)]
            call(shot)
            print(f"pictures.py: wrote {target}")


if __name__ == "__main__":
    main()
