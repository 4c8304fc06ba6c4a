"""`Node`: take a built-in node's place in a bikeloop run, from Python.

    node = bikeloop.Node(run_id, "controller")
    node.run(on_tick)          # until the launcher says Stop

`Node` does the whole protocol of docs/protocol.md: it opens the role's services with the
documented QoS, waits until its inputs have publishers, says Ready (protocol version and
layout hash) until Start, sends heartbeats from a background thread, stamps every message
(`tick` and `sim_time_s` of the input it answers, `seq` per publisher), notifies the event
service after every send, checks what it sends and receives, and returns when Stop comes.

Roles: `controller` and `estimator`. (A planner of your own has to be written in Rust,
with `shell::serve_planner`; the sim cannot be replaced.)

Waiting for Start, it has no deadline of its own while it hears the launcher, which
heartbeats from the launch on. It gives up (`ProtocolError`) once the launcher has been
silent for `hung_after`, or, when it has not heard the launcher at all, `startup_timeout`
after it joined: the protocol's value from `schema.json`, not `--startup-timeout`.

`on_tick` is called once per control tick, in lockstep:
- controller: `on_tick(estimate, path) -> Command | (v_mps, omega_radps)`; call
  `node.replan(x, y, heading, next_waypoint)` inside it for a new path;
- estimator: `on_tick(odometry, scan) -> PoseEstimate` (`scan` is a `LidarScan` or None).
Only sim time exists here: the messages carry it; the package offers no wall-clock timers.
"""

import ctypes
import json
import math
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
    "controller": (["path", "pose_estimate"], ["command", "replan_request"]),
}
#: The inputs whose publishers the handshake waits for.
WAIT_FOR = {"estimator": ["odometry", "lidar_scan"], "controller": ["path", "pose_estimate"]}


def _iox2():
    try:
        import iceoryx2 as iox2
    except ImportError as e:
        raise ProtocolError("join", "cannot import iceoryx2: pip install iceoryx2==0.10.0") from e
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    return iox2


def _config(iox2, run_id):
    if not (1 <= len(run_id) <= schema.MAX_RUN_ID_LEN
            and all(c.isascii() and (c.isalnum() or c == "-") for c in run_id)):
        raise ProtocolError("join", f"run id {run_id!r}: 1 to {schema.MAX_RUN_ID_LEN} "
                            "ASCII letters, digits or '-'")
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(f"bikeloop_{run_id}_")
    return config


def _iox_node(iox2, run_id, name):
    return (iox2.NodeBuilder.new().name(iox2.NodeName.new(name)).config(_config(iox2, run_id))
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled).create(iox2.ServiceType.Ipc))


class _Port:
    """One topic: its publish-subscribe service opened or created with the documented QoS,
    and the event service of the same name (publishers notify after every send)."""

    def __init__(self, iox2, node, topic_name):
        self.iox2 = iox2
        self.name = topic_name
        topic = schema.topic(topic_name)
        self.cls = m.TYPES[topic["type"]]
        q = topic["qos"]
        name = iox2.ServiceName.new(topic_name)
        self.service = (node.service_builder(name).publish_subscribe(self.cls)
                        .history_size(q["history_size"])
                        .subscriber_max_buffer_size(q["subscriber_max_buffer_size"])
                        .enable_safe_overflow(q["enable_safe_overflow"])
                        .subscriber_max_borrowed_samples(q["subscriber_max_borrowed_samples"])
                        .max_publishers(q["max_publishers"])
                        .max_subscribers(q["max_subscribers"])
                        .open_or_create())
        self.events = node.service_builder(name).event().open_or_create()
        self.sub = self.listener = self.pub = self.notifier = None
        self.seq = 0
        self.counters = {"sent": 0, "received": 0, "dropped": 0, "rejected": 0}
        self.last_seq = {}

    def subscribe(self):
        self.listener = self.events.listener_builder().create()
        self.sub = self.service.subscriber_builder().create()

    def advertise(self):
        self.pub = self.service.publisher_builder().create()
        self.notifier = self.events.notifier_builder().create()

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

    def take(self):
        """The next valid message, or None."""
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
            self.counters["received"] += 1
            return message

    def wait(self, timeout_s):
        self.listener.timed_wait(self.iox2.Duration.from_secs_f64(timeout_s))

    def has_publisher(self):
        return self.service.dynamic_config.number_of_publishers > 0

    def close(self):
        for port in (self.sub, self.listener, self.pub, self.notifier):
            if port is not None:
                port.delete()


class _Control(threading.Thread):
    """run_control on a thread of its own: Ready until Start, a heartbeat every
    `heartbeat_period` while the loop lives (it made progress, or it waits for input), and
    the launcher's Start, Stop and liveness into flags."""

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
        self.shutdown = threading.Event()

    def run(self):
        try:
            self._serve()
        except Exception as e:  # reported by the loop
            self.failure = e

    def _say(self, port, kind, code=0, value=0):
        message = m.RunControl()
        message.kind, message.node = schema.code("control_kinds", kind), self.node_code
        message.code, message.value = code, value
        port.send(message)

    def _serve(self):
        iox2 = _iox2()
        node = _iox_node(iox2, self.run_id, f"{self.role}-control")
        port = _Port(iox2, node, "run_control")
        port.subscribe()
        port.advertise()
        launcher = schema.code("node_ids", "launcher")
        joined, heard = time.monotonic(), None
        next_ready = next_beat = 0.0
        last_progress = -1
        start, stop = schema.code("control_kinds", "Start"), schema.code("control_kinds", "Stop")
        while not self.shutdown.is_set():
            while (message := port.take()) is not None:
                if message.node != launcher:
                    continue
                heard = time.monotonic()
                if message.kind == start:
                    self.started.set()
                elif message.kind == stop:
                    self.stop_code = message.code
                    self.stopped.set()
            now = time.monotonic()
            silent = (now - heard > schema.seconds("hung_after") if heard is not None
                      else now - joined > schema.seconds("startup_timeout"))
            if silent:
                self.launcher_gone = True
                self.stopped.set()
            if self.ready.is_set() and not self.started.is_set() and now >= next_ready:
                self._say(port, "Ready", schema.PROTOCOL_VERSION, schema.LAYOUT_HASH)
                next_ready = now + schema.seconds("ready_period")
            elif self.started.is_set() and now >= next_beat:
                if self.progress != last_progress or self.waiting:
                    self._say(port, "Heartbeat", 0, self.progress)
                last_progress = self.progress
                next_beat = now + schema.seconds("heartbeat_period")
            # Sleep, not a listener wait: it lets the loop's thread have the GIL.
            time.sleep(0.02)
        port.close()


