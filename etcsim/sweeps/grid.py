"""Sweep grids (design §7): dotted-path overrides in a grid or zipped, times seeds.

Values are YAML scalars or lists, or ranges: ``logspace(a, b, n)`` (10**a to 10**b),
``linspace(a, b, n)`` and ``range(start, stop[, step])``. On the command line
``--grid KEY=V1,V2,...`` takes comma-separated values (commas inside brackets or a range call
do not split). Seeds are not a swept key: ``--seeds`` (or ``sweep.seeds``) is a count of seeds
to spawn or the seeds themselves, in the same notation.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import yaml

from etcsim.errors import ScenarioError
from etcsim.scenario.loader import apply_overrides, dump_scenario, parse_scenario

__all__ = [
    "MAX_POINTS",
    "SweepPoint",
    "block_axes",
    "merge_axes",
    "parse_seeds",
    "parse_values",
    "plan_points",
    "point_id",
    "split_arguments",
]

_RANGE = re.compile(r"^\s*(logspace|linspace|range)\s*\((.*)\)\s*$")
_COUNT = re.compile(r"^\s*\d+\s*$")


def _split(text: str) -> list[str]:
    parts, depth, current = [], 0, ""
    for ch in text:
        depth += ch in "([{"
        depth -= ch in ")]}"
        if ch == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    return [p.strip() for p in parts if p.strip()]


MAX_POINTS = 100_000
"""Default of ``--max-points``: the most points a sweep plans (values of one axis included)."""


def _range(name: str, args: str, where: tuple[str, str], limit: int) -> list:
    try:
        numbers = [float(a) for a in _split(args)]
    except ValueError:
        raise ScenarioError(*where, f"expected numbers in {name}(...), found {args!r}") from None
    if not all(np.isfinite(numbers)):
        raise ScenarioError(*where, f"expected finite numbers in {name}(...), found {args!r}")
    if name in ("logspace", "linspace"):
        if len(numbers) != 3 or numbers[2] < 1 or not numbers[2].is_integer():
            raise ScenarioError(*where, f"expected {name}(start, stop, count), found {args!r}")
        count = int(numbers[2])
    else:
        if not 1 <= len(numbers) <= 3:
            raise ScenarioError(*where, f"expected range(start, stop[, step]), found {args!r}")
        start, stop, step = {
            1: (0.0, numbers[0], 1.0),
            2: (*numbers, 1.0),
            3: tuple(numbers),
        }[len(numbers)]
        if step == 0:
            raise ScenarioError(*where, f"expected a nonzero step in range(...), found {args!r}")
        count = max(math.ceil((stop - start) / step), 0)
        if count == 0:
            raise ScenarioError(*where, f"expected a range with values, found range({args}) empty")
    if count > limit:
        raise ScenarioError(
            *where, f"expected at most {limit} values (--max-points), found {name}({args}): {count}"
        )
    if name == "range":
        return [int(v) if float(v).is_integer() else float(v) for v in np.arange(*numbers)]
    fn = np.logspace if name == "logspace" else np.linspace
    return [float(v) for v in fn(numbers[0], numbers[1], count)]


def parse_values(spec, where: tuple[str, str], limit: int = MAX_POINTS) -> list:
    """Values of one swept key: a list, a range string, or comma-separated YAML items.

    Parameters
    ----------
    spec : list or str
        From YAML (a list or a string) or the command line (a string).
    where : (str, str)
        File and key for error messages.
    limit : int
        The most values a range may give (`MAX_POINTS`): refused before any is made.
    """
    if isinstance(spec, list):
        values = []
        for item in spec:
            values.extend(
                parse_values(item, where, limit)
                if isinstance(item, str) and _RANGE.match(item)
                else [item]
            )
        return values
    if not isinstance(spec, str):
        return [spec]
    match = _RANGE.match(spec)
    if match:
        return _range(match.group(1), match.group(2), where, limit)
    values = []
    for item in _split(spec):
        try:
            values.append(yaml.safe_load(item))
        except yaml.YAMLError:
            raise ScenarioError(*where, f"expected a YAML value, found {item!r}") from None
    if not values:
        raise ScenarioError(*where, "expected at least one value, found none")
    return values


def parse_seeds(spec, where: tuple[str, str]) -> int | list[int]:
    """Seeds of a sweep: a count of seeds to spawn, or explicit seeds used as given.

    Parameters
    ----------
    spec : int, str or sequence of int
        A count: an integer, or a bare integer string (``"10"``). Anything else is explicit
        seeds, in the notation of `parse_values`: ``"10,11,12"``, ``"[10]"``,
        ``"range(10, 20)"`` or a list.
    where : (str, str)
        File and key for error messages.

    Returns
    -------
    int or list of int
        The count (>= 1), or the distinct seeds (integers >= 0) in the order given.
    """
    if isinstance(spec, str) and _COUNT.match(spec):
        spec = int(spec)
    if isinstance(spec, int):
        if isinstance(spec, bool) or spec < 1:
            raise ScenarioError(*where, f"expected a count >= 1 or explicit seeds, found {spec}")
        return spec
    seeds = parse_values(spec if isinstance(spec, str) else list(spec), where)
    if len(seeds) == 1 and isinstance(seeds[0], list):
        seeds = parse_values(seeds[0], where)  # "[10, 11]" is one YAML list, not one seed
    if not seeds:
        raise ScenarioError(*where, "expected at least one seed, found none")
    seen = set()
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ScenarioError(*where, f"expected seeds that are integers >= 0, found {seed!r}")
        if seed in seen:
            raise ScenarioError(*where, f"expected distinct seeds, found {seed} more than once")
        seen.add(seed)
    return seeds


@dataclass(frozen=True)
class SweepPoint:
    """One point: its overrides, its seed, its resolved scenario (YAML) and its id."""

    index: int
    values: dict
    seed: int
    resolved: str
    id: str


def point_id(resolved: str) -> str:
    """Hash of the resolved scenario, seed included: 16 hex digits."""
    return hashlib.sha256(resolved.encode()).hexdigest()[:16]


def _format(value) -> str:
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def plan_points(
    base: dict,
    file: str,
    grid: dict,
    zipped: dict,
    seeds: int | Sequence[int],
    root_seed: int,
    max_points: int = MAX_POINTS,
    *,
    sources: Mapping[str, tuple[str, str]] | None = None,
) -> list[SweepPoint]:
    """Every (grid x zip) combination times the seeds, each validated and resolved.

    `seeds` is a count of seeds spawned from ``SeedSequence(root_seed)``, or the seeds
    themselves, each used as the point's scenario seed. Every grid point gets the same seeds
    (common random numbers), so differences between points are not seed noise. `grid` and
    `zipped` must not hold ``seed`` (see `block_axes`, `split_arguments`). `sources` says
    where each key's values came from, ``{key: (file, label)}`` (`merge_axes`), for error
    messages; a key missing there is the block's ``sweep.<axis>.<key>`` in `file`.

    Raises
    ------
    ScenarioError
        For zipped lists of different lengths, naming the origin of both; for a key or value
        that does not validate, naming the point's override; for two points that resolve to
        one scenario; or for more than `max_points` points, counted before any is planned.
    """
    where = {k: (file, f"sweep.grid.{k}") for k in grid} | {
        k: (file, f"sweep.zip.{k}") for k in zipped
    }
    where |= {k: v for k, v in (sources or {}).items() if k in where}
    _check_zip_lengths(zipped, where, file)
    rows = len(next(iter(zipped.values()))) if zipped else 1
    total = math.prod(len(v) for v in grid.values()) * rows
    total *= seeds if isinstance(seeds, int) else len(seeds)
    if total > max_points:
        raise ScenarioError(
            "<command line>",
            "--max-points",
            f"expected at most {max_points} sweep points, found {total} (grid x zip x seeds)",
        )
    if isinstance(seeds, int):
        children = np.random.SeedSequence(root_seed).spawn(seeds)
        seeds = [int(c.generate_state(1)[0]) for c in children]
    grid_keys = list(grid)
    combos = list(itertools.product(*(grid[k] for k in grid_keys))) or [()]
    zip_rows = list(zip(*zipped.values(), strict=True)) if zipped else [()]
    points, seen = [], {}
    for combo in combos:
        for row in zip_rows:
            values = dict(zip(grid_keys, combo, strict=True)) | dict(zip(zipped, row, strict=True))
            overrides = [f"{k}={_format(v)}" for k, v in values.items()]
            described = ", ".join(overrides) or "the base scenario"
            for seed in seeds:
                data = apply_overrides(base, overrides)
                data.pop("sweep", None)
                data["seed"] = seed
                try:
                    scenario = parse_scenario(data, file)
                except ScenarioError as exc:
                    raise ScenarioError(
                        exc.file, exc.key, f"{exc.message} (sweep point {described})"
                    ) from None
                resolved = dump_scenario(scenario)
                point = SweepPoint(len(points), values, seed, resolved, point_id(resolved))
                if point.id in seen:
                    raise _same_scenario(seen[point.id], point, where, file)
                seen[point.id] = point
                points.append(point)
    return points


def _check_zip_lengths(zipped: dict, where: Mapping[str, tuple[str, str]], file: str) -> None:
    """Refuse zipped lists of different lengths, blaming the values that differ.

    The reference is the first key the block kept (its values not replaced), else the first
    key; the offender is the first key of another length, the block's kept keys checked first,
    so values given on the command line are blamed for disagreeing with the block's.
    """
    if len({len(v) for v in zipped.values()}) <= 1:
        return
    keys = sorted(zipped, key=lambda k: where[k][0] != file)  # stable: the block's first
    reference = keys[0]
    offender = next(k for k in keys if len(zipped[k]) != len(zipped[reference]))
    (ref_file, ref_label), (off_file, off_label) = where[reference], where[offender]
    ref = ref_label if ref_file == off_file else f"{ref_label} of {ref_file}"
    raise ScenarioError(
        off_file,
        off_label,
        f"expected {len(zipped[reference])} values, as many as {ref} which it is zipped "
        f"with, found {len(zipped[offender])}",
    )


def _same_scenario(
    first: SweepPoint, second: SweepPoint, where: Mapping[str, tuple[str, str]], file: str
) -> ScenarioError:
    """Two points that resolve to one scenario (a value given twice, or 1 and 1.0)."""
    differ = [k for k in first.values if _format(first.values[k]) != _format(second.values[k])]
    key = (differ or list(first.values) or [None])[0]
    origin, label = where.get(key, (file, "sweep"))

    def described(point: SweepPoint) -> str:
        return ", ".join(f"{k}={_format(v)}" for k, v in point.values.items())

    found = (
        f"{described(first)} and {described(second)}, which resolve to one scenario"
        if differ
        else f"{described(first)} twice"
    )
    return ScenarioError(origin, label, f"expected distinct sweep points, found {found}")


def _check_key(key: str, where: tuple[str, str]) -> None:
    if key == "seed":
        raise ScenarioError(
            *where,
            "expected seeds in --seeds or sweep.seeds (seeds= in Python), found seed as a swept "
            "key",
        )


def split_arguments(items: Sequence[str], option: str) -> dict[str, str]:
    """``--grid``/``--zip`` items ``KEY=VALUES`` into {key: values text}, parsed later."""
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError("<command line>", f"--{option} {item}", "expected KEY=V1,V2,...")
        key = key.strip()
        _check_key(key, ("<command line>", f"--{option} {key}"))
        if key in out:
            raise ScenarioError(
                "<command line>", f"--{option} {key}", "expected each key once, found it twice"
            )
        out[key] = text
    return out


def block_axes(block, file: str, limit: int = MAX_POINTS) -> dict:
    """The swept keys and values of a ``sweep:`` block, ``{"grid": {...}, "zip": {...}}``.

    Parameters
    ----------
    block : SweepSpec or None
        The scenario's ``sweep:`` block.
    file : str
        The scenario file, for error messages.
    limit : int
        The most values one range may give (`parse_values`).

    Raises
    ------
    ScenarioError
        For a value that does not parse, or for ``seed`` as a key: seeds are ``sweep.seeds``.
    """
    axes = {}
    for option in ("grid", "zip"):
        axes[option] = {}
        for key, spec in (getattr(block, option, None) or {}).items():
            where = (file, f"sweep.{option}.{key}")
            _check_key(key, where)
            axes[option][key] = parse_values(spec, where, limit)
    return axes


def merge_axes(
    block: dict, given: dict, file: str, origin: str, label: str, limit: int = MAX_POINTS
) -> tuple[dict, dict]:
    """The swept axes: the block's, each key given by the caller replacing the block's values.

    A given key keeps the block's axis: a ``--grid`` key that the block zips stays zipped with
    the block's other zipped keys (which keep their values, so the lengths must agree; see
    `plan_points`). A ``--zip`` key is zipped, taken out of the block's grid if it was there.
    A key the block does not sweep goes on the axis it was given on.

    Parameters
    ----------
    block : dict
        `block_axes` of the scenario's ``sweep:`` block, ``{"grid": {...}, "zip": {...}}``.
    given : dict
        The caller's ``{"grid": {key: spec}, "zip": {key: spec}}``, specs as `parse_values`
        takes them.
    file : str
        The scenario file, origin of the block's values.
    origin, label : str
        Origin of the given values (``"<command line>"``) and the pattern of their label, with
        ``{option}`` and ``{key}`` fields (``"--{option} {key}"``).
    limit : int
        The most values one range may give.

    Returns
    -------
    axes : dict
        ``{"grid": {key: values}, "zip": {key: values}}``.
    sources : dict
        ``{key: (file, label)}``: where each swept key's values came from.

    Raises
    ------
    ScenarioError
        For a value that does not parse, ``seed`` as a key, or a key given on both axes.
    """
    axes = {option: dict(block.get(option, {})) for option in ("grid", "zip")}
    sources = {k: (file, f"sweep.{option}.{k}") for option in axes for k in axes[option]}
    options = {}
    for option in ("grid", "zip"):
        for key, spec in given.get(option, {}).items():
            where = (origin, label.format(option=option, key=key))
            _check_key(key, where)
            if key in options:
                first = label.format(option=options[key], key=key)
                raise ScenarioError(*where, f"expected each key once, found it also as {first}")
            options[key] = option
            values = parse_values(spec, where, limit)
            axis = "zip" if option == "zip" or key in axes["zip"] else "grid"
            axes["grid" if axis == "zip" else "zip"].pop(key, None)
            axes[axis][key] = values
            sources[key] = where
    return axes, sources
