"""`Node`: take a built-in node's place in a bikeloop run, from Python.

    node = bikeloop.Node.from_env()    # started by the launcher: [nodes.controller] or --node
    node.run(on_tick)                  # until the launcher says Stop

    node = bikeloop.Node(run_id, "controller")   # started by you (bikeloop run --external)

`Node` does the whole protocol of docs/protocol.md: it waits until the run is live (its
launcher holds the run's lock), opens the role's services with the documented QoS, waits
until its inputs have publishers, says Ready (protocol version and layout hash) until
Start, sends heartbeats from a background thread, stamps every message (`tick` and
`sim_time_s` of the input it answers, `seq` per publisher), notifies the event service
after every send, checks what it sends and receives (values and stamps), and returns when
Stop comes.

Roles: `controller` and `estimator`. (A planner of your own has to be written in Rust,
with `shell::serve_planner`; the sim cannot be replaced.)

`on_tick` is called once per control tick, in lockstep:
- controller: `on_tick(estimate, path) -> Command | (v_mps, omega_radps)`; call
  `node.replan(x, y, heading, next_waypoint)` inside it for a new path;
  `node.waypoints_passed` is what the sim's referee has counted (the index of the next
  waypoint to pass);
- estimator: `on_tick(odometry, scan) -> PoseEstimate` (`scan` is a `LidarScan` or None).
Only sim time exists here: the messages carry it; the package offers no wall-clock timers.

`node.log_scalar("heading_error", value)` and `node.log_text("...")` write the node's own
entities (under `/nodes/<role>/`) into its part of the run's Rerun recording, on the sim's
timelines, when the run is recorded (`BIKELOOP_RECORD`); the launcher merges the part.

SIGINT and SIGTERM end `run` as a Stop would: the report is written, the launcher is told
(Leaving), and the process exits with 130 or 143, without a traceback.
"""

import ctypes
import fcntl
import json
import math
import os
import signal
import sys
import threading
import time

from . import messages as m
from . import schema
from .errors import ProtocolError
from .path import Path

#: The roles a Python node can take.
ROLES = ("estimator", "controller")
#: What each role reads and writes (topic names, docs/protocol.md).
PORTS = {
    "estimator": (["odometry", "lidar_scan"], ["pose_estimate"]),
    "controller": (["path", "pose_estimate", "mission_status"], ["command", "replan_request"]),
}
#: The inputs whose publishers the handshake waits for.
WAIT_FOR = {"estimator": ["odometry", "lidar_scan"], "controller": ["path", "pose_estimate"]}
#: How long a node waits for its run to become live before it says so (it keeps waiting).
SAY_NO_RUN_AFTER_S = 2.0


def _iox2():
    try:
        import iceoryx2 as iox2
    except ImportError as e:
        raise ProtocolError("join", "cannot import iceoryx2: pip install iceoryx2==0.10.0") from e
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    return iox2


def env(name):
    """The launcher's environment variable `name` (one of schema.json's `environment`), or
    None when it is not set."""
    if name not in {v["name"] for v in schema.raw()["environment"]}:
        raise KeyError(name)
    return os.environ.get(name) or None


def _check_run_id(run_id):
    if not (1 <= len(run_id) <= schema.MAX_RUN_ID_LEN
            and all(c.isascii() and (c.isalnum() or c == "-") for c in run_id)):
        raise ProtocolError("join", f"run id {run_id!r}: 1 to {schema.MAX_RUN_ID_LEN} "
                            "ASCII letters, digits or '-'")


def run_lock_path(run_id):
    """Where the launcher of run `run_id` holds its lock (docs/protocol.md)."""
    return (schema.raw()["run_lock"].replace("<uid>", str(os.getuid()))
            .replace("<run_id>", run_id))


def _held(path):
    """(True, what the file says) when a process holds the lock file `path`."""
    try:
        with open(path, "r+") as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return True, f.read().strip()
            fcntl.flock(f, fcntl.LOCK_UN)
            return False, ""
    except OSError:
        return False, ""


def run_is_live(run_id):
    """True while a launcher runs run `run_id`."""
    return _held(run_lock_path(run_id))[0]


def live_runs():
    """The run ids that are live on this machine, sorted."""
    folder = os.path.dirname(run_lock_path("x"))
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    return sorted(n[:-5] for n in names
                  if n.endswith(".lock") and _held(os.path.join(folder, n))[0])


def _config(iox2, run_id):
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(f"bikeloop_{run_id}_")
    root = schema.raw()["iceoryx2_root"].replace("<uid>", str(os.getuid()))
    config.global_cfg.root_path = iox2.Path.new(root)
    return config


