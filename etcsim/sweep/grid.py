"""Sweep grids (design §7): dotted-path overrides in a grid or zipped, times seeds.

Values are YAML scalars or lists, or ranges: ``logspace(a, b, n)`` (10**a to 10**b),
``linspace(a, b, n)`` and ``range(start, stop[, step])``. On the command line
``--grid KEY=V1,V2,...`` takes comma-separated values (commas inside brackets or a range call
do not split).
"""

from __future__ import annotations

import hashlib
import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import yaml

from etcsim.errors import ScenarioError
from etcsim.scenario.loader import apply_overrides, dump_scenario, parse_scenario

__all__ = ["SweepPoint", "from_arguments", "parse_values", "plan_points", "point_id"]

_RANGE = re.compile(r"^\s*(logspace|linspace|range)\s*\((.*)\)\s*$")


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


def _range(name: str, args: str, where: tuple[str, str]) -> list:
    try:
        numbers = [float(a) for a in _split(args)]
    except ValueError:
        raise ScenarioError(*where, f"expected numbers in {name}(...), found {args!r}") from None
    if name in ("logspace", "linspace"):
        if len(numbers) != 3 or numbers[2] < 1 or not numbers[2].is_integer():
            raise ScenarioError(*where, f"expected {name}(start, stop, count), found {args!r}")
        fn = np.logspace if name == "logspace" else np.linspace
        return [float(v) for v in fn(numbers[0], numbers[1], int(numbers[2]))]
    if not 1 <= len(numbers) <= 3:
        raise ScenarioError(*where, f"expected range(start, stop[, step]), found {args!r}")
    values = np.arange(*numbers)
    return [int(v) if float(v).is_integer() else float(v) for v in values]


def parse_values(spec, where: tuple[str, str]) -> list:
    """Values of one swept key: a list, a range string, or comma-separated YAML items.

    Parameters
    ----------
    spec : list or str
        From YAML (a list or a string) or the command line (a string).
    where : (str, str)
        File and key for error messages.
    """
    if isinstance(spec, list):
        values = []
        for item in spec:
            values.extend(
                parse_values(item, where)
                if isinstance(item, str) and _RANGE.match(item)
                else [item]
            )
        return values
    if not isinstance(spec, str):
        return [spec]
    match = _RANGE.match(spec)
    if match:
        return _range(match.group(1), match.group(2), where)
    values = []
    for item in _split(spec):
        try:
            values.append(yaml.safe_load(item))
        except yaml.YAMLError:
            raise ScenarioError(*where, f"expected a YAML value, found {item!r}") from None
    if not values:
        raise ScenarioError(*where, "expected at least one value, found none")
    return values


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
    base: dict, file: str, grid: dict, zipped: dict, seeds: int, root_seed: int
) -> list[SweepPoint]:
    """Every (grid x zip) combination times `seeds` seeds, each validated and resolved.

    Seeds are spawned from ``SeedSequence(root_seed)``; every grid point gets the same seeds
    (common random numbers), so differences between points are not seed noise.

    Raises
    ------
    ScenarioError
        For a key or value that does not validate, naming the point's override.
    """
    lengths = {len(v) for v in zipped.values()}
    if len(lengths) > 1:
        raise ScenarioError(
            file, "sweep.zip", f"expected lists of one length, found {sorted(lengths)}"
        )
    children = np.random.SeedSequence(root_seed).spawn(seeds)
    seed_values = [int(c.generate_state(1)[0]) for c in children]
    grid_keys = list(grid)
    combos = list(itertools.product(*(grid[k] for k in grid_keys))) or [()]
    zip_rows = list(zip(*zipped.values(), strict=True)) if zipped else [()]
    points = []
    for combo in combos:
        for row in zip_rows:
            values = dict(zip(grid_keys, combo, strict=True)) | dict(zip(zipped, row, strict=True))
            overrides = [f"{k}={_format(v)}" for k, v in values.items()]
            for seed in seed_values:
                data = apply_overrides(base, overrides)
                data.pop("sweep", None)
                data["seed"] = seed
                try:
                    scenario = parse_scenario(data, file)
                except ScenarioError as exc:
                    override = ", ".join(overrides) or "the base scenario"
                    raise ScenarioError(
                        exc.file, exc.key, f"{exc.message} (sweep point {override})"
                    ) from None
                resolved = dump_scenario(scenario)
                points.append(SweepPoint(len(points), values, seed, resolved, point_id(resolved)))
    return points


def from_arguments(items: Sequence[str], file: str, option: str) -> dict:
    """``KEY=VALUES`` command-line items into {key: values}."""
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError("<command line>", f"--{option} {item}", "expected KEY=V1,V2,...")
        out[key.strip()] = parse_values(text, ("<command line>", key.strip()))
    return out