class Stopped(Exception):
    """The launcher said Stop (raised inside the loop, caught by `Node.run`)."""


class Node:
    """One node of a bikeloop run, in the role `role` (`estimator` or `controller`).

    Raises ValueError for any other role, before it touches the bus."""

    def __init__(self, run_id: str, role: str, report: str = None):
        if role not in ROLES:
            why = {"planner": "; a planner of your own must be written in Rust, with "
                              "shell::serve_planner",
                   "sim": "; the sim cannot be replaced"}.get(role, "")
            raise ValueError(f"role {role!r}: a Python node can only be the "
                             f"{' or the '.join(ROLES)}{why}")
        self.run_id, self.role, self.report = run_id, role, report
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
        self.path = None
        self._stamp = None

    # -- the protocol steps ---------------------------------------------------------------

    @property
    def stop_reason(self):
        """Why the launcher said Stop (`finished`, `node_failed`, ...), or None."""
        code = self._control.stop_code
        return None if code is None else schema.name_of("stop_reasons", code)

    def _check(self, step):
        if self._control.failure is not None:
            raise ProtocolError(step, f"the control thread failed: {self._control.failure}")
        if self._control.launcher_gone:
            raise ProtocolError(step, "the launcher fell silent: is `bikeloop run` running?")
        if self._control.stopped.is_set():
            raise Stopped()

    def handshake(self):
        """Waits for a publisher on every input, says Ready, and waits for Start (as long as
        the launcher is heard; see the module docs)."""
        for name in WAIT_FOR[self.role]:
            port = self.ports[name]
            while not port.has_publisher():
                self._check("handshake")
                time.sleep(0.02)
            port.sub.has_samples()  # attach to the publisher now
        self._control.ready.set()
        while not self._control.started.wait(0.02):
            self._check("start")

    def wait_for(self, topic, accept=lambda message: True, what=None):
        """The next message on `topic` that `accept`s; `ProtocolError` after the lockstep
        timeout, `Stopped` when the launcher says Stop."""
        port = self.ports[topic]
        deadline = time.monotonic() + schema.seconds("lockstep_timeout")
        self._control.waiting = True
        try:
            while True:
                while (message := port.take()) is not None:
                    if accept(message):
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
        mission waypoints from `next_waypoint` (0-based) on; returns it (also `self.path`)."""
        request = m.ReplanRequest()
        request.stamp.tick, request.stamp.sim_time_s = self._stamp
        request.x_m, request.y_m, request.heading_rad = x_m, y_m, heading_rad
        request.next_waypoint = next_waypoint
        self.ports["replan_request"].send(request)
        wanted = self.path.version + 1
        message = self.wait_for("path", lambda p: p.version == wanted, "re-planned path")
        self.path = Path(message)
        return self.path

    def run(self, on_tick):
        """The lockstep loop (see the module docs) until Stop; returns the stop reason."""
        try:
            self.handshake()
            if self.role == "controller":
                self.path = Path(self.wait_for("path", lambda p: p.version == 0, "mission path"))
                while True:
                    estimate = self.wait_for("pose_estimate")
                    self._stamp = (estimate.stamp.tick, estimate.stamp.sim_time_s)
                    self._send_command(on_tick(estimate, self.path))
            else:  # the estimator (ROLES has no other)
                while True:
                    odometry = self.wait_for("odometry")
                    tick = odometry.stamp.tick
                    scan = (self.wait_for("lidar_scan", lambda s: s.stamp.tick == tick)
                            if odometry.scan_follows else None)
                    estimate = on_tick(odometry, scan)
                    estimate.stamp.tick, estimate.stamp.sim_time_s = tick, odometry.stamp.sim_time_s
                    self.ports["pose_estimate"].send(estimate)
        except Stopped:
            return self.stop_reason
        finally:
            self.write_report()
            self.close()

    def _send_command(self, reply):
        if isinstance(reply, m.Command):
            command = reply
        else:
            command = m.Command()
            command.v_mps, command.omega_radps = reply
        command.stamp.tick, command.stamp.sim_time_s = self._stamp
        self.ports["command"].send(command)

    def write_report(self):
        """Writes the node's report (its port counters, docs/protocol.md) to `report`, the
        path the launcher printed after `--report`; nothing when there is none."""
        if not self.report:
            return
        inputs, _ = PORTS[self.role]
        topics = {f"{name} ({'in' if name in inputs else 'out'})": dict(port.counters)
                  for name, port in self.ports.items()}
        with open(self.report, "w") as f:
            json.dump({"topics": topics}, f, indent=2)

    def close(self):
        """Ends the control thread and closes every port."""
        self._control.shutdown.set()
        if self._control.is_alive():
            self._control.join(timeout=2.0)
        for port in self.ports.values():
            port.close()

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