def _iox_node(iox2, run_id, name):
    return (iox2.NodeBuilder.new().name(iox2.NodeName.new(name)).config(_config(iox2, run_id))
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled).create(iox2.ServiceType.Ipc))


def _open(make, what, deadline_s=2.0):
    """Opens a service the launcher creates; for a moment after the run went live it may not
    exist yet."""
    deadline = time.monotonic() + deadline_s
    while True:
        try:
            return make()
        except Exception as e:  # iceoryx2's *OpenError: DoesNotExist right after the lock
            if time.monotonic() > deadline:
                raise ProtocolError("join", f"cannot open {what}: {e!r} (is the run live?)") from e
            time.sleep(0.01)


class _Port:
    """One topic: its publish-subscribe service opened with the documented QoS, and the
    event service of the same name (publishers notify after every send)."""

    def __init__(self, iox2, node, topic_name):
        self.iox2 = iox2
        self.name = topic_name
        topic = schema.topic(topic_name)
        self.cls = m.TYPES[topic["type"]]
        q = topic["qos"]
        name = iox2.ServiceName.new(topic_name)
        self.service = _open(lambda: (
            node.service_builder(name).publish_subscribe(self.cls)
            .history_size(q["history_size"])
            .subscriber_max_buffer_size(q["subscriber_max_buffer_size"])
            .enable_safe_overflow(q["enable_safe_overflow"])
            .subscriber_max_borrowed_samples(q["subscriber_max_borrowed_samples"])
            .max_publishers(q["max_publishers"])
            .max_subscribers(q["max_subscribers"])
            .open()), f"the service {topic_name!r}")
        self.events = _open(lambda: node.service_builder(name).event().open(),
                            f"the event service {topic_name!r}")
        self.sub = self.listener = self.pub = self.notifier = None
        self.seq = 0
        self.counters = {"sent": 0, "received": 0, "dropped": 0, "rejected": 0}

    def subscribe(self):
        self.listener = self.events.listener_builder().create()
        self.sub = self.service.subscriber_builder().create()

    def advertise(self):
        try:
            self.pub = self.service.publisher_builder().create()
            self.notifier = self.events.notifier_builder().create()
        except Exception as e:
            raise ProtocolError("join", f"cannot publish on {self.name!r}: {e!r}; the run "
                                "admits one publisher per node, so another process already "
                                "takes this role") from e

    def send(self, message):
        bad = m.invalid_field(message)
        if bad:
            raise ProtocolError("send", f"{self.name}: {type(message).__name__}.{bad} must be "
                                "finite and within its array (the receiver would reject it)")
        message.stamp.seq = self.seq
        self.pub.send_copy(message)
        self.notifier.notify()
        self.seq += 1
        self.counters["sent"] += 1

    def take(self, accept=None):
        """The next valid message that `accept` takes, or None. `accept(message)` returns
        True (take it), False (pass over it) or a string (reject it: counted)."""
        while True:
            sample = self.sub.receive()
            if sample is None:
                return None
            message = self.cls()
            ctypes.memmove(ctypes.byref(message), sample.payload_ptr, ctypes.sizeof(message))
            sample.delete()  # hand the slot back at once (the borrow limit is 2)
            if m.invalid_field(message):
                self.counters["rejected"] += 1
                continue
            verdict = True if accept is None else accept(message)
            if isinstance(verdict, str):
                self.counters["rejected"] += 1
                continue
            self.counters["received"] += 1
            if verdict:
                return message

    def wait(self, timeout_s):
        try:
            self.listener.timed_wait(self.iox2.Duration.from_secs_f64(timeout_s))
        except self.iox2.ListenerWaitError:
            pass  # a signal interrupted the wait: the caller looks at its flags again

    def has_publisher(self):
        return self.service.dynamic_config.number_of_publishers > 0

    def close(self):
        for port in (self.sub, self.listener, self.pub, self.notifier):
            if port is not None:
                port.delete()


