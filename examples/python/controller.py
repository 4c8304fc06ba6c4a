#!/usr/bin/env python3
"""A pure-pursuit controller in place of bikeloop's built-in one.

    bikeloop run --node controller='.venv/bin/python examples/python/controller.py'

or, started by hand (for a debugger):

    bikeloop run --external controller          # prints the run id; then, in another shell:
    .venv/bin/python examples/python/controller.py --run-id ID

Each tick it projects the estimate onto the path (near where it was last), takes the point
LOOKAHEAD_M further along, and steers on the arc through it (Coulter 1992): curvature
2 sin(alpha) / L, alpha the angle to that point from the heading. The turn rate is
limited to the vehicle's lateral acceleration.
"""

import argparse
import math
import sys

import bikeloop

LOOKAHEAD_M = 3.0          # how far ahead on the path to aim [m]
SPEED_MPS = 5.0            # the mission's cruise speed [m/s]
MAX_LATERAL_MPS2 = 5.0     # the vehicle's lateral acceleration limit [m/s^2]


class PurePursuit:
    def __init__(self):
        self.s_m = 0.0     # progress along the path, kept monotone near the last one

    def on_tick(self, estimate, path):
        x, y, heading = estimate.x_m, estimate.y_m, estimate.heading_rad
        self.s_m, cross_track_m = path.project(x, y, near_s=self.s_m)
        target_x, target_y, _ = path.at(self.s_m + LOOKAHEAD_M)
        alpha = bikeloop.wrap_angle(math.atan2(target_y - y, target_x - x) - heading)
        distance_m = max(math.hypot(target_x - x, target_y - y), 1e-6)
        omega = SPEED_MPS * 2.0 * math.sin(alpha) / distance_m
        omega_max = MAX_LATERAL_MPS2 / SPEED_MPS
        omega = max(-omega_max, min(omega_max, omega))
        finished = self.s_m >= path.length - 0.5
        return bikeloop.command(0.0 if finished else SPEED_MPS, omega,
                                target=(target_x, target_y), cross_track_m=cross_track_m,
                                progress_m=self.s_m, finished=finished)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run-id", help="the run to join (default: $BIKELOOP_RUN_ID, set "
                        "when the launcher starts this program)")
    parser.add_argument("--report", help="where the launcher reads this node's counters")
    args, _ = parser.parse_known_args()  # the rest of the printed `bikeloop node` line
    try:
        if args.run_id:
            node = bikeloop.Node(args.run_id, "controller", report=args.report)
        else:
            node = bikeloop.Node.from_env("controller")
        reason = node.run(PurePursuit().on_tick)
    except bikeloop.BikeloopError as e:
        sys.exit(f"controller: {e}")
    print(f"controller: stopped ({reason})")


if __name__ == "__main__":
    main()
