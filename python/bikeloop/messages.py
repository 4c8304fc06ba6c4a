"""The wire types as ctypes structures, checked against `schema.json` at import.

iceoryx2 matches a payload by its type name, size and alignment only, never by its
fields, so a field in the wrong place would be misread silently. At import every
structure here is compared field by field (name, offset, type, count) with the layout
the Rust side describes; any difference raises `LayoutError` naming it. The field docs
(units, frames, signs) are in `schema.json` and docs/protocol.md.
"""

import ctypes
import math

from . import schema
from .errors import LayoutError

MAX_OBSERVATIONS = 32
MAX_SEGMENTS = 128
MAX_WAYPOINTS = 32
SEGMENT_LINE = 0
SEGMENT_ARC = 1


def _named(type_name):
    """Gives a structure iceoryx2's `type_name()` (without it, iceoryx2 uses the class name)."""

    def decorate(cls):
        cls.type_name = staticmethod(lambda: type_name)
        return cls

    return decorate


@_named("bikeloop::Stamp/v1")
class Stamp(ctypes.Structure):
    _fields_ = [("tick", ctypes.c_uint64), ("sim_time_s", ctypes.c_double),
                ("seq", ctypes.c_uint64)]


@_named("bikeloop::Observation/v1")
class Observation(ctypes.Structure):
    _fields_ = [("landmark_id", ctypes.c_uint32), ("_pad", ctypes.c_uint32),
                ("range_m", ctypes.c_double), ("bearing_rad", ctypes.c_double)]


@_named("bikeloop::PathSegment/v1")
class PathSegment(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_uint32), ("_pad", ctypes.c_uint32),
                ("a", ctypes.c_double * 6)]


@_named("bikeloop::Odometry/v1")
class Odometry(ctypes.Structure):
    _fields_ = [("stamp", Stamp), ("v_mps", ctypes.c_double), ("omega_radps", ctypes.c_double),
                ("scan_follows", ctypes.c_uint32), ("_pad", ctypes.c_uint32)]


@_named("bikeloop::LidarScan/v2")
class LidarScan(ctypes.Structure):
    _fields_ = [("stamp", Stamp), ("n_observations", ctypes.c_uint32), ("_pad", ctypes.c_uint32),
                ("observations", Observation * MAX_OBSERVATIONS)]

    def valid(self):
        """The valid observations."""
        return list(self.observations[:min(self.n_observations, MAX_OBSERVATIONS)])


@_named("bikeloop::PoseEstimate/v3")
class PoseEstimate(ctypes.Structure):
    _fields_ = [("stamp", Stamp), ("x_m", ctypes.c_double), ("y_m", ctypes.c_double),
                ("heading_rad", ctypes.c_double), ("covariance", ctypes.c_double * 9),
                ("updates", ctypes.c_uint64), ("gated", ctypes.c_uint64),
                ("rejected_invalid", ctypes.c_uint64), ("nis_sum", ctypes.c_double),
                ("nis_count", ctypes.c_uint64), ("reinitialisations", ctypes.c_uint64),
                ("divergences", ctypes.c_uint64), ("inflated", ctypes.c_uint64)]


@_named("bikeloop::Path/v1")
class PathMessage(ctypes.Structure):
    _fields_ = [("stamp", Stamp), ("version", ctypes.c_uint64), ("n_segments", ctypes.c_uint32),
                ("n_waypoints", ctypes.c_uint32), ("segments", PathSegment * MAX_SEGMENTS),
                ("waypoint_s_m", ctypes.c_double * MAX_WAYPOINTS)]


@_named("bikeloop::Command/v1")
class Command(ctypes.Structure):
    _fields_ = [("stamp", Stamp), ("v_mps", ctypes.c_double), ("omega_radps", ctypes.c_double),
                ("target_x_m", ctypes.c_double), ("target_y_m", ctypes.c_double),
                ("cross_track_m", ctypes.c_double), ("progress_m", ctypes.c_double),
                ("segment_idx", ctypes.c_uint32), ("finished", ctypes.c_uint32)]


@_named("bikeloop::ReplanRequest/v1")
class ReplanRequest(ctypes.Structure):
    _fields_ = [("stamp", Stamp), ("x_m", ctypes.c_double), ("y_m", ctypes.c_double),
                ("heading_rad", ctypes.c_double), ("next_waypoint", ctypes.c_uint32),
                ("_pad", ctypes.c_uint32)]


