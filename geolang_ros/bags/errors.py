"""The one error type the bag readers raise."""

from __future__ import annotations


class BagReplayError(RuntimeError):
    """A recording cannot be read (missing, unsupported, truncated, corrupt); the message says where."""
