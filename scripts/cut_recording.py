"""Cuts a bikeloop recording at a sim time, for a picture of that moment.

    .venv/bin/python scripts/cut_recording.py RECORDING.rrd SECONDS OUT.rrd

The Rerun 0.36 layout has no field for the time cursor, and a bikeloop layout opens with the
cursor at the end of the data. So the picture of a moment is the picture of the recording up to
that moment: OUT.rrd holds every static row, every row on `sim_time` at or before SECONDS, and
the recording's own layout (its blueprint store) unchanged, under the same application and
recording id. scripts/screenshot.sh --at SECONDS calls this.

Reads and writes with the venv's rerun-sdk==0.36.3 (rerun.experimental.RrdReader,
LazyChunkStream.write_rrd) and `rerun rrd merge` (which joins the cut data and the layout into
one file with its footer). Exit 2 on bad usage, 1 when the recording cannot be cut.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

SIM_TIME = "sim_time"
APPLICATION_ID = "bikeloop"


def main() -> int:
    if len(sys.argv) != 4:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    source, at, out = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3])
    try:
        at_ns = int(round(float(at) * 1e9))
    except ValueError:
        print(f"cut_recording: {at!r} is not a sim time in seconds", file=sys.stderr)
        return 2
    import pyarrow.compute as pc
    from rerun.experimental import Chunk, LazyChunkStream, RrdReader

    reader = RrdReader(str(source))
    recordings = [r for r in reader.recordings() if r.application_id == APPLICATION_ID]
    if len(recordings) != 1:
        print(f"cut_recording: {source} holds {len(recordings)} bikeloop recordings, not one", file=sys.stderr)
        return 1
    recording = recordings[0]

    def cut(chunks):
        for chunk in chunks:
            if chunk.is_static or SIM_TIME not in chunk.timeline_names:
                yield chunk
                continue
            batch = chunk.to_record_batch()
            times = pc.cast(batch.column(SIM_TIME), "int64")
            kept = batch.filter(pc.less_equal(times, at_ns))
            if kept.num_rows == 0:
                continue
            yield from Chunk.from_record_batch(kept)

    rerun_cli = Path(sys.executable).parent / "rerun"
    with tempfile.TemporaryDirectory() as work:
        data = os.path.join(work, "data.rrd")
        layout = os.path.join(work, "layout.rrd")
        LazyChunkStream.from_iter(cut(reader.stream(store=recording).to_chunks())).write_rrd(
            data, application_id=recording.application_id, recording_id=recording.recording_id
        )
        # The layout alone: every entity of the recording store dropped (`rrd filter` takes
        # exact paths), the blueprint store (/viewport, /container/..., /view/...) as it is.
        entities = sorted({c.entity_path for c in reader.stream(store=recording).to_chunks()})
        drop = [arg for entity in entities for arg in ("--drop-entity", entity)]
        done = subprocess.run(
            [str(rerun_cli), "rrd", "filter", str(source), *drop, "-o", layout],
            capture_output=True, text=True,
        )
        if done.returncode != 0:
            print(f"cut_recording: rerun rrd filter failed:\n{done.stderr}", file=sys.stderr)
            return 1
        partial = out.with_name(out.name + ".partial.rrd")
        done = subprocess.run(
            [str(rerun_cli), "rrd", "merge", data, layout, "-o", str(partial)],
            capture_output=True, text=True,
        )
        if done.returncode != 0:
            print(f"cut_recording: rerun rrd merge failed:\n{done.stderr}", file=sys.stderr)
            return 1
        os.replace(partial, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
