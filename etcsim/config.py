"""Declaring scenario schema fields: a documented ``dataclasses.field`` with bounds.

Every configuration class in etcsim is a frozen dataclass whose fields are declared with
`param`; the loader (`etcsim.scenario.build`) reads the type hints, the bounds and the docs.
A union of configuration classes chosen by a key in the YAML is written
``Annotated[A | B, Tag("model")]``, each member carrying that key as a ``Literal`` field.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import MISSING
from typing import Any

__all__ = ["Tag", "param", "config"]

config = dataclasses.dataclass(frozen=True, kw_only=True, slots=True)
"""Decorator for configuration classes: frozen, keyword-only, slotted dataclasses."""


@dataclasses.dataclass(frozen=True)
class Tag:
    """Marks a union of configuration classes discriminated by the YAML key `key`.

    The union is the documented family, its first member the default. A family open to
    plug-ins also gives `members`, called at validation time for the classes by tag value (the
    union's and those installed), and `left_out`, which says why a value is not among them (a
    broken plug-in), or returns None.
    """

    key: str
    members: Callable[[], Mapping[str, type]] | None = None
    left_out: Callable[[str], str | None] | None = None


def param(
    default: Any = MISSING,
    *,
    doc: str,
    gt: float | None = None,
    ge: float | None = None,
    le: float | None = None,
    default_factory: Any = MISSING,
) -> Any:
    """A schema field with its documentation and optional numeric bounds.

    Parameters
    ----------
    default : Any, optional
        Default value; omit for a required field.
    doc : str
        One-line description, shown in the README's scenario reference.
    gt, ge, le : float, optional
        Bounds checked by the loader (strictly greater, greater or equal, less or equal).
    default_factory : callable, optional
        Factory for mutable or composite defaults.
    """
    metadata = {"doc": doc, "gt": gt, "ge": ge, "le": le}
    if default_factory is not MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)
