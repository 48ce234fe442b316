"""The scenario reference: every schema field with its type, default and doc, as Markdown."""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Iterator
from typing import Annotated, Union, get_args, get_origin, get_type_hints

from etcsim.config import Tag
from etcsim.scenario.schema import Scenario

__all__ = ["reference_rows", "reference_markdown"]


def _configs(tp) -> tuple[Tag | None, list[tuple[str, type]]]:
    """Configuration classes reachable from a field type, labelled by tag value if tagged."""
    origin = get_origin(tp)
    if origin is Annotated:
        inner, *meta = get_args(tp)
        tag = next((m for m in meta if isinstance(m, Tag)), None)
        if tag:
            members = get_args(inner)
            return tag, [(get_type_hints(m)[tag.key].__args__[0], m) for m in members]
        return _configs(inner)
    if origin in (Union, types.UnionType, tuple):
        found = [_configs(a) for a in get_args(tp)]
        tag = next((t for t, _ in found if t), None)
        return tag, [c for _, cs in found for c in cs]
    return None, ([("", tp)] if dataclasses.is_dataclass(tp) else [])


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        return "required" if f.default is dataclasses.MISSING else repr(f.default)
    if f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        return "see below" if dataclasses.is_dataclass(value) else repr(value)
    return "required"


def reference_rows(
    cls: type = Scenario, prefix: str = "", seen: dict | None = None
) -> Iterator[tuple[str, str, str]]:
    """(key path, default, doc) for every field below `cls`, depth first.

    A family of models (a tagged union) is listed in full where it first appears; later
    fields of the same family refer to it.
    """
    seen = {} if seen is None else seen
    hints = get_type_hints(cls, include_extras=True)
    for f in dataclasses.fields(cls):
        if f.metadata.get("internal"):
            continue
        key = f"{prefix}{f.name}"
        tag, members = _configs(hints[f.name])
        family = tuple(m for _, m in members)
        if tag and family in seen:
            yield key, _default(f), f"{f.metadata['doc']}; models as for `{seen[family]}`"
            continue
        if tag:
            seen[family] = key
            names = ", ".join(label for label, _ in members)
            yield key, _default(f), f"{f.metadata['doc']}; `{tag.key}:` one of {names}"
        else:
            yield key, _default(f), f.metadata["doc"]
        for label, sub in members:
            where = f"{key}[{tag.key}={label}]." if tag else f"{key}."
            rows = reference_rows(sub, where, seen)
            yield from (row for row in rows if not (tag and row[0] == where + tag.key))


def _escape(text: str) -> str:
    return text.replace("|", "\\|")


def reference_markdown() -> str:
    """The whole reference: common keys, then one table per model section."""
    from etcsim.mechanisms import BUILTIN_MECHANISMS

    def table(rows) -> str:
        lines = ["| key | default | meaning |", "|---|---|---|"]
        lines += [f"| `{k}` | `{d}` | {_escape(doc)} |" for k, d, doc in rows]
        return "\n".join(lines)

    parts = [table(reference_rows())]
    sections: dict[str, list[str]] = {}
    for name, mechanism in BUILTIN_MECHANISMS.items():
        sections.setdefault(getattr(mechanism, "section", name), []).append(name)
    for section, models in sections.items():
        rows = reference_rows(BUILTIN_MECHANISMS[models[0]].Params, f"{section}.")
        names = ", ".join(f"`{m}`" for m in models)
        parts.append(f"Section `{section}:` (model {names})\n\n" + table(rows))
    return "\n\n".join(parts) + "\n"
