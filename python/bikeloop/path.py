"""`Path`: the planner's path as lines and arcs, parametrised by arc length.

A line is (start, end); an arc is (centre, radius, start angle, sweep) where the start
angle is the polar angle of the arc's first point seen from its centre and the sweep is
positive for a left (counter-clockwise) turn. `at(s)` gives the pose s metres along the
path; `project(x, y)` the arc length of the point of the path nearest to (x, y) and the
signed cross-track error (left of the direction of travel positive).
"""

import math

from .messages import MAX_SEGMENTS, MAX_WAYPOINTS, SEGMENT_ARC


class Path:
    """A path from a `bikeloop::Path/v1` message."""

    def __init__(self, message):
        self.version = message.version
        self.tick = message.stamp.tick
        self.segments = []
        for seg in message.segments[:min(message.n_segments, MAX_SEGMENTS)]:
            a = list(seg.a)
            if seg.kind == SEGMENT_ARC:
                length = a[2] * abs(a[4])
                self.segments.append(("arc", a[:5], length))
            else:
                length = math.hypot(a[2] - a[0], a[3] - a[1])
                self.segments.append(("line", a[:4], length))
        self.waypoint_s_m = list(message.waypoint_s_m[:min(message.n_waypoints, MAX_WAYPOINTS)])
        self.starts = []
        total = 0.0
        for _, _, length in self.segments:
            self.starts.append(total)
            total += length
        self.length = total

    def at(self, s_m):
        """(x, y, heading) s_m metres along the path (clamped to its ends)."""
        s_m = min(max(s_m, 0.0), self.length)
        for (kind, a, length), start in zip(self.segments, self.starts):
            if s_m <= start + length or start == self.starts[-1]:
                return _pose_on(kind, a, min(s_m - start, length))
        return (0.0, 0.0, 0.0)

    def project(self, x, y, near_s=None, window_m=20.0):
        """(s, cross_track) of the point of the path nearest to (x, y). With `near_s`, only
        segments that overlap [near_s - window_m, near_s + window_m] are searched (where a
        path crosses itself, this keeps the projection on the right pass)."""
        best = None
        for (kind, a, length), start in zip(self.segments, self.starts):
            if near_s is not None and (start > near_s + window_m or start + length < near_s - window_m):
                continue
            along, cross = _project_on(kind, a, length, x, y)
            candidate = (abs(cross), start + along, cross)
            if best is None or candidate[0] < best[0]:
                best = candidate
        if best is None:
            return self.project(x, y)
        return best[1], best[2]


def _pose_on(kind, a, s):
    if kind == "line":
        heading = math.atan2(a[3] - a[1], a[2] - a[0])
        return (a[0] + s * math.cos(heading), a[1] + s * math.sin(heading), heading)
    cx, cy, r, start_angle, sweep = a
    turn = 1.0 if sweep > 0 else -1.0
    angle = start_angle + turn * s / r
    return (cx + r * math.cos(angle), cy + r * math.sin(angle), angle + turn * math.pi / 2)


def _project_on(kind, a, length, x, y):
    """(along, cross) of (x, y) on one segment, along clamped to [0, length]."""
    if kind == "line":
        tx, ty = (a[2] - a[0]) / max(length, 1e-12), (a[3] - a[1]) / max(length, 1e-12)
        px, py = x - a[0], y - a[1]
        along = min(max(px * tx + py * ty, 0.0), length)
        nx, ny = a[0] + along * tx, a[1] + along * ty
        side = tx * (y - ny) - ty * (x - nx)
        return along, math.copysign(math.hypot(x - nx, y - ny), side)
    cx, cy, r, start_angle, sweep = a
    turn = 1.0 if sweep > 0 else -1.0
    travelled = turn * (math.atan2(y - cy, x - cx) - start_angle)
    travelled %= 2 * math.pi
    swept = abs(sweep)
    if travelled > swept:  # outside the arc: the nearer end
        travelled = swept if travelled - swept < 2 * math.pi - travelled else 0.0
    along = travelled * r
    px, py, _ = _pose_on(kind, a, along)
    distance = math.hypot(x - px, y - py)
    inside = math.hypot(x - cx, y - cy) < r
    # Left of a left arc is towards its centre.
    side = 1.0 if inside == (turn > 0) else -1.0
    return along, side * distance
