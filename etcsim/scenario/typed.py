"""Build frozen configuration dataclasses from plain YAML data, with one-line errors.

`build` reads a class's type hints and `param` metadata and checks, recursively: unknown and
missing keys, types (``float``, ``int``, ``bool``, ``str``, ``Literal``, tuples, ``dict``,
optional values, nested configuration classes, tagged unions, whose members a `Tag` may look
up at validation time), numeric bounds, and each class's own ``check()`` for cross-field rules.
A fixed-length tuple (``tuple[float, float]``) takes exactly that many entries. Every problem
raises `ScenarioError` naming the file and the dotted key path.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import types
import typing
from typing import Annotated, Any, Literal, Union, get_args, get_origin, get_type_hints

import numpy as np

from etcsim.config import Tag
from etcsim.errors import ScenarioError

__all__ = ["build", "to_data"]


def _join(path: str, key: str | int) -> str:
    return f"{path}.{key}" if path else str(key)


def _describe(value: Any) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "null"
    return f"{type(value).__name__} {value!r}"


def _fixed_length(tp: Any) -> int | None:
    """The length of a fixed-length tuple type (``tuple[float, float]``); None for
    ``tuple[float, ...]``."""
    args = get_args(tp)
    return None if len(args) == 2 and args[1] is Ellipsis else len(args)


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Annotated:
        return _type_name(get_args(tp)[0])
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp))
    if origin is tuple:
        args = get_args(tp)
        if _fixed_length(tp) is not None and len(set(args)) == 1:
            return f"a list of {len(args)} x {_type_name(args[0])}"
        return f"a list of {_type_name(args[0])}"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _same_nesting(tp: Any, data: Any) -> bool:
    """Whether `data`, a list, nests as deep as the tuple type `tp` (rows in rows, numbers in a
    flat list), so a union of both reports the bad entry of the one the data means."""
    if get_origin(tp) is not tuple or not isinstance(data, list) or not data:
        return False
    inner = get_args(tp)[0]
    return (get_origin(inner) is tuple) == isinstance(data[0], list)


_FLOATS = tuple[float, ...]
_FLOAT_ROWS = tuple[tuple[float, ...], ...]


def _plain_numbers(tp: Any, data: list) -> tuple | None:
    """`data` as a ``tuple[float, ...]`` or ``tuple[tuple[float, ...], ...]`` in one pass.

    A large matrix (a 1000 x 1000 adjacency) walked element by element through
    `_Builder.value` costs seconds. When every entry is a finite int or float the result is
    the same; otherwise this returns None and the element-wise walk names the bad entry.
    """
    if tp == _FLOATS:
        rows, flat = None, data
    elif tp == _FLOAT_ROWS and all(type(row) is list for row in data):
        rows, flat = data, list(itertools.chain.from_iterable(data))
    else:
        return None
    if not {type(v) for v in flat} <= {int, float}:
        return None
    try:
        values = np.array(flat, dtype=float)
    except OverflowError:
        return None
    if not np.isfinite(values).all():
        return None
    if rows is None:
        return tuple(values.tolist())
    it = iter(values.tolist())
    return tuple(tuple(itertools.islice(it, len(row))) for row in rows)


class _Builder:
    def __init__(self, file: str) -> None:
        self.file = file

    def fail(self, path: str, message: str) -> typing.NoReturn:
        raise ScenarioError(self.file, path, message)

    def value(self, tp: Any, data: Any, path: str) -> Any:
        origin = get_origin(tp)
        if origin is Annotated:
            inner, *meta = get_args(tp)
            tag = next((m for m in meta if isinstance(m, Tag)), None)
            return self.tagged(inner, tag, data, path) if tag else self.value(inner, data, path)
        if origin in (Union, types.UnionType):
            options = get_args(tp)
            if data is None and type(None) in options:
                return None
            rest = [o for o in options if o is not type(None)]
            shaped = [o for o in rest if _same_nesting(o, data)]
            if len(shaped) == 1:  # a list of rows, or a list of numbers: the one that fits
                rest = shaped
            if len(rest) == 1:
                return self.value(rest[0], data, path)
            for option in rest:
                try:
                    return self.value(option, data, path)
                except ScenarioError:
                    continue
            self.fail(path, f"expected {_type_name(tp)}, found {_describe(data)}")
        if origin is Literal:
            if data not in get_args(tp):
                self.fail(path, f"expected {_type_name(tp)}, found {_describe(data)}")
            return data
        if origin is tuple:
            if not isinstance(data, list):
                self.fail(path, f"expected {_type_name(tp)}, found {_describe(data)}")
            fast = _plain_numbers(tp, data)
            if fast is not None:
                return fast
            length = _fixed_length(tp)
            if length is None:
                items = [get_args(tp)[0]] * len(data)
            elif len(data) != length:
                self.fail(path, f"expected {length} entries, found {len(data)}")
            else:
                items = get_args(tp)
            return tuple(
                self.value(item, v, _join(path, k))
                for k, (item, v) in enumerate(zip(items, data, strict=True))
            )
        if dataclasses.is_dataclass(tp):
            return self.config(tp, data, path)
        if tp is dict:
            if not isinstance(data, dict):
                self.fail(path, f"expected a mapping, found {_describe(data)}")
            return dict(data)
        if tp is float:
            # PyYAML reads exponents without a dot (1e-9) as strings.
            if isinstance(data, str):
                try:
                    data = float(data)
                except ValueError:
                    self.fail(path, f"expected a number, found {_describe(data)}")
            if isinstance(data, bool) or not isinstance(data, int | float):
                self.fail(path, f"expected a number, found {_describe(data)}")
            if not math.isfinite(data):
                self.fail(path, f"expected a finite number, found {data}")
            return float(data)
        if tp is int:
            if isinstance(data, bool) or not isinstance(data, int):
                self.fail(path, f"expected an integer, found {_describe(data)}")
            return data
        if tp in (bool, str):
            if not isinstance(data, tp):
                self.fail(path, f"expected {_type_name(tp)}, found {_describe(data)}")
            return data
        raise TypeError(f"unsupported schema type {tp!r} at {path}")

    def tagged(self, union: Any, tag: Tag, data: Any, path: str) -> Any:
        key = tag.key
        if not isinstance(data, dict):
            self.fail(path, f"expected a mapping with '{key}', found {_describe(data)}")
        if key not in data:  # the union's first member (its default family) is meant
            return self.config(get_args(union)[0], data, path)
        if tag.members is None:
            members = {get_type_hints(m)[key].__args__[0]: m for m in get_args(union)}
        else:  # a family open to plug-ins: looked up now, not when the schema was declared
            members = tag.members()
        found = data[key]
        cls = members.get(found) if isinstance(found, str) else None
        if cls is None:
            why = tag.left_out(found) if tag.left_out and isinstance(found, str) else None
            self.fail(
                _join(path, key),
                f"expected one of {', '.join(members)}, found {found!r}"
                + (f" ({why})" if why else ""),
            )
        return self.config(cls, data, path)

    def config(self, cls: type, data: Any, path: str) -> Any:
        if data is None:
            data = {}
        if not isinstance(data, dict):
            self.fail(path, f"expected a mapping, found {_describe(data)}")
        hints = get_type_hints(cls, include_extras=True)
        fields = {f.name: f for f in dataclasses.fields(cls)}
        public = [name for name, f in fields.items() if not f.metadata.get("internal")]
        for key in data:
            if key not in fields or fields[key].metadata.get("internal"):
                allowed = ", ".join(public)
                self.fail(_join(path, key), f"unknown key; expected one of: {allowed}")
        kwargs = {}
        for name, f in fields.items():
            if f.metadata.get("internal"):
                continue
            sub = _join(path, name)
            if name not in data:
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    self.fail(sub, f"missing; expected {_type_name(hints[name])}")
                continue
            value = self.value(hints[name], data[name], sub)
            self.bounds(f, value, sub)
            kwargs[name] = value
        obj = cls(**kwargs)
        check = getattr(obj, "check", None)
        for key, message in check() if check else ():
            self.fail(_join(path, key) if key else path, message)
        return obj

    def bounds(self, f: dataclasses.Field, value: Any, path: str) -> None:
        if not isinstance(value, int | float) or isinstance(value, bool):
            return
        meta = f.metadata
        if meta.get("gt") is not None and not value > meta["gt"]:
            self.fail(path, f"expected a value > {meta['gt']}, found {value}")
        if meta.get("ge") is not None and not value >= meta["ge"]:
            self.fail(path, f"expected a value >= {meta['ge']}, found {value}")
        if meta.get("le") is not None and not value <= meta["le"]:
            self.fail(path, f"expected a value <= {meta['le']}, found {value}")


def build(cls: type, data: Any, file: str, path: str = "") -> Any:
    """Validate `data` (parsed YAML) into an instance of configuration class `cls`.

    Parameters
    ----------
    cls : type
        A configuration dataclass declared with `etcsim.config.param`.
    data : Any
        Parsed YAML.
    file : str
        File name used in error messages.
    path : str
        Dotted key path of `data` inside the file.

    Raises
    ------
    ScenarioError
        On the first problem, naming file, key path, what was expected and what was found.
    """
    return _Builder(file).value(cls, data, path)


def to_data(obj: Any) -> Any:
    """Plain YAML-ready data from a configuration object (tuples become lists).

    Fields not read from YAML (``internal`` metadata) are left out, and so are those a class
    names in its optional ``omitted_fields()`` (keys that say nothing in this object, such as
    the network keys of a channel without a MAC; reading the data back gives them their
    defaults, so the object round-trips).
    """
    if dataclasses.is_dataclass(obj):
        omitted = obj.omitted_fields() if hasattr(obj, "omitted_fields") else ()
        return {
            f.name: to_data(getattr(obj, f.name))
            for f in dataclasses.fields(obj)
            if not f.metadata.get("internal") and f.name not in omitted
        }
    if isinstance(obj, tuple | list):
        return [to_data(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_data(v) for k, v in obj.items()}
    return obj
