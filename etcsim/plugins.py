"""Loading plug-ins from entry points: where each one comes from, and why one is left out.

The mechanism registry (`etcsim.mechanisms`) and the channel model families
(`etcsim.engine.channel`) share these helpers, so a broken plug-in reads the same everywhere:
``plug-in 'NAME = module:object' (DISTRIBUTION VERSION): REASON``, one line.
"""

from __future__ import annotations

from importlib import metadata
from typing import Any

__all__ = ["load", "origin", "where"]


def origin(entry_point: metadata.EntryPoint) -> str:
    """The distribution that declares `entry_point`: ``"NAME VERSION"``."""
    dist = entry_point.dist
    return f"{dist.name} {dist.version}" if dist is not None else "unknown distribution"


def where(entry_point: metadata.EntryPoint) -> str:
    """``plug-in 'NAME = VALUE' (ORIGIN)``: the prefix of every line about a broken plug-in."""
    return f"plug-in '{entry_point.name} = {entry_point.value}' ({origin(entry_point)})"


def load(entry_point: metadata.EntryPoint) -> tuple[Any, str | None]:
    """Import the object `entry_point` names.

    Returns
    -------
    (object, None), or (None, reason) where importing failed: the exception's type and the
    first line of its message.
    """
    try:
        return entry_point.load(), None
    # A plug-in's import may raise anything; one broken plug-in must not hide the others.
    except Exception as exc:
        first = str(exc).splitlines()[0] if str(exc) else ""
        return None, f"{type(exc).__name__}: {first}" if first else type(exc).__name__
