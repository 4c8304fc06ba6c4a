"""The node protocol as data: `schema.json`, which is what `bikeloop bus schema` prints.

Every number the package uses (protocol version, layout hash, timeouts, QoS, codes) comes
from here, and `schema.json` comes from the Rust types: `tests/system/python.rs` fails when
the binary prints anything else, so the package cannot drift from the binary unnoticed.
"""

import json
from pathlib import Path

_SCHEMA = json.loads((Path(__file__).parent / "schema.json").read_text())

#: Sent in every Ready; the launcher refuses another version.
PROTOCOL_VERSION: int = _SCHEMA["protocol_version"]
#: FNV-1a 64 of the message layouts; sent in every Ready, refused when it differs.
LAYOUT_HASH: int = int(_SCHEMA["layout_hash"], 16)
#: Longest run id.
MAX_RUN_ID_LEN: int = _SCHEMA["max_run_id_len"]


def raw() -> dict:
    """The whole schema document."""
    return _SCHEMA


def type_schema(type_name: str) -> dict:
    """The layout of one wire type, e.g. `bikeloop::Odometry/v1`."""
    for t in _SCHEMA["types"]:
        if t["type_name"] == type_name:
            return t
    raise KeyError(type_name)


def topic(name: str) -> dict:
    """One topic: its type, publishers, subscribers and QoS."""
    for t in _SCHEMA["topics"]:
        if t["name"] == name:
            return t
    raise KeyError(name)


def seconds(name: str) -> float:
    """A protocol timeout or period in seconds (`hung_after`, `heartbeat_period`, ...)."""
    for t in _SCHEMA["timeouts_ms"]:
        if t["name"] == name:
            return t["ms"] / 1000.0
    raise KeyError(name)


def code(table: str, name: str) -> int:
    """A wire code: `code("control_kinds", "Ready")`, `code("node_ids", "controller")`."""
    for entry in _SCHEMA[table]:
        if entry["name"] == name:
            return entry["code"]
    raise KeyError(f"{table}.{name}")


def name_of(table: str, value: int) -> str:
    """The name of a wire code (`"?"` when unknown)."""
    for entry in _SCHEMA[table]:
        if entry["code"] == value:
            return entry["name"]
    return "?"
