#!/usr/bin/env python3
"""An outside controller that breaks the node protocol on purpose, for the launcher's tests.

    bad_node.py --run-id ID --mode no-ready|wrong-id|silent|die

- no-ready: joins the run (opens its ports) but never says Ready;
- wrong-id: says Ready as node 5 (no such role; v1 of the protocol had 5 External);
- silent: answers 20 ticks, then stops answering and heartbeating (stuck in its own code);
- die: answers 20 ticks, then exits without a word.
"""

import argparse
import os
import sys
import time

import bikeloop


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--run-id", required=True)
    parser.add_argument("--mode", required=True, choices=["no-ready", "wrong-id", "silent", "die"])
    args = parser.parse_args()
    node = bikeloop.Node(args.run_id, "controller")
    if args.mode == "no-ready":
        time.sleep(120)
        return
    if args.mode == "wrong-id":
        node._control.node_code = 5
        node.run(lambda estimate, path: (0.0, 0.0))
        return
    ticks = 0

    def on_tick(estimate, path):
        nonlocal ticks
        ticks += 1
        if ticks > 20:
            if args.mode == "die":
                os._exit(1)
            time.sleep(120)  # stuck: neither progressing nor waiting, so no heartbeats
        return (1.0, 0.0)

    node.run(on_tick)


if __name__ == "__main__":
    sys.exit(main())
