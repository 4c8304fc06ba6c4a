"""The package's exceptions: each names the protocol step that failed."""


class BikeloopError(Exception):
    """Base of every error of this package."""


class LayoutError(BikeloopError):
    """A ctypes structure differs from the binary's layout (see `messages.check_layouts`)."""


class ProtocolError(BikeloopError):
    """A protocol step failed: `step` is one of `join`, `handshake`, `start`, `lockstep`,
    `replan`, `send`, `stop` (docs/protocol.md describes each)."""

    def __init__(self, step: str, message: str):
        super().__init__(f"{step}: {message}")
        self.step = step
