"""Checks a bikeloop Rerun recording against the run's summary.json.

    .venv/bin/python tests/python/check_recording.py RECORDING.rrd SUMMARY.json [--multi-process]
        [--landmarks N]

Reads the file with the Python package rerun-sdk==0.36.3 (`rerun rrd verify` and
`rerun.experimental.RrdReader`; scripts/install-python.sh installs it) and checks:

  1. `rerun rrd verify` passes (footers included).
  2. Exactly one recording, application id `bikeloop`; its recording id is summary["run_id"]
     when the summary has one (multi-process), else it starts with `bikeloop-`; a blueprint
     store with the same application id exists.
  3. The recording has the timelines `tick` (int64) and `sim_time` (duration), and no
     `log_time` (the wall-clock timeline would make recordings of one seed differ).
  4. The error series (x, y, heading; one row per control tick of three scalars: the error,
     +3 sigma, -3 sigma) cover the whole run
     (more than 90 % of sim_time_s * 50 Hz rows, first and last sim_time at the run's ends)
     and their RMSE equals summary["estimator"]["rmse_*"] to 1e-9 relative.
  5. At every tick of the error series, estimate - truth of the logged positions (Points2D,
     one f32 point per row) equals the logged x and y errors to 1e-3 m.
  6. The static landmarks have N points (--landmarks, else summary["landmarks"], else N > 0)
     labelled L1..LN.
  7. max |cross-track error of the truth| equals summary["controller"]["cte_max_m"] to 1e-9
     relative (non-finite samples skipped, as the scorer does).
  8. With --multi-process: every node's text log (/log/<node>) has at least one row.
  9. The control effort recomputed from the sim's /plots/lateral_accel (its first series, v*omega of
     the command the sim applied, one row per control tick) equals
     summary["controller"]["control_effort"] (the integral of (v*omega)^2 dt) to 1e-6 relative
     (the recorded sim_time is whole nanoseconds).
 10. The layout shows the whole run: every time-series view of the blueprint has a time axis whose
     view range is unbounded at both ends (or covers 0..sim_time_s), so no part of the run is
     off screen when the recording opens.
 11. The observations inflated, gated and refused so far (/plots/observations, at each scan): the
     last row equals summary["estimator"]["inflated"], ["gated"] and ["rejected_invalid"].
 12. The odometry-scale state (/plots/odometry_scale: the scale, +3 sigma, -3 sigma) has rows over
     the run, each with the scale between its bounds, when the summary's scenario estimates it
     (any row present is checked; --no-odometry-scale skips the presence).
 13. /log/estimate has one "re-initialised" row per re-initialisation of the summary, each with the
     position error before and after; and the properties name the run: /__properties/scenario
     has the summary's scenario and seed, /__properties/summary the summary's RMSE x/y/heading
     and trajectory hash.

Prints `ok (...)` with the figures it checked, or `FAIL` lines naming what differs (exit 1).
Exit 2: bad usage or an unreadable summary. It does not check what the viewer shows
(scripts/screenshot.sh makes a picture) nor any entity beyond the ones named below.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

# ---- The recording's layout: every entity path, column and timeline name lives here. ----
APPLICATION_ID = "bikeloop"
IN_PROCESS_RECORDING_PREFIX = "bikeloop-"
TICK = "tick"  # int64 sequence timeline
SIM_TIME = "sim_time"  # duration timeline
FORBIDDEN_TIMELINE = "log_time"
# Each error entity has three series per row: the error, +3 sigma, -3 sigma.
ERROR_X = "/plots/error/x"
ERROR_Y = "/plots/error/y"
ERROR_HEADING = "/plots/error/heading"
ERROR_SERIES = 3
TRUTH_POSITION = "/world/robot/truth/position"
ESTIMATE_POSITION = "/world/robot/estimate/position"
LANDMARKS = "/world/landmarks"
CROSS_TRACK_TRUTH = "/plots/cross_track/truth"
LATERAL_ACCEL = "/plots/lateral_accel"  # v*omega applied, true speed*yaw rate
LATERAL_SERIES = 2
EFFORT_TOLERANCE = 1e-6
OBSERVATIONS = "/plots/observations"  # inflated, gated, refused so far
ODOMETRY_SCALE = "/plots/odometry_scale"  # scale, +3 sigma, -3 sigma
ESTIMATE_LOG = "/log/estimate"
PROPERTIES_SCENARIO = "/__properties/scenario"
PROPERTIES_SUMMARY = "/__properties/summary"
NODE_LOGS = ["/log/sim", "/log/estimator", "/log/planner", "/log/controller"]
SCALARS = "Scalars:scalars"
POSITIONS = "Points2D:positions"
LABELS = "Points2D:labels"
TEXT = "TextLog:text"

# ---- Tolerances and rates. ----
CONTROL_RATE_HZ = 50.0  # the seed's control_rate_hz: one error row per control tick
MIN_ROW_FRACTION = 0.9
RELATIVE_TOLERANCE = 1e-9
POSITION_TOLERANCE_M = 1e-3
RUN_END_TOLERANCE_S = 0.1  # first/last sim_time of the error series vs 0 and sim_time_s
VERIFY_TIMEOUT_S = 300


class CheckFailed(Exception):
    """One check found a difference; the message says what differs."""


def main() -> int:
    args = parse_args()
    try:
        summary = json.loads(Path(args.summary).read_text())
    except (OSError, ValueError) as err:
        print(f"check_recording: cannot read {args.summary}: {err}", file=sys.stderr)
        return 2
    if not Path(args.recording).is_file():
        print(f"check_recording: FAIL: {args.recording} does not exist", file=sys.stderr)
        return 1

    figures: list[str] = []
    failures: list[str] = []

    def run(number: int, what: str, check, *check_args) -> object:
        try:
            result = check(*check_args)
        except CheckFailed as err:
            failures.append(f"check {number} ({what}): {err}")
            return None
        except Exception as err:  # a reader error or a summary without the key: still a clear FAIL
            failures.append(f"check {number} ({what}): {type(err).__name__}: {err}")
            return None
        if isinstance(result, tuple):
            figures.append(result[0])
            return result[1]
        figures.append(result)
        return None

    run(1, "rrd verify", check_verify, args.recording)
    store = run(2, "stores", check_stores, args.recording, summary, args.multi_process)
    if store is not None:
        run(3, "timelines", check_timelines, store)
        errors = run(4, "error series and RMSE", check_rmse, store, summary)
        if errors is not None:
            run(5, "truth vs estimate", check_truth_vs_estimate, store, errors)
        run(6, "landmarks", check_landmarks, store, expected_landmarks(args, summary))
        run(7, "cross-track max", check_cross_track, store, summary)
        if args.multi_process:
            run(8, "node logs", check_node_logs, store)
        run(9, "control effort", check_control_effort, store, summary)
        run(10, "whole-run time axes", check_time_axes, args.recording, summary)
        run(11, "observation counts", check_observation_counts, store, summary)
        run(12, "odometry scale", check_odometry_scale, store, summary, args.no_odometry_scale)
        run(13, "decisions and properties", check_decisions_and_properties, args.recording, summary)

    if failures:
        for failure in failures:
            print(f"check_recording: FAIL: {failure}", file=sys.stderr)
        print(f"check_recording: {len(failures)} check(s) failed for {args.recording}", file=sys.stderr)
        return 1
    print(f"ok ({'; '.join(figures)})")
    return 0


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("recording", help="the run's recording.rrd")
    parser.add_argument("summary", help="the run's summary.json")
    parser.add_argument(
        "--multi-process", action="store_true", help="also check that every node's text log exists"
    )
    parser.add_argument(
        "--landmarks", type=int, help="expected landmark count (default: summary['landmarks'], else > 0)"
    )
    parser.add_argument(
        "--no-odometry-scale", action="store_true",
        help="the run's estimator does not estimate the odometry scale ([estimator.odometry_scale])",
    )
    return parser.parse_args()


# ---- Check 1 -------------------------------------------------------------------------------
def check_verify(recording: str) -> str:
    rerun_cli = find_rerun_cli()
    try:
        done = subprocess.run(
            [rerun_cli, "rrd", "verify", recording],
            capture_output=True,
            text=True,
            timeout=VERIFY_TIMEOUT_S,
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        raise CheckFailed(f"cannot run {rerun_cli} rrd verify: {err}") from None
    if done.returncode != 0:
        output = (done.stdout + done.stderr).strip()
        raise CheckFailed(f"`rerun rrd verify` exited with {done.returncode}:\n{output}")
    return "rrd verify passed"


def find_rerun_cli() -> str:
    """The `rerun` CLI beside this Python (the venv's), else $RERUN, else the PATH's."""
    beside = Path(sys.executable).parent / "rerun"
    if os.environ.get("RERUN"):
        return os.environ["RERUN"]
    if beside.is_file():
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise CheckFailed("no `rerun` CLI beside the Python or on PATH (run scripts/install-python.sh)")
    return found


# ---- Check 2 -------------------------------------------------------------------------------
def check_stores(recording: str, summary: dict, multi_process: bool):
    from rerun.experimental import RrdReader

    reader = RrdReader(recording)
    recordings = reader.recordings()
    if len(recordings) != 1:
        found = ", ".join(f"{r.application_id}/{r.recording_id}" for r in recordings) or "none"
        raise CheckFailed(f"expected exactly one recording, found {len(recordings)}: {found}")
    entry = recordings[0]
    if entry.application_id != APPLICATION_ID:
        raise CheckFailed(f"application id is {entry.application_id!r}, expected {APPLICATION_ID!r}")
    run_id = summary.get("run_id")
    if multi_process and run_id is None:
        raise CheckFailed("--multi-process, but the summary has no run_id")
    if multi_process and summary.get("mode", "multi-process") != "multi-process":
        raise CheckFailed(f"--multi-process, but the summary's mode is {summary['mode']!r}")
    if run_id is not None:
        if entry.recording_id != run_id:
            raise CheckFailed(f"recording id is {entry.recording_id!r}, the summary's run_id is {run_id!r}")
    elif not entry.recording_id.startswith(IN_PROCESS_RECORDING_PREFIX):
        raise CheckFailed(
            f"recording id {entry.recording_id!r} does not start with {IN_PROCESS_RECORDING_PREFIX!r}"
        )
    blueprints = [b for b in reader.blueprints() if b.application_id == APPLICATION_ID]
    if not blueprints:
        others = ", ".join(b.application_id for b in reader.blueprints()) or "none"
        raise CheckFailed(f"no blueprint store for application id {APPLICATION_ID!r} (found: {others})")
    store = reader.stream(store=entry).collect()
    return f"recording {entry.application_id}/{entry.recording_id} + blueprint", store


# ---- Check 3 -------------------------------------------------------------------------------
def check_timelines(store) -> str:
    import pyarrow as pa

    names = [c.name for c in store.schema().index_columns()]
    chunks_with_log_time = sorted(
        {c.entity_path for c in store.stream() if FORBIDDEN_TIMELINE in c.timeline_names}
    )
    if FORBIDDEN_TIMELINE in names or chunks_with_log_time:
        raise CheckFailed(
            f"the recording has a {FORBIDDEN_TIMELINE!r} timeline (on {', '.join(chunks_with_log_time)}); "
            "turn off the automatic wall-clock timeline (set_log_time_enabled(false))"
        )
    missing = [n for n in (TICK, SIM_TIME) if n not in names]
    if missing:
        raise CheckFailed(f"timeline(s) {', '.join(missing)} missing; the recording has {names}")
    schema = store.reader(index=TICK, contents=[ERROR_X]).schema()
    tick_type, sim_time_type = schema.field(TICK).type, schema.field(SIM_TIME).type
    if tick_type != pa.int64():
        raise CheckFailed(f"timeline {TICK!r} is {tick_type}, expected int64 (a sequence)")
    if not pa.types.is_duration(sim_time_type):
        raise CheckFailed(f"timeline {SIM_TIME!r} is {sim_time_type}, expected a duration")
    return f"timelines {TICK} ({tick_type}), {SIM_TIME} ({sim_time_type}), no {FORBIDDEN_TIMELINE}"


# ---- Check 4 -------------------------------------------------------------------------------
def check_rmse(store, summary: dict):
    estimator = summary.get("estimator", {})
    series = {}
    for axis, entity in (("x", ERROR_X), ("y", ERROR_Y), ("heading", ERROR_HEADING)):
        series[axis] = read_scalars(store, entity, ERROR_SERIES)
    ticks = series["x"]["ticks"]
    for axis in ("y", "heading"):
        if series[axis]["ticks"] != ticks:
            raise CheckFailed(
                f"{ERROR_X} and {entity_of(axis)} are logged at different ticks "
                f"({len(ticks)} vs {len(series[axis]['ticks'])} rows)"
            )
    rows = len(ticks)
    if "sim_time_s" not in summary:
        raise CheckFailed("the summary has no sim_time_s")
    sim_time_s = float(summary["sim_time_s"])
    least = MIN_ROW_FRACTION * sim_time_s * CONTROL_RATE_HZ
    if rows <= least:
        raise CheckFailed(
            f"{ERROR_X} has {rows} rows, fewer than {MIN_ROW_FRACTION} x {sim_time_s} s x "
            f"{CONTROL_RATE_HZ:g} Hz = {least:.0f} (not the full run?)"
        )
    first_s, last_s = series["x"]["sim_time_s"][0], series["x"]["sim_time_s"][-1]
    if first_s > RUN_END_TOLERANCE_S or abs(last_s - sim_time_s) > RUN_END_TOLERANCE_S:
        raise CheckFailed(
            f"{ERROR_X} spans sim_time {first_s:.3f}..{last_s:.3f} s, the run 0..{sim_time_s} s "
            f"(tolerance {RUN_END_TOLERANCE_S} s)"
        )
    figures = []
    for axis, key in (("x", "rmse_x_m"), ("y", "rmse_y_m"), ("heading", "rmse_heading_rad")):
        values = series[axis]["values"]
        rmse = math.sqrt(math.fsum(v * v for v in values) / len(values))
        if key not in estimator:
            raise CheckFailed(f"the summary has no estimator.{key}")
        expected = float(estimator[key])
        if not close(rmse, expected):
            raise CheckFailed(
                f"RMSE of {entity_of(axis)} over {rows} rows is {rmse!r}, "
                f"summary estimator.{key} is {expected!r} (relative difference "
                f"{relative_difference(rmse, expected):.2e} > {RELATIVE_TOLERANCE:g})"
            )
        figures.append(f"{rmse:.6g}")
    text = f"{rows} control ticks; RMSE x/y/heading {'/'.join(figures)} = summary"
    return text, {"ticks": ticks, "x": series["x"]["values"], "y": series["y"]["values"]}


def entity_of(axis: str) -> str:
    return {"x": ERROR_X, "y": ERROR_Y, "heading": ERROR_HEADING}[axis]


def read_scalars(store, entity: str, series: int = 1) -> dict:
    """The first series of `entity` (rows of `series` scalars each), sorted by tick; fails on
    missing rows or rows of another width."""
    column = f"{entity}:{SCALARS}"
    table = read_table(store, entity, column)
    ticks, sim_time_s, values = [], [], []
    for row in table.to_pylist():
        cell = row[column]
        if cell is None:
            continue
        if len(cell) != series:
            raise CheckFailed(f"{entity} has {len(cell)} scalars at tick {row[TICK]}, expected {series}")
        if row[SIM_TIME] is None:
            raise CheckFailed(f"{entity} has a row without {SIM_TIME} at tick {row[TICK]}")
        ticks.append(row[TICK])
        sim_time_s.append(row[SIM_TIME])
        values.append(float(cell[0]))
    if not values:
        raise CheckFailed(f"{entity} has no rows")
    return {"ticks": ticks, "sim_time_s": sim_time_s, "values": values}


def read_table(store, entity: str, column: str):
    """The entity's rows on the tick timeline, sorted by tick, with sim_time in seconds.

    The dataframe reader returns one row per distinct tick per entity; raw rows that share a
    tick would vanish silently, so their count is compared with the chunks' row count.
    """
    import pyarrow as pa
    import pyarrow.compute as pc

    if entity not in store.schema().entity_paths():
        raise CheckFailed(f"the recording has no entity {entity}")
    table = store.reader(index=TICK, contents=[entity]).to_arrow_table()
    if column not in table.column_names:
        raise CheckFailed(f"{entity} has no column {column} (columns: {table.column_names})")
    table = table.filter(pc.is_valid(table[column])).sort_by(TICK)
    raw_rows = temporal_rows(store).get(entity, 0)
    if raw_rows != table.num_rows:
        raise CheckFailed(
            f"{entity} has {raw_rows} logged rows but {table.num_rows} distinct ticks "
            "(several rows at one tick)"
        )
    nanos = pc.cast(table[SIM_TIME], pa.int64())
    seconds = pc.divide(pc.cast(nanos, pa.float64()), duration_scale(table.schema.field(SIM_TIME).type))
    return table.set_column(table.schema.get_field_index(SIM_TIME), SIM_TIME, seconds)


@functools.cache
def temporal_rows(store) -> dict[str, int]:
    """Entity path -> number of logged (non-static) rows, summed over the chunks (read once)."""
    counts: dict[str, int] = {}
    for chunk in store.stream():
        if not chunk.is_static:
            counts[chunk.entity_path] = counts.get(chunk.entity_path, 0) + chunk.num_rows
    return counts


def duration_scale(duration_type) -> float:
    return {"s": 1.0, "ms": 1e3, "us": 1e6, "ns": 1e9}[duration_type.unit]


def close(actual: float, expected: float) -> bool:
    return relative_difference(actual, expected) <= RELATIVE_TOLERANCE


def relative_difference(actual: float, expected: float) -> float:
    if actual == expected:
        return 0.0
    return abs(actual - expected) / max(abs(expected), abs(actual), 1e-300)


# ---- Check 5 -------------------------------------------------------------------------------
def check_truth_vs_estimate(store, errors: dict) -> str:
    truth = read_points(store, TRUTH_POSITION)
    estimate = read_points(store, ESTIMATE_POSITION)
    worst, worst_tick = 0.0, None
    for tick, error_x, error_y in zip(errors["ticks"], errors["x"], errors["y"]):
        if tick not in truth or tick not in estimate:
            which = TRUTH_POSITION if tick not in truth else ESTIMATE_POSITION
            raise CheckFailed(f"{which} has no point at tick {tick}, where the error series has one")
        (tx, ty), (ex, ey) = truth[tick], estimate[tick]
        for axis, logged, recomputed in (("x", error_x, ex - tx), ("y", error_y, ey - ty)):
            difference = abs(recomputed - logged)
            if difference > POSITION_TOLERANCE_M:
                raise CheckFailed(
                    f"at tick {tick}: estimate - truth in {axis} is {recomputed:.6f} m "
                    f"({ESTIMATE_POSITION} - {TRUTH_POSITION}), the logged error is {logged:.6f} m "
                    f"(difference {difference:.2e} > {POSITION_TOLERANCE_M:g} m)"
                )
            if difference >= worst:
                worst, worst_tick = difference, tick
    return f"estimate - truth = error at {len(errors['ticks'])} ticks (max diff {worst:.1e} m at tick {worst_tick})"


def read_points(store, entity: str) -> dict:
    """tick -> (x, y) of `entity`'s single point per row."""
    column = f"{entity}:{POSITIONS}"
    table = read_table(store, entity, column)
    points = {}
    for tick, cell in zip(table[TICK].to_pylist(), table[column].to_pylist()):
        if len(cell) != 1:
            raise CheckFailed(f"{entity} has {len(cell)} points at tick {tick}, expected 1")
        points[tick] = (float(cell[0][0]), float(cell[0][1]))
    return points


# ---- Check 6 -------------------------------------------------------------------------------
def expected_landmarks(args: argparse.Namespace, summary: dict) -> int | None:
    if args.landmarks is not None:
        return args.landmarks
    value = summary.get("landmarks")
    if isinstance(value, list):
        return len(value)
    if isinstance(value, int):
        return value
    return None


def check_landmarks(store, expected: int | None) -> str:
    positions_column, labels_column = f"{LANDMARKS}:{POSITIONS}", f"{LANDMARKS}:{LABELS}"
    if LANDMARKS not in store.schema().entity_paths():
        raise CheckFailed(f"the recording has no entity {LANDMARKS}")
    rows = store.reader(index=None, contents=[LANDMARKS]).to_arrow_table().to_pylist()
    if len(rows) != 1 or rows[0].get(positions_column) is None:
        raise CheckFailed(f"{LANDMARKS} is not logged as static Points2D ({len(rows)} static rows)")
    positions = rows[0][positions_column]
    labels = rows[0].get(labels_column) or []
    if expected is None:
        if not positions:
            raise CheckFailed(f"{LANDMARKS} has no points")
    elif len(positions) != expected:
        raise CheckFailed(f"{LANDMARKS} has {len(positions)} points, the scenario has {expected} landmarks")
    wanted = [f"L{i}" for i in range(1, len(positions) + 1)]
    if labels != wanted:
        raise CheckFailed(f"{LANDMARKS} labels are {labels}, expected {wanted}")
    return f"{len(positions)} landmarks {wanted[0]}..{wanted[-1]}"


# ---- Check 7 -------------------------------------------------------------------------------
def check_cross_track(store, summary: dict) -> str:
    values = [v for v in read_scalars(store, CROSS_TRACK_TRUTH)["values"] if math.isfinite(v)]
    if not values:
        raise CheckFailed(f"{CROSS_TRACK_TRUTH} has no finite values")
    cte_max = max(abs(v) for v in values)
    expected = float(summary.get("controller", {}).get("cte_max_m", math.nan))
    if not close(cte_max, expected):
        raise CheckFailed(
            f"max |{CROSS_TRACK_TRUTH}| over {len(values)} rows is {cte_max!r}, summary "
            f"controller.cte_max_m is {expected!r} (relative difference "
            f"{relative_difference(cte_max, expected):.2e} > {RELATIVE_TOLERANCE:g})"
        )
    return f"cte_max {cte_max:.6g} m = summary"


# ---- Check 8 -------------------------------------------------------------------------------
def check_node_logs(store) -> str:
    present = set(store.schema().entity_paths())
    counts, missing = [], []
    for entity in NODE_LOGS:
        rows = 0
        if entity in present:
            table = store.reader(index=TICK, contents=[entity]).to_arrow_table()
            column = f"{entity}:{TEXT}"
            if column in table.column_names:
                rows = sum(1 for cell in table[column].to_pylist() if cell)
        if rows == 0:
            missing.append(entity)
        counts.append(f"{entity.rsplit('/', 1)[-1]} {rows}")
    if missing:
        raise CheckFailed(f"no TextLog rows under {', '.join(missing)}")
    return f"text log rows: {', '.join(counts)}"


# ---- Check 9 -------------------------------------------------------------------------------
def check_control_effort(store, summary: dict) -> str:
    lateral = read_scalars(store, LATERAL_ACCEL, LATERAL_SERIES)
    times, values = lateral["sim_time_s"], lateral["values"]
    effort = math.fsum(
        values[k] * values[k] * (times[k] - times[k - 1]) for k in range(1, len(values))
    )
    expected = float(summary.get("controller", {}).get("control_effort", math.nan))
    if relative_difference(effort, expected) > EFFORT_TOLERANCE:
        raise CheckFailed(
            f"the control effort recomputed from {LATERAL_ACCEL} over {len(values)} rows is "
            f"{effort!r}, summary controller.control_effort is {expected!r} (relative difference "
            f"{relative_difference(effort, expected):.2e} > {EFFORT_TOLERANCE:g})"
        )
    return f"control effort {effort:.6g} = summary"


# ---- Check 10 ------------------------------------------------------------------------------
def check_time_axes(recording: str, summary: dict) -> str:
    from rerun.experimental import RrdReader

    reader = RrdReader(recording)
    blueprints = [b for b in reader.blueprints() if b.application_id == APPLICATION_ID]
    if not blueprints:
        raise CheckFailed("no blueprint store")
    views, axes = {}, {}
    for chunk in reader.stream(store=blueprints[0]).to_chunks():
        path = chunk.entity_path
        for row in chunk.to_record_batch().to_pylist():
            if path.endswith("/TimeAxis") and row.get("TimeAxis:view_range"):
                axes[path.rsplit("/", 1)[0]] = row["TimeAxis:view_range"][0]
            if row.get("ViewBlueprint:class_identifier") == ["TimeSeries"]:
                views[path] = (row.get("ViewBlueprint:display_name") or ["?"])[0]
    if not views:
        raise CheckFailed("the layout has no time-series view")
    end_ns = float(summary["sim_time_s"]) * 1e9
    narrow = []
    for path, name in sorted(views.items()):
        axis = axes.get(path)
        if axis is None:
            narrow.append(f"{name!r} (no time axis: the viewer's default shows about 60 s)")
            continue
        start, end = axis.get("start"), axis.get("end")
        if not (bound_covers(start, 0.0, low=True) and bound_covers(end, end_ns, low=False)):
            narrow.append(f"{name!r} ({start}..{end})")
    if narrow:
        raise CheckFailed(f"time-series views that do not span the run: {', '.join(narrow)}")
    return f"{len(views)} time-series views span the whole run"


def bound_covers(boundary, at_ns: float, low: bool) -> bool:
    """An unbounded (None) boundary covers everything; an absolute one must lie beyond `at_ns`."""
    if boundary is None:
        return True
    value = boundary.get("Absolute") if isinstance(boundary, dict) else None
    if value is None:
        return False
    return value <= at_ns if low else value >= at_ns


# ---- Check 11 ------------------------------------------------------------------------------
def check_observation_counts(store, summary: dict) -> str:
    column = f"{OBSERVATIONS}:{SCALARS}"
    table = read_table(store, OBSERVATIONS, column)
    last = table[column].to_pylist()[-1]
    estimator = summary.get("estimator", {})
    expected = [estimator.get(k) for k in ("inflated", "gated", "rejected_invalid")]
    if [int(v) for v in last] != expected:
        raise CheckFailed(
            f"the last row of {OBSERVATIONS} is {last} (inflated, gated, refused so far), the "
            f"summary's estimator.inflated/gated/rejected_invalid are {expected}"
        )
    return f"{OBSERVATIONS} ends at {expected[0]} inflated, {expected[1]} gated, {expected[2]} refused = summary"


# ---- Check 12 ------------------------------------------------------------------------------
def check_odometry_scale(store, summary: dict, not_estimated: bool) -> str:
    if ODOMETRY_SCALE not in store.schema().entity_paths():
        if not_estimated:
            return "no odometry scale (not estimated)"
        raise CheckFailed(f"the recording has no {ODOMETRY_SCALE}")
    column = f"{ODOMETRY_SCALE}:{SCALARS}"
    table = read_table(store, ODOMETRY_SCALE, column)
    rows = table[column].to_pylist()
    times = table[SIM_TIME].to_pylist()
    for t, (scale, upper, lower) in zip(times, rows):
        if not (lower <= scale <= upper) or not math.isfinite(scale):
            raise CheckFailed(f"{ODOMETRY_SCALE} at {t:.2f} s: scale {scale} outside its ±3 sigma {lower}..{upper}")
    span = times[-1] - times[0]
    if span < 0.9 * float(summary["sim_time_s"]):
        raise CheckFailed(f"{ODOMETRY_SCALE} spans {span:.1f} s of the run's {summary['sim_time_s']} s")
    return f"odometry scale {min(r[0] for r in rows):.4f}..{max(r[0] for r in rows):.4f} over {len(rows)} rows, inside its ±3σ"


# ---- Check 13 ------------------------------------------------------------------------------
def check_decisions_and_properties(recording: str, summary: dict) -> str:
    import re

    from rerun.experimental import RrdReader

    reader = RrdReader(recording)
    texts, properties = [], {}
    for chunk in reader.stream(store=reader.recordings()[0]).to_chunks():
        if chunk.entity_path == ESTIMATE_LOG:
            texts += [r[TEXT][0] for r in chunk.to_record_batch().to_pylist() if r.get(TEXT)]
        elif chunk.entity_path in (PROPERTIES_SCENARIO, PROPERTIES_SUMMARY):
            for row in chunk.to_record_batch().to_pylist():
                properties.setdefault(chunk.entity_path, {}).update(row)
    pattern = re.compile(r"re-initialised from the lidar; position error ([0-9.]+) m before, ([0-9.]+) m after")
    reinits = [m for m in (pattern.search(t) for t in texts) if m]
    if len(reinits) != int(summary.get("reinitialisations", -1)):
        raise CheckFailed(
            f"{ESTIMATE_LOG} has {len(reinits)} re-initialisation rows with the error before and after, "
            f"the summary {summary.get('reinitialisations')} re-initialisations"
        )
    scenario = properties.get(PROPERTIES_SCENARIO, {})
    if scenario.get("name") != [summary.get("scenario")] or scenario.get("seed") != [float(summary.get("seed", -1))]:
        raise CheckFailed(
            f"{PROPERTIES_SCENARIO} is {scenario}, the summary's scenario {summary.get('scenario')!r}, "
            f"seed {summary.get('seed')}"
        )
    figures = properties.get(PROPERTIES_SUMMARY, {})
    estimator = summary.get("estimator", {})
    for key in ("rmse_x_m", "rmse_y_m", "rmse_heading_rad"):
        if figures.get(key) != [estimator.get(key)]:
            raise CheckFailed(f"{PROPERTIES_SUMMARY} {key} is {figures.get(key)}, the summary's {estimator.get(key)}")
    if figures.get("trajectory_hash") != [summary.get("trajectory_hash")]:
        raise CheckFailed(f"{PROPERTIES_SUMMARY} trajectory_hash is {figures.get('trajectory_hash')}")
    return (
        f"{len(reinits)} re-initialisation rows with the error before/after = summary; "
        f"properties: scenario {summary.get('scenario')!r} seed {summary.get('seed')}, summary figures"
    )


if __name__ == "__main__":
    sys.exit(main())
