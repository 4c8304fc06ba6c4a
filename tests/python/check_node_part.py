#!/usr/bin/env python3
"""Checks that a node's own entities reached a run's merged recording on the sim's timelines.

    check_node_part.py RECORDING.rrd ENTITY MIN_ROWS [TEXT_ENTITY TEXT_ROWS]

Reads RECORDING.rrd with the rerun-sdk the project pins and requires that ENTITY (e.g.
`/nodes/controller/heading_error`) has at least MIN_ROWS scalar rows, each on the `tick`
timeline (a sequence) and the `sim_time` timeline (a duration), with finite values in
[-pi, pi]; and, if given, that TEXT_ENTITY has exactly TEXT_ROWS text-log rows. Exit 0 and a
line saying what it found, else 1 naming what is missing.
"""

import math
import sys

import pyarrow as pa
from rerun.experimental import RrdReader


def chunks_of(reader, entity):
    return [c.to_record_batch() for c in reader.stream().to_chunks() if c.entity_path == entity]


def main():
    path, entity, min_rows = sys.argv[1], sys.argv[2], int(sys.argv[3])
    reader = RrdReader(path)
    batches = chunks_of(reader, entity)
    if not batches:
        sys.exit(f"check_node_part: no {entity} in {path}")
    rows = 0
    for batch in batches:
        names = batch.schema.names
        for timeline, kind in (("tick", pa.types.is_integer), ("sim_time", pa.types.is_duration)):
            if timeline not in names:
                sys.exit(f"check_node_part: {entity} has no `{timeline}` timeline ({names})")
            if not kind(batch.schema.field(timeline).type):
                sys.exit(f"check_node_part: {entity}'s `{timeline}` is a "
                         f"{batch.schema.field(timeline).type}")
        column = next(n for n in names if n.endswith("scalars"))
        for value in batch.column(column).to_pylist():
            if value is None:
                continue
            v = value[0]
            if not (math.isfinite(v) and abs(v) <= math.pi + 1e-9):
                sys.exit(f"check_node_part: {entity} holds {v}")
            rows += 1
    if rows < min_rows:
        sys.exit(f"check_node_part: {entity} has {rows} rows, expected at least {min_rows}")
    found = f"{entity}: {rows} rows on tick and sim_time"
    if len(sys.argv) > 4:
        text_entity, text_rows = sys.argv[4], int(sys.argv[5])
        texts = sum(b.num_rows for b in chunks_of(reader, text_entity))
        if texts != text_rows:
            sys.exit(f"check_node_part: {text_entity} has {texts} rows, expected {text_rows}")
        found += f"; {text_entity}: {texts} rows"
    print(f"check_node_part: {found}")


if __name__ == "__main__":
    main()
