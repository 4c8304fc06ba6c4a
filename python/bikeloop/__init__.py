"""bikeloop for Python: take a built-in node's place in a bikeloop run.

    import bikeloop
    node = bikeloop.Node.from_env()          # started by `bikeloop run --node controller=...`
    node.run(lambda estimate, path: (5.0, 0.0))

(`bikeloop.Node(run_id, "controller")` joins a run started with `--external controller`.)

`Node` speaks the node protocol (docs/protocol.md) over iceoryx2 shared memory; the
message structures (`bikeloop.messages`) are checked at import against `schema.json`, the
layout the `bikeloop` binary prints (`bikeloop bus schema`); `Path` gives arc-length
helpers for the planner's paths. Exceptions name the protocol step that failed.
"""

from . import messages, schema
from .errors import BikeloopError, LayoutError, ProtocolError
from .node import Node, command, estimate, wrap_angle
from .path import Path

__all__ = ["BikeloopError", "LayoutError", "Node", "Path", "ProtocolError", "command",
           "estimate", "messages", "schema", "wrap_angle"]
