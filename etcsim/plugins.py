"""Loading plug-ins from entry points: where each one comes from, and why one is left out.

The mechanism registry (`etcsim.mechanisms`) and the channel model families
(`etcsim.engine.channel`) share these helpers, so a broken plug-in reads the same everywhere:
``plug-in 'NAME = module:object' (DISTRIBUTION VERSION): REASON``, one line.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from importlib import metadata
from typing import Any

__all__ = ["Registry", "load", "origin", "where"]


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


class Registry(Mapping):
    """Working entries by name: the built-ins first, plug-ins discovered on first need.

    A subclass gives `_discover` (every entry, broken plug-ins included, each with ``name``
    and ``error``) and `_value` (what a working entry maps to). No plug-in may take a built-in
    name, so a built-in is served without looking for plug-ins.
    """

    def __init__(self, builtins: Mapping[str, Any]) -> None:
        self.builtins = builtins
        self._entries: tuple | None = None
        self._working: dict[str, Any] = {}

    def _discover(self) -> tuple:
        raise NotImplementedError

    def _value(self, entry) -> Any:
        raise NotImplementedError

    def entries(self) -> tuple:
        """Every entry, broken plug-ins included; discovers the plug-ins on the first call."""
        if self._entries is None:
            self._entries = self._discover()
            self._working = {e.name: self._value(e) for e in self._entries if e.error is None}
        return self._entries

    def __getitem__(self, name: str) -> Any:
        if name in self.builtins:
            return self.builtins[name]
        self.entries()
        return self._working[name]

    def __contains__(self, name: object) -> bool:
        if name in self.builtins:
            return True
        self.entries()
        return name in self._working

    def __iter__(self) -> Iterator[str]:
        self.entries()
        return iter(self._working)

    def __len__(self) -> int:
        self.entries()
        return len(self._working)
