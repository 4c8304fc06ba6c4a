"""Checks the Rerun recording of a `bikeloop replay` against the replay's JSON report.

    .venv/bin/python tests/python/check_replay_recording.py RECORDING.rrd REPORT.json
    .venv/bin/python tests/python/check_replay_recording.py --tune RECORDING.rrd

Reads the file with rerun-sdk==0.36.3 (the helpers of check_recording.py) and checks:

  1. `rerun rrd verify` passes.
  2. Exactly one recording, application id `bikeloop`, recording id `bikeloop-replay-...`,
     and a blueprint store (the replay's own layout).
  3. `/plots/nis` has rows of 4 scalars (running mean, the band's bounds, the consistent
     mean under the gate) with lower <= consistent mean <= upper in every row, and the
     consistent mean is the gate's: 2 without a rejection threshold, below 2 under a hard
     gate (report["gate"] a probability).
  4. `/plots/nees` has rows of 3 scalars (NEES and its band), one per sample with truth.
  5. For every landmark j, the last row of `/plots/gated/Lj` (gated so far, inflated so
     far) equals report["gated_per_landmark"][j] and report["inflated_per_landmark"][j].
  6. `/log/replay` has its summary line, the line that says what NEES and NIS mean together
     when they disagree (report["consistency"]), and one line per divergence, refused fix,
     re-initialisation and stand-down of the estimator (report["events"]).

With --tune (the recording of `bikeloop tune --recording`, no report): checks 1 and 2 (the
recording id `bikeloop-tune-...`), that `/plots/before/error/{x,y,heading}` and
`/plots/error/{x,y,heading}` (3 scalars a row) are logged at the same ticks, that both NEES
series exist, and that `/log/tune` holds the before and the after summary.

Prints `ok (...)` or `FAIL` lines (exit 1); exit 2 on bad usage or an unreadable report.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import check_recording as base  # noqa: E402

NIS = "/plots/nis"
NEES = "/plots/nees"
GATED = "/plots/gated/L{}"
REPLAY_LOG = "/log/replay"
TUNE_LOG = "/log/tune"
RECORDING_PREFIX = "bikeloop-replay-"
TUNE_PREFIX = "bikeloop-tune-"


def main() -> int:
    if len(sys.argv) == 3 and sys.argv[1] == "--tune":
        return report_outcome(lambda: check_tune(sys.argv[2]))
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    recording, report_path = sys.argv[1], sys.argv[2]
    try:
        report = json.loads(Path(report_path).read_text())
    except (OSError, ValueError) as err:
        print(f"check_replay_recording: cannot read {report_path}: {err}", file=sys.stderr)
        return 2

    def checks() -> list[str]:
        figures = [base.check_verify(recording)]
        store = stores(recording, RECORDING_PREFIX)
        figures.append(check_nis(store, report))
        figures.append(check_nees(store))
        figures.append(check_gated(store, report))
        lines = 1 + (1 if report.get("consistency") else 0) + len(report.get("events", []))
        figures.append(check_log(store, REPLAY_LOG, lines))
        return figures

    return report_outcome(checks)


def report_outcome(checks) -> int:
    try:
        figures = checks()
    except base.CheckFailed as err:
        print(f"check_replay_recording: FAIL: {err}", file=sys.stderr)
        return 1
    print(f"ok ({'; '.join(figures)})")
    return 0


def check_tune(recording: str) -> list[str]:
    figures = [base.check_verify(recording)]
    store = stores(recording, TUNE_PREFIX)
    for axis in ("x", "y", "heading"):
        after = base.read_scalars(store, f"/plots/error/{axis}", 3)
        before = base.read_scalars(store, f"/plots/before/error/{axis}", 3)
        if after["ticks"] != before["ticks"]:
            raise base.CheckFailed(
                f"/plots/error/{axis} and /plots/before/error/{axis} are logged at different ticks "
                f"({len(after['ticks'])} vs {len(before['ticks'])} rows)"
            )
    figures.append(f"before and after errors at the same {len(after['ticks'])} samples")
    figures.append(f"{len(rows(store, NEES, 3))} NEES rows after, {len(rows(store, '/plots/before/nees', 3))} before")
    figures.append(check_log(store, TUNE_LOG, 2))
    return figures


def stores(recording: str, prefix: str):
    from rerun.experimental import RrdReader

    reader = RrdReader(recording)
    recordings = reader.recordings()
    if len(recordings) != 1:
        raise base.CheckFailed(f"expected exactly one recording, found {len(recordings)}")
    entry = recordings[0]
    if entry.application_id != base.APPLICATION_ID or not entry.recording_id.startswith(prefix):
        raise base.CheckFailed(
            f"recording {entry.application_id}/{entry.recording_id} is not {prefix}... of {base.APPLICATION_ID}"
        )
    if not [b for b in reader.blueprints() if b.application_id == base.APPLICATION_ID]:
        raise base.CheckFailed("no blueprint store")
    return reader.stream(store=entry).collect()


def rows(store, entity: str, width: int) -> list[list[float]]:
    column = f"{entity}:{base.SCALARS}"
    table = base.read_table(store, entity, column)
    out = []
    for row in table.to_pylist():
        cell = row[column]
        if len(cell) != width:
            raise base.CheckFailed(f"{entity} has {len(cell)} scalars at tick {row[base.TICK]}, expected {width}")
        out.append([float(v) for v in cell])
    if not out:
        raise base.CheckFailed(f"{entity} has no rows")
    return out


def series_names(store, entity: str) -> list[str]:
    """The names of `entity`'s plotted series (its static SeriesLines)."""
    table = store.reader(index=None, contents=[entity]).to_arrow_table().to_pylist()
    names = [row.get(f"{entity}:SeriesLines:names") for row in table]
    names = [n for n in names if n]
    if not names:
        raise base.CheckFailed(f"{entity} has no static SeriesLines names")
    return list(names[0])


