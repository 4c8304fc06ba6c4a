#!/usr/bin/env python3
"""The import-time layout check of the Python package can fail: a schema with one offset,
one type or one field changed must be refused, naming what differs; the real one passes."""

import copy
import sys

import bikeloop
from bikeloop import messages, schema


def refused(document, needle):
    try:
        messages.check_layouts(document)
    except bikeloop.LayoutError as e:
        assert needle in str(e), f"{needle!r} not in: {e}"
        return
    raise AssertionError(f"a changed schema passed the check ({needle})")


def main():
    messages.check_layouts(schema.raw())
    doc = schema.raw()
    for change, needle in [
        (lambda d: d["types"][3]["fields"][1].update(offset=32), "Odometry.v_mps"),
        (lambda d: d["types"][5]["fields"][1].update(type="f32"), "PoseEstimate.x_m"),
        (lambda d: d["types"][7]["fields"].pop(), "Command: fields"),
        (lambda d: d["types"][4].update(size=4920), "LidarScan: size"),
        (lambda d: d["types"].pop(), "RunControl/v2 is missing from the schema"),
    ]:
        changed = copy.deepcopy(doc)
        change(changed)
        refused(changed, needle)
    print("ok: the layout check passes the binary's schema and refuses 5 changed ones")


if __name__ == "__main__":
    sys.exit(main())
