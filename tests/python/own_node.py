#!/usr/bin/env python3
"""A controller of your own for the launcher's tests, started by `bikeloop run --node`.

    own_node.py MODE

- pursue: the pure-pursuit example's law (examples/python/controller.py), logging its
  heading error as `/nodes/controller/heading_error` and a line of text per waypoint
  passed into the run's recording (when recorded);
- stamps: the same, but before each command it sends one with an impossible stamp (tick
  2^64-1, sim time -1e300), which the sim must reject and count;
- early-exit: answers 20 ticks, then exits 0 before the run's end;
- slow: answers the first 40 ticks 50 ms late (to keep a lockstep run alive for 2 s);
- timestamp: the pursuit law, whose recording part sets `sim_time` as a timestamp
  instead of the sim's duration (a user's mistake: the merge must leave this part out
  with a warning and keep the run's results);
- fail-at-end: the pursuit law, then after Stop prints a line and exits 1 (as a node that
  cannot write its report would);
- layout: the pursuit law, whose recording part brings a layout of its own (the merge keeps
  the sim's and says it left this one out).
"""

import importlib.util
import math
import os
import sys
import time

import bikeloop

HERE = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location(
    "controller_example", os.path.join(HERE, "..", "..", "examples", "python", "controller.py"))
example = importlib.util.module_from_spec(spec)
spec.loader.exec_module(example)


def main():
    mode = sys.argv[1]
    node = bikeloop.Node.from_env("controller")
    law = example.PurePursuit()
    ticks = 0
    passed = 0
    if mode == "timestamp":
        recorder = node._recorder_now()

        def at(tick, sim_time_s):
            recorder.rec.set_time("tick", sequence=int(tick))
            recorder.rec.set_time("sim_time", timestamp=float(sim_time_s))

        recorder.at = at
    if mode == "layout":
        import rerun.blueprint as rrb
        recorder = node._recorder_now()
        recorder.rec.send_blueprint(rrb.Blueprint(rrb.TimeSeriesView(origin="/nodes")))

    def on_tick(estimate, path):
        nonlocal ticks, passed
        ticks += 1
        command = law.on_tick(estimate, path)
        heading_error = bikeloop.wrap_angle(
            math.atan2(command.target_y_m - estimate.y_m, command.target_x_m - estimate.x_m)
            - estimate.heading_rad)
        node.log_scalar("heading_error", heading_error)
        if node.waypoints_passed != passed:
            passed = node.waypoints_passed
            node.log_text(f"the referee counts {passed} waypoint(s) passed")
        if mode == "stamps":
            forged = bikeloop.messages.Command()
            forged.stamp.tick, forged.stamp.sim_time_s = 2**64 - 1, -1e300
            node.ports["command"].send(forged)
        if mode == "early-exit" and ticks > 20:
            sys.exit(0)
        if mode == "slow" and ticks <= 40:
            time.sleep(0.05)
        return command

    reason = node.run(on_tick)
    if mode == "fail-at-end":
        print("own_node: something went wrong at the end", file=sys.stderr)
        sys.exit(1)
    print(f"own_node: stopped ({reason}) after {ticks} ticks, {passed} waypoints passed")


if __name__ == "__main__":
    main()