class _StampRules:
    """What the node expects of its inputs' stamps (the Rust side's shell/src/stamps.rs):
    a control tick, sim time equal to tick / physics_rate_hz, ticks that only grow."""

    def __init__(self, physics_rate_hz, control_rate_hz):
        self.physics_rate_hz = physics_rate_hz
        self.ticks_per_control = max(1, round(physics_rate_hz / control_rate_hz))

    @classmethod
    def from_scenario(cls, path):
        if not path:
            return None
        try:
            import tomllib
            with open(path, "rb") as f:
                sim = tomllib.load(f).get("sim", {})
        except (OSError, ValueError, ImportError):
            return None
        return cls(float(sim.get("physics_rate_hz", 200.0)), float(sim.get("control_rate_hz", 50.0)))

    def after(self, stamp, last):
        if last is not None and stamp.tick <= last:
            return f"tick {stamp.tick} not after {last}"
        if stamp.tick % self.ticks_per_control:
            return f"tick {stamp.tick} is not a control tick"
        if stamp.sim_time_s != stamp.tick / self.physics_rate_hz:
            return f"sim_time_s {stamp.sim_time_s} is not tick {stamp.tick}'s"
        return True


class _Control(threading.Thread):
    """run_control on a thread of its own, with the node's one run_control publisher: Ready
    until Start, a heartbeat every `heartbeat_period` while the loop lives (it made progress,
    or it waits for input), Leaving when the node ends, and the launcher's Start, Stop and
    liveness into flags."""

    def __init__(self, run_id, role):
        super().__init__(name=f"{role}-control", daemon=True)
        self.run_id, self.role = run_id, role
        self.node_code = schema.code("node_ids", role)
        self.ready = threading.Event()
        self.started = threading.Event()
        self.stopped = threading.Event()
        self.stop_code = None
        self.launcher_gone = False
        self.failure = None
        self.progress = 0
        self.waiting = False
        self.outbox = []
        self.shutdown = threading.Event()
        self.port = None

    def run(self):
        try:
            self._serve()
        except Exception as e:  # reported by the loop
            self.failure = e

    def leave(self, code):
        """Says Leaving (the exit code this process exits with) before the thread ends."""
        kind = schema.code("control_kinds", "Leaving")
        self.outbox.append((kind, code, 0))

    def _say(self, port, kind, code=0, value=0):
        message = m.RunControl()
        message.kind, message.node = kind, self.node_code
        message.code, message.value = code, value
        port.send(message)

    def _serve(self):
        iox2 = _iox2()
        node = _iox_node(iox2, self.run_id, f"{self.role}-control")
        port = self.port = _Port(iox2, node, "run_control")
        port.subscribe()
        port.advertise()
        launcher = schema.code("node_ids", "launcher")
        ready, heartbeat = schema.code("control_kinds", "Ready"), schema.code("control_kinds", "Heartbeat")
        joined, heard = time.monotonic(), None
        next_ready = next_beat = 0.0
        last_progress = -1
        start, stop = schema.code("control_kinds", "Start"), schema.code("control_kinds", "Stop")
        while True:
            while self.outbox:
                self._say(port, *self.outbox.pop(0))
            if self.shutdown.is_set():
                break
            while (message := port.take()) is not None:
                if message.kind in (start, stop) and message.node != launcher:
                    port.counters["rejected"] += 1
                    port.counters["received"] -= 1
                    continue
                if message.node != launcher:
                    continue
                heard = time.monotonic()
                if message.kind == start:
                    self.started.set()
                elif message.kind == stop and self.stop_code is None:
                    self.stop_code = message.code
                    self.stopped.set()
            now = time.monotonic()
            silent = (now - heard > schema.seconds("hung_after") if heard is not None
                      else now - joined > schema.seconds("startup_timeout"))
            if silent:
                self.launcher_gone = True
                self.stopped.set()
            if self.ready.is_set() and not self.started.is_set() and now >= next_ready:
                self._say(port, ready, schema.PROTOCOL_VERSION, schema.LAYOUT_HASH)
                next_ready = now + schema.seconds("ready_period")
            elif self.started.is_set() and now >= next_beat:
                if self.progress != last_progress or self.waiting:
                    self._say(port, heartbeat, 0, self.progress)
                last_progress = self.progress
                next_beat = now + schema.seconds("heartbeat_period")
            # Sleep, not a listener wait: it lets the loop's thread have the GIL.
            time.sleep(0.005)
        port.close()


class Stopped(Exception):
    """The launcher said Stop (raised inside the loop, caught by `Node.run`)."""


class Interrupted(Stopped):
    """SIGINT or SIGTERM arrived (raised inside the loop, caught by `Node.run`)."""


