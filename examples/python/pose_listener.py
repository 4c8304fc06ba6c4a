#!/usr/bin/env python3
"""Prints the pose estimates of a live bikeloop run, read over iceoryx2 shared memory.

    python pose_listener.py --run-id ID [--count N] [--timeout S]

A foreign subscriber to the estimator's `pose_estimate` topic, written against the PyPI
package iceoryx2==0.10.0 (the exact version the Rust side links; another version cannot
open the services). It

1. builds the run's iceoryx2 config: built-in defaults with `global.prefix` =
   `bikeloop_<run_id>_` and `global.root_path` = `/dev/shm/bikeloop-<uid>/`
   (bus/src/topic.rs, `run_prefix`/`run_config`/`runs_root`);
2. waits until the run has created the publish-subscribe service and the event service
   `pose_estimate`, *opening* them (never creating: a service created here with other
   settings would make the Rust nodes fail to open it, see topic.rs);
3. subscribes, sleeps on the event listener through a WaitSet (no busy spin) and prints
   one line per pose:
   `tick=<tick> t=<sim_time_s> x=<x_m> y=<y_m> heading=<heading_rad> sigma_x=<sqrt(P00)>`.

Exit codes: 0 after N poses, 1 on timeout or a bus error, 2 on bad arguments or a ctypes
layout that differs from the Rust one, 130 when interrupted (SIGINT/SIGTERM).

The message layout is the Rust `#[repr(C)]` layout of `bikeloop::PoseEstimate/v3`,
declared with the `wire!` macro (bus/src/wire.rs) in bus/src/messages.rs and listed in
docs/protocol.md (`bikeloop bus schema` prints it). iceoryx2 matches a payload by its type
name, size and alignment only, never by its fields, so the offsets are checked here at
start-up.
"""

import argparse
import ctypes
import math
import os
import re
import signal
import sys
import time

#: The topic's service name (`Topic::PoseEstimate.service_name()`).
SERVICE_NAME = "pose_estimate"
#: Name of this program's iceoryx2 node (shown by `Node::list`).
NODE_NAME = "pose-listener"
#: Longest run id the Rust side accepts (`MAX_RUN_ID_LEN`).
MAX_RUN_ID_LEN = 32
#: How often to retry opening the services while the run has not created them yet.
OPEN_RETRY_S = 0.02
#: Open errors that can go away by themselves while the run starts (or is torn down).
TRANSIENT_OPEN_ERRORS = {"DoesNotExist", "IsMarkedForDestruction", "HangsInCreation",
                         "ServiceInCorruptedState"}

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class Stamp(ctypes.Structure):
    """`bikeloop::Stamp/v1`: the header of every bikeloop message (24 bytes)."""

    _fields_ = [
        ("tick", ctypes.c_uint64),        # sim physics tick
        ("sim_time_s", ctypes.c_double),  # sim time of that tick [s]
        ("seq", ctypes.c_uint64),         # per-publisher sequence number, from 0
    ]

    @staticmethod
    def type_name() -> str:
        return "bikeloop::Stamp/v1"


class PoseEstimate(ctypes.Structure):
    """`bikeloop::PoseEstimate/v3`: the estimator's EKF state after one tick (184 bytes)."""

    _fields_ = [
        ("stamp", Stamp),
        ("x_m", ctypes.c_double),              # world frame [m]
        ("y_m", ctypes.c_double),              # world frame [m]
        ("heading_rad", ctypes.c_double),      # world frame [rad]
        ("covariance", ctypes.c_double * 9),   # of (x, y, heading), row-major 3x3
        ("updates", ctypes.c_uint64),          # accepted landmark updates so far
        ("gated", ctypes.c_uint64),            # observations rejected by the chi-square gate
        ("rejected_invalid", ctypes.c_uint64), # observations rejected as invalid
        ("nis_sum", ctypes.c_double),          # sum of the NIS of accepted updates
        ("nis_count", ctypes.c_uint64),        # terms in nis_sum
        ("reinitialisations", ctypes.c_uint64),  # re-initialisations from the lidar so far
        ("divergences", ctypes.c_uint64),        # divergences the estimator declared so far
        ("inflated", ctypes.c_uint64),           # of the updates, those a soft gate inflated
    ]

    @staticmethod
    def type_name() -> str:
        # Must equal the Rust #[type_name("...")] exactly, or the open fails with
        # IncompatibleTypes (and without this method iceoryx2 would use "PoseEstimate").
        return "bikeloop::PoseEstimate/v3"


#: The Rust layout (`bikeloop bus schema`, docs/protocol.md): type -> (size, {field: offset}).
RUST_LAYOUT = {
    Stamp: (24, {"tick": 0, "sim_time_s": 8, "seq": 16}),
    PoseEstimate: (184, {"stamp": 0, "x_m": 24, "y_m": 32, "heading_rad": 40,
                         "covariance": 48, "updates": 120, "gated": 128,
                         "rejected_invalid": 136, "nis_sum": 144, "nis_count": 152,
                         "reinitialisations": 160, "divergences": 168, "inflated": 176}),
}
RUST_ALIGNMENT = 8


class ListenerError(Exception):
    """A failure to report in one line, with the exit code to use."""

    def __init__(self, message: str, exit_code: int = EXIT_FAILED):
        super().__init__(message)
        self.exit_code = exit_code


def check_layout() -> None:
    """Raises ListenerError if a ctypes structure differs from the documented Rust layout."""
    problems = []
    for cls, (size, offsets) in RUST_LAYOUT.items():
        if ctypes.sizeof(cls) != size:
            problems.append(f"ctypes.sizeof({cls.__name__}) = {ctypes.sizeof(cls)}, "
                            f"Rust size_of = {size}")
        if ctypes.alignment(cls) != RUST_ALIGNMENT:
            problems.append(f"ctypes.alignment({cls.__name__}) = {ctypes.alignment(cls)}, "
                            f"Rust align_of = {RUST_ALIGNMENT}")
        for field, offset in offsets.items():
            actual = getattr(cls, field).offset
            if actual != offset:
                problems.append(f"{cls.__name__}.{field} at offset {actual}, Rust offset {offset}")
        # Like the Rust compile-time check in `wire!`: the fields fill the type, so there is
        # no hidden padding.
        field_bytes = sum(ctypes.sizeof(ftype) for _, ftype in cls._fields_)
        if field_bytes != ctypes.sizeof(cls):
            problems.append(f"the fields of {cls.__name__} add up to {field_bytes} bytes, "
                            f"not {ctypes.sizeof(cls)} (implicit padding)")
    if problems:
        raise ListenerError(
            "the ctypes layout does not match bikeloop::PoseEstimate/v3 in bus/src/messages.rs:\n  "
            + "\n  ".join(problems), EXIT_BAD_INPUT)


def run_prefix(run_id: str) -> str:
    """The run's iceoryx2 prefix, `bikeloop_<run_id>_`, with the Rust side's checks."""
    if not 1 <= len(run_id) <= MAX_RUN_ID_LEN:
        raise ListenerError(f"run id {run_id!r} must be 1 to {MAX_RUN_ID_LEN} characters long "
                            f"(got {len(run_id)})", EXIT_BAD_INPUT)
    if not re.fullmatch(r"[A-Za-z0-9-]+", run_id):
        raise ListenerError(f"run id {run_id!r} may contain only ASCII letters, digits and '-'",
                            EXIT_BAD_INPUT)
    return f"bikeloop_{run_id}_"


def run_config(iox2, run_id: str):
    """Built-in defaults (like Rust `Config::default()`, no iceoryx2.toml) plus the prefix and
    the root path of this user's runs."""
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(run_prefix(run_id))
    config.global_cfg.root_path = iox2.Path.new(f"/dev/shm/bikeloop-{os.getuid()}/")
    return config


def open_services(iox2, node, deadline: float, run_id: str):
    """Opens the `pose_estimate` publish-subscribe and event services, retrying until the
    run has created them or `deadline` (time.monotonic()) passes.

    `open()` with no QoS set accepts the service exactly as the Rust side created it
    (iceoryx2 checks only explicitly set values, as minimums). It never creates it: a
    Python-created service would be removed again when this program exits, or, worse,
    make the estimator's `open_or_create` fail if its settings were smaller.
    """
    name = iox2.ServiceName.new(SERVICE_NAME)
    openers = [
        ("publish-subscribe", lambda: node.service_builder(name)
            .publish_subscribe(PoseEstimate).open()),
        ("event", lambda: node.service_builder(name).event().open()),
    ]
    services = []
    for pattern, opener in openers:
        last_error = None
        while True:
            try:
                services.append(opener())
                break
            except (iox2.PublishSubscribeOpenError, iox2.EventOpenError) as e:
                reason = str(e.args[0]) if e.args else repr(e)
                if reason == "Interrupt":
                    raise KeyboardInterrupt from e
                if reason not in TRANSIENT_OPEN_ERRORS:
                    hint = ""
                    if reason == "IncompatibleTypes":
                        hint = (" (the run's payload type differs from "
                                f"{PoseEstimate.type_name()!r}, {ctypes.sizeof(PoseEstimate)} bytes:"
                                " is this listener older or newer than the bikeloop binary?)")
                    raise ListenerError(f"cannot open the {pattern} service {SERVICE_NAME!r} "
                                        f"of run {run_id!r}: {reason}{hint}") from e
                last_error = reason
            if time.monotonic() >= deadline:
                what = ("it does not exist: is `bikeloop run --run-id " + run_id + "` running?"
                        if last_error == "DoesNotExist" else f"last error: {last_error}")
                raise ListenerError(f"timed out waiting for the {pattern} service "
                                    f"{SERVICE_NAME!r} of run {run_id!r}; {what}")
            time.sleep(OPEN_RETRY_S)
    return services


def format_pose(pose: PoseEstimate) -> str:
    """One output line; sigma_x is the standard deviation of x, sqrt(P[0][0])."""
    p00 = pose.covariance[0]
    sigma_x = math.sqrt(p00) if p00 >= 0.0 else float("nan")
    return (f"tick={pose.stamp.tick} t={pose.stamp.sim_time_s:.3f} x={pose.x_m:.4f} "
            f"y={pose.y_m:.4f} heading={pose.heading_rad:.4f} sigma_x={sigma_x:.4f}")


def listen(run_id: str, count: int, timeout_s: float) -> int:
    """Attaches to run `run_id` and prints `count` poses; see the module docs."""
    check_layout()
    config_prefix = run_prefix(run_id)
    deadline = time.monotonic() + timeout_s
    try:
        import iceoryx2 as iox2
    except ImportError as e:
        raise ListenerError("cannot import iceoryx2: pip install iceoryx2==0.10.0 "
                            "(or run scripts/install-python.sh and use .venv/bin/python)",
                            EXIT_BAD_INPUT) from e
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)

    node = (iox2.NodeBuilder.new().name(iox2.NodeName.new(NODE_NAME))
            .config(run_config(iox2, run_id)).create(iox2.ServiceType.Ipc))
    print(f"pose_listener: waiting for service {SERVICE_NAME!r} of run {run_id!r} "
          f"(prefix {config_prefix!r}, timeout {timeout_s:g} s)", file=sys.stderr, flush=True)
    pubsub, event = open_services(iox2, node, deadline, run_id)
    subscriber = pubsub.subscriber_builder().create()
    listener = event.listener_builder().create()
    # The estimator notifies the event service after every sample; the WaitSet sleeps on it.
    waitset = iox2.WaitSetBuilder.new().create(iox2.ServiceType.Ipc)
    guard = waitset.attach_notification(listener)
    print(f"pose_listener: subscribed to {SERVICE_NAME!r} ({PoseEstimate.type_name()}, "
          f"{ctypes.sizeof(PoseEstimate)} bytes)", file=sys.stderr, flush=True)

    received = 0
    skipped = 0
    last_seq = None
    pose = PoseEstimate()
    while True:
        # Drain before sleeping: the publisher notifies only after its sample is queued,
        # so no wake-up is lost.
        while received < count:
            sample = subscriber.receive()
            if sample is None:
                break
            ctypes.memmove(ctypes.byref(pose), sample.payload_ptr, ctypes.sizeof(pose))
            sample.delete()  # hand the slot back at once (the borrow limit is 2)
            if last_seq is not None and pose.stamp.seq > last_seq + 1:
                skipped += pose.stamp.seq - last_seq - 1  # the queue of 16 overflowed
            last_seq = pose.stamp.seq
            print(format_pose(pose), flush=True)
            received += 1
        if received >= count:
            break
        left = deadline - time.monotonic()
        if left <= 0.0:
            raise ListenerError(f"timed out after {timeout_s:g} s: received {received} of "
                                f"{count} poses from run {run_id!r} (did the run end?)")
        ids, result = waitset.wait_and_process_with_timeout(iox2.Duration.from_secs_f64(left))
        if result in (iox2.WaitSetRunResult.Interrupt, iox2.WaitSetRunResult.TerminationRequest):
            raise KeyboardInterrupt
        for attachment in ids:
            if attachment.has_event_from(guard):
                listener.try_wait()  # consume, or the WaitSet wakes again at once
    if skipped:
        print(f"pose_listener: {skipped} poses skipped (this reader was slower than the run)",
              file=sys.stderr, flush=True)
    return EXIT_OK


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="Print the pose estimates of a live `bikeloop run --run-id ID`.")
    parser.add_argument("--run-id", required=True, help="the run id given to `bikeloop run`")
    parser.add_argument("--count", type=int, default=10, help="poses to print (default 10)")
    parser.add_argument("--timeout", type=float, default=30.0,
                        help="seconds to wait for the run and its poses (default 30)")
    args = parser.parse_args(argv)
    # SIGTERM before the WaitSet takes over the signals (it does so on its first wait):
    # unwind normally so the iceoryx2 node is dropped and leaves no stale files.
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    if args.count < 1:
        parser.error("--count must be >= 1")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        parser.error("--timeout must be a finite number > 0")
    try:
        return listen(args.run_id, args.count, args.timeout)
    except ListenerError as e:
        print(f"pose_listener: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("pose_listener: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `| head -3`: the reader is gone, nothing left to say
        sys.stderr.close()
        return EXIT_OK


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