@_named("bikeloop::MissionStatus/v1")
class MissionStatus(ctypes.Structure):
    _fields_ = [("stamp", Stamp), ("waypoints_passed", ctypes.c_uint32),
                ("waypoints_total", ctypes.c_uint32)]


@_named("bikeloop::RunControl/v2")
class RunControl(ctypes.Structure):
    _fields_ = [("stamp", Stamp), ("kind", ctypes.c_uint32), ("node", ctypes.c_uint32),
                ("code", ctypes.c_int32), ("_pad", ctypes.c_uint32), ("value", ctypes.c_uint64)]


#: Every wire type, by its iceoryx2 type name.
TYPES = {cls.type_name(): cls for cls in (Stamp, Observation, PathSegment, Odometry, LidarScan,
                                          PoseEstimate, PathMessage, Command, ReplanRequest,
                                          MissionStatus, RunControl)}

_PRIMITIVES = {"u32": ctypes.c_uint32, "i32": ctypes.c_int32, "u64": ctypes.c_uint64,
               "f32": ctypes.c_float, "f64": ctypes.c_double}


def _element(ftype):
    """(element ctypes type, count) of a field type."""
    if hasattr(ftype, "_length_"):
        inner, count = _element(ftype._type_)
        return inner, ftype._length_ * count
    return ftype, 1


def check_layouts(document=None):
    """Raises LayoutError when a structure differs from `document` (default: schema.json)."""
    types = (document or schema.raw())["types"]
    problems = []
    described = {t["type_name"] for t in types}
    for name in sorted(set(TYPES) ^ described):
        where = "the schema" if name not in described else "this package"
        problems.append(f"{name} is missing from {where}")
    for t in types:
        cls = TYPES.get(t["type_name"])
        if cls is None:
            continue
        if (ctypes.sizeof(cls), ctypes.alignment(cls)) != (t["size"], t["align"]):
            problems.append(f"{cls.__name__}: size/align {ctypes.sizeof(cls)}/"
                            f"{ctypes.alignment(cls)}, the schema says {t['size']}/{t['align']}")
        mine = [(name, ftype) for name, ftype in cls._fields_]
        if [f["name"] for f in t["fields"]] != [name for name, _ in mine]:
            problems.append(f"{cls.__name__}: fields {[n for n, _ in mine]}, the schema says "
                            f"{[f['name'] for f in t['fields']]}")
            continue
        for f, (name, ftype) in zip(t["fields"], mine):
            element, count = _element(ftype)
            expected = _PRIMITIVES.get(f["type"]) or TYPES.get(f["type"])
            offset = getattr(cls, name).offset
            if (offset, count, element) != (f["offset"], f["count"], expected):
                problems.append(f"{cls.__name__}.{name}: offset {offset}, {count} x "
                                f"{element.__name__}; the schema says offset {f['offset']}, "
                                f"{f['count']} x {f['type']}")
    if problems:
        raise LayoutError("the Python message layouts differ from the binary's "
                          "(`bikeloop bus schema`):\n  " + "\n  ".join(problems))


def invalid_field(message, prefix=""):
    """The first field that breaks the bus's rules (a non-finite float, a count beyond its
    array), or None. The same rules as bus/src/checks.rs, which the Rust nodes apply."""
    limits = {"n_observations": MAX_OBSERVATIONS, "n_segments": MAX_SEGMENTS,
              "n_waypoints": MAX_WAYPOINTS}
    for name, ftype in message._fields_:
        if name.startswith("_"):
            continue
        value = getattr(message, name)
        element, _ = _element(ftype)
        if element is ctypes.c_double:
            values = value if hasattr(ftype, "_length_") else [value]
            for i, v in enumerate(values):
                if not math.isfinite(v):
                    return f"{prefix}{name}[{i}]" if hasattr(ftype, "_length_") else f"{prefix}{name}"
        elif name in limits and value > limits[name]:
            return f"{prefix}{name}"
        elif isinstance(value, ctypes.Structure):
            inner = invalid_field(value, f"{prefix}{name}.")
            if inner:
                return inner
    return None


check_layouts()