class _Recorder:
    """The node's part of the run's Rerun recording: application id `bikeloop`, the run id as
    recording id, the sim's timelines (`tick` a sequence, `sim_time` a duration in seconds),
    entities under `/nodes/<role>/`."""

    def __init__(self, path, connect, run_id, role):
        import rerun as rr
        self.rr = rr
        self.rec = rr.RecordingStream("bikeloop", recording_id=run_id, send_properties=False)
        # The sim's timelines only: no wall-clock `log_time` (it would make the part differ
        # run to run, and the merge remark on an extra timeline).
        self.rec.set_log_time_enabled(False)
        sinks = [rr.FileSink(path)]
        if connect:
            sinks.append(rr.GrpcSink(connect))
        self.rec.set_sinks(*sinks)
        self.prefix = f"nodes/{role}"

    def at(self, tick, sim_time_s):
        self.rec.set_time("tick", sequence=int(tick))
        self.rec.set_time("sim_time", duration=float(sim_time_s))

    def scalar(self, name, value):
        self.rec.log(f"{self.prefix}/{name}", self.rr.Scalars(float(value)))

    def text(self, text, level):
        self.rec.log(f"{self.prefix}/log", self.rr.TextLog(text, level=level))

    def close(self):
        self.rec.flush()
        self.rec.disconnect()