def check_nis(store, report: dict) -> str:
    nis = rows(store, NIS, 4)
    names = series_names(store, NIS)
    if len(names) != 4:
        raise base.CheckFailed(f"{NIS} has 4 scalars a row but {len(names)} series names: {names}")
    for k, (_, low, high, consistent) in enumerate(nis):
        if not low <= consistent <= high:
            raise base.CheckFailed(f"{NIS} row {k}: consistent mean {consistent} outside [{low}, {high}]")
    consistent = nis[0][3]
    hard = isinstance(report.get("gate"), (int, float))
    if hard and not consistent < 2.0:
        raise base.CheckFailed(f"hard gate {report['gate']}, but the consistent mean is {consistent} (not truncated)")
    if report.get("gate") == "off" and consistent != 2.0:
        raise base.CheckFailed(f"no gate, but the consistent mean is {consistent}, not 2")
    return f"{len(nis)} NIS rows, consistent mean {consistent:.3f} inside every band"


def check_nees(store) -> str:
    return f"{len(rows(store, NEES, 3))} NEES rows"


def check_gated(store, report: dict) -> str:
    gated, inflated = report["gated_per_landmark"], report["inflated_per_landmark"]
    entities = store.schema().entity_paths()
    for j, (g, i) in enumerate(zip(gated, inflated), start=1):
        entity = GATED.format(j)
        if entity not in entities:
            if g == 0 and i == 0:
                continue  # a landmark never seen has no rows
            raise base.CheckFailed(f"no {entity}, but the report has {g} gated / {i} inflated for L{j}")
        last = rows(store, entity, 2)[-1]
        if last != [float(g), float(i)]:
            raise base.CheckFailed(f"{entity} ends at {last}, the report says gated {g}, inflated {i}")
    return f"gated per landmark = report ({sum(gated)} gated, {sum(inflated)} inflated)"


def check_log(store, entity: str, lines: int) -> str:
    if entity not in store.schema().entity_paths():
        raise base.CheckFailed(f"the recording has no entity {entity}")
    column = f"{entity}:{base.TEXT}"
    found = 0
    for chunk in store.stream():
        if chunk.entity_path == entity and not chunk.is_static:
            found += chunk.num_rows
    if found != lines:
        raise base.CheckFailed(f"{entity} has {found} rows, expected {lines} ({column})")
    return f"{entity}: {lines} line(s)"


if __name__ == "__main__":
    sys.exit(main())