class Node:
    """One node of a bikeloop run, in the role `role` (`estimator` or `controller`).

    `report`: where to write the node's report after Stop; `scenario`: the run's scenario
    file (its rates check the inputs' stamps); `record`, `connect`: the node's recording part
    and a live viewer (see `from_env`, which fills them all in). Raises ValueError for any
    other role, before it touches the bus."""

    def __init__(self, run_id: str, role: str, report: str = None, scenario: str = None,
                 record: str = None, connect: str = None, quiet: bool = False):
        if role not in ROLES:
            why = {"planner": "; a planner of your own must be written in Rust, with "
                              "shell::serve_planner",
                   "sim": "; the sim cannot be replaced"}.get(role, "")
            raise ValueError(f"role {role!r}: a Python node can only be the "
                             f"{' or the '.join(ROLES)}{why}")
        _check_run_id(run_id)
        self.run_id, self.role, self.report = run_id, role, report
        self.quiet = quiet
        self._say(f"joining run {run_id} as the {role} (iceoryx2 prefix bikeloop_{run_id}_)")
        self._wait_for_run()
        self.iox2 = _iox2()
        self._node = _iox_node(self.iox2, run_id, role)
        inputs, outputs = PORTS[role]
        self.ports = {name: _Port(self.iox2, self._node, name) for name in inputs + outputs}
        for name in inputs:
            self.ports[name].subscribe()
        for name in outputs:
            self.ports[name].advertise()
        self._control = _Control(run_id, role)
        self._control.start()
        self._rules = _StampRules.from_scenario(scenario)
        self._recording = (record, connect)
        self._recorder = None
        self.path = None
        self.waypoints_passed = 0
        self.waypoints_total = None
        self._stamp = None
        self._signal = None

    @classmethod
    def from_env(cls, role: str = None, **kwargs):
        """The node the launcher started: run id, role, scenario, report, recording and
        viewer from its `BIKELOOP_*` environment (docs/protocol.md)."""
        run_id = env("BIKELOOP_RUN_ID")
        if run_id is None:
            raise ProtocolError("join", "BIKELOOP_RUN_ID is not set: let the launcher start "
                                "this program (`bikeloop run --node controller='python3 "
                                f"{os.path.basename(sys.argv[0]) or 'my_node.py'}'`), or "
                                "give the run id of a `bikeloop run --external` yourself")
        return cls(run_id, role or env("BIKELOOP_ROLE"), report=env("BIKELOOP_REPORT"),
                   scenario=env("BIKELOOP_SCENARIO"), record=env("BIKELOOP_RECORD"),
                   connect=env("BIKELOOP_CONNECT"), **kwargs)

    def _say(self, text):
        if not self.quiet:
            print(f"bikeloop {self.role}: {text}", file=sys.stderr, flush=True)

    def _wait_for_run(self):
        """Waits until the run's launcher holds its lock; says so after a moment, naming
        the runs that are live, and gives up after the startup timeout."""
        joined = time.monotonic()
        said = False
        while not run_is_live(self.run_id):
            waited = time.monotonic() - joined
            others = ", ".join(live_runs()) or "none"
            if waited > schema.seconds("startup_timeout"):
                raise ProtocolError("join", f"no bikeloop run with id {self.run_id!r} started "
                                    f"within {waited:.0f} s (live runs: {others})")
            if not said and waited > SAY_NO_RUN_AFTER_S:
                self._say(f"no bikeloop run with id {self.run_id!r} is running (live runs: "
                          f"{others}); waiting up to {schema.seconds('startup_timeout'):g} s "
                          "for it to start")
                said = True
            time.sleep(0.05)

    # -- the protocol steps ---------------------------------------------------------------

    @property
    def stop_reason(self):
        """Why the launcher said Stop (`finished`, `node_failed`, ...), `interrupted` after
        SIGINT/SIGTERM, or None."""
        if self._signal is not None:
            return "interrupted"
        code = self._control.stop_code
        return None if code is None else schema.name_of("stop_reasons", code)

    def _check(self, step):
        if self._signal is not None:
            raise Interrupted()
        if self._control.failure is not None:
            raise ProtocolError(step, f"the control thread failed: {self._control.failure}")
        if self._control.launcher_gone:
            raise ProtocolError(step, f"the launcher of run {self.run_id!r} fell silent: is "
                                "`bikeloop run` still running?")
        if self._control.stopped.is_set():
            raise Stopped()

    def handshake(self):
        """Waits for a publisher on every input, says Ready, and waits for Start (as long as
        the launcher is heard; see the module docs)."""
        for name in WAIT_FOR[self.role]:
            port = self.ports[name]
            while not port.has_publisher():
                self._check("handshake")
                time.sleep(0.005)
            port.sub.has_samples()  # attach to the publisher now
        self._control.ready.set()
        while not self._control.started.wait(0.005):
            self._check("start")

    def wait_for(self, topic, accept=lambda message: True, what=None):
        """The next message on `topic` that `accept`s (True takes it, False passes over it,
        a string rejects it: counted); `ProtocolError` after the lockstep timeout, `Stopped`
        when the launcher says Stop."""
        port = self.ports[topic]
        deadline = time.monotonic() + schema.seconds("lockstep_timeout")
        self._control.waiting = True
        try:
            while True:
                message = port.take(accept)
                if message is not None:
                    self._control.progress += 1
                    return message
                self._check("lockstep")
                if time.monotonic() > deadline:
                    raise ProtocolError("lockstep", f"no {what or topic} for "
                                        f"{schema.seconds('lockstep_timeout'):g} s")
                port.wait(schema.seconds("wait_slice"))
        finally:
            self._control.waiting = False

    def replan(self, x_m, y_m, heading_rad, next_waypoint):
        """Controller only: asks the planner for a path from (x, y, heading) through the
        mission waypoints from `next_waypoint` (0-based; `self.waypoints_passed` is the
        referee's count) on; returns it (also `self.path`)."""
        request = m.ReplanRequest()
        request.stamp.tick, request.stamp.sim_time_s = self._stamp
        request.x_m, request.y_m, request.heading_rad = x_m, y_m, heading_rad
        request.next_waypoint = next_waypoint
        self.ports["replan_request"].send(request)
        wanted = self.path.version + 1
        message = self.wait_for("path", lambda p: p.version == wanted, "re-planned path")
        self.path = Path(message)
        return self.path

    def log_scalar(self, name, value):
        """Records `value` as `/nodes/<role>/<name>` at the current tick (when recorded)."""
        recorder = self._recorder_now()
        if recorder is not None:
            recorder.scalar(name, value)

    def log_text(self, text, level="INFO"):
        """Records a line of `/nodes/<role>/log` at the current tick (when recorded)."""
        recorder = self._recorder_now()
        if recorder is not None:
            recorder.text(text, level)

    def _recorder_now(self):
        path, connect = self._recording
        if path is None:
            return None
        if self._recorder is None:
            try:
                self._recorder = _Recorder(path, connect, self.run_id, self.role)
            except ImportError:
                self._say("cannot record: pip install rerun-sdk==0.36.3 (the run goes on)")
                self._recording = (None, None)
                return None
        if self._stamp is not None:
            self._recorder.at(*self._stamp)
        return self._recorder

    def _take_status(self):
        while (status := self.ports["mission_status"].take()) is not None:
            self.waypoints_passed = status.waypoints_passed
            self.waypoints_total = status.waypoints_total

    def run(self, on_tick):
        """The lockstep loop (see the module docs) until Stop; returns the stop reason.
        After SIGINT or SIGTERM it exits the process (130, 143) once the report is
        written."""
        previous = self._catch_signals()
        exit_code = 1  # what Leaving says if the loop ends any other way than by Stop
        try:
            self.handshake()
            last = None
            if self.role == "controller":
                self.path = Path(self.wait_for("path", lambda p: p.version == 0, "mission path"))
                while True:
                    estimate = self.wait_for("pose_estimate", self._after(last), "pose estimate")
                    last = estimate.stamp.tick
                    self._stamp = (estimate.stamp.tick, estimate.stamp.sim_time_s)
                    self._take_status()
                    self._send_command(on_tick(estimate, self.path))
            else:  # the estimator (ROLES has no other)
                while True:
                    odometry = self.wait_for("odometry", self._after(last), "odometry")
                    tick = last = odometry.stamp.tick
                    self._stamp = (tick, odometry.stamp.sim_time_s)
                    scan = (self.wait_for("lidar_scan", lambda s: s.stamp.tick == tick
                                          or f"expected tick {tick}", "lidar scan")
                            if odometry.scan_follows else None)
                    estimate = on_tick(odometry, scan)
                    estimate.stamp.tick, estimate.stamp.sim_time_s = tick, odometry.stamp.sim_time_s
                    self.ports["pose_estimate"].send(estimate)
        except Stopped:
            exit_code = 0
        except SystemExit as e:  # on_tick ended the program: say with which code
            exit_code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
            raise
        finally:
            self._restore_signals(previous)
            code = (128 + self._signal) if self._signal is not None else exit_code
            try:
                self.write_report()
            finally:
                self._control.leave(code)
                self.close()
        if self._signal is not None:
            self._say(f"interrupted by {signal.Signals(self._signal).name}: report written, "
                      f"exiting with {128 + self._signal}")
            raise SystemExit(128 + self._signal)
        return self.stop_reason

    def _after(self, last):
        if self._rules is None:
            return lambda message: message.stamp.tick > (last if last is not None else -1) or (
                f"tick {message.stamp.tick} not after {last}")
        return lambda message: self._rules.after(message.stamp, last)

    def _catch_signals(self):
        """SIGINT and SIGTERM set a flag that the loop sees at its next wait."""
        if threading.current_thread() is not threading.main_thread():
            return None

        def on_signal(signum, _frame):
            if self._signal is None:
                self._signal = signum

        return {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}

    @staticmethod
    def _restore_signals(previous):
        for s, handler in (previous or {}).items():
            signal.signal(s, handler)

    def _send_command(self, reply):
        if isinstance(reply, m.Command):
            command = reply
        else:
            command = m.Command()
            command.v_mps, command.omega_radps = reply
        command.stamp.tick, command.stamp.sim_time_s = self._stamp
        self.ports["command"].send(command)

    def write_report(self):
        """Writes the node's report (its port counters, docs/protocol.md) to `report`, whole
        or not at all (a temporary file, renamed); nothing when there is none."""
        if not self.report:
            return
        inputs, _ = PORTS[self.role]
        topics = {f"{name} ({'in' if name in inputs else 'out'})": dict(port.counters)
                  for name, port in self.ports.items()}
        if self._control.port is not None:
            topics["run_control (in)"] = dict(self._control.port.counters)
        temporary = f"{self.report}.tmp"
        with open(temporary, "w") as f:
            json.dump({"topics": topics}, f, indent=2)
        os.replace(temporary, self.report)

    def close(self):
        """Ends the control thread (after it said what it was given) and closes every port
        and the recording."""
        self._control.shutdown.set()
        if self._control.is_alive():
            self._control.join(timeout=2.0)
        for port in self.ports.values():
            port.close()
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None

    def counters(self):
        """Per topic: sent, received, dropped, rejected."""
        return {name: dict(port.counters) for name, port in self.ports.items()}


def command(v_mps, omega_radps, target=(0.0, 0.0), cross_track_m=0.0, progress_m=0.0,
            segment_idx=0, finished=False):
    """A Command (the stamp is filled in by `Node`)."""
    c = m.Command()
    c.v_mps, c.omega_radps = v_mps, omega_radps
    c.target_x_m, c.target_y_m = target
    c.cross_track_m, c.progress_m = cross_track_m, progress_m
    c.segment_idx, c.finished = segment_idx, int(finished)
    return c


def estimate(x_m, y_m, heading_rad, covariance, **counters):
    """A PoseEstimate (the stamp is filled in by `Node`); `covariance` is 9 numbers, row-major."""
    e = m.PoseEstimate()
    e.x_m, e.y_m, e.heading_rad = x_m, y_m, heading_rad
    for i, value in enumerate(covariance):
        e.covariance[i] = value
    for name, value in counters.items():
        setattr(e, name, value)
    return e


def wrap_angle(angle):
    """An angle in (-pi, pi]."""
    wrapped = math.remainder(angle, 2 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped
