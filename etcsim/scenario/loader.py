"""Scenario files: YAML with ``extends:``, command-line overrides and validation."""

from __future__ import annotations

import copy
import dataclasses
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from etcsim.engine.network import load_problem, network_problems
from etcsim.engine.settings import MAX_SCAN_WINDOWS
from etcsim.engine.simulation import SeedTree
from etcsim.engine.topology import Topology
from etcsim.errors import ScenarioError, ScenarioWarning
from etcsim.scenario.schema import Scenario
from etcsim.scenario.typed import build, to_data

__all__ = [
    "apply_overrides",
    "dump_scenario",
    "load_raw",
    "load_scenario",
    "load_yaml",
    "parse_scenario",
]

OVERRIDE_FILE = "<command line>"


def _unique_keys(node: yaml.Node, file: str, path: str, seen: set[int]) -> None:
    """Refuse a key given twice in one mapping below `node` (PyYAML keeps the last one)."""
    if id(node) in seen:  # an alias of a node already checked
        return
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        lines: dict[tuple[str, str], int] = {}
        for key_node, value_node in node.value:
            sub = path
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag != "tag:yaml.org,2002:merge":
                sub = f"{path}.{key_node.value}" if path else key_node.value
                line = key_node.start_mark.line + 1
                key = (key_node.tag, key_node.value)
                if key in lines:
                    raise ScenarioError(
                        file,
                        sub,
                        f"expected each key once in a mapping, found it again at line {line} "
                        f"(first at line {lines[key]})",
                    )
                lines[key] = line
            _unique_keys(value_node, file, sub, seen)
    elif isinstance(node, yaml.SequenceNode):
        for k, item in enumerate(node.value):
            _unique_keys(item, file, f"{path}.{k}" if path else str(k), seen)


def load_yaml(text: str, file: str, path: str = "") -> Any:
    """Parse YAML like ``yaml.safe_load``, but a key given twice in one mapping is an error.

    Parameters
    ----------
    text : str
        The YAML document.
    file : str
        File name used in error messages.
    path : str
        Dotted key path of the document inside the scenario (an override's key).

    Raises
    ------
    ScenarioError
        Naming the duplicated key's path and both lines.
    yaml.YAMLError
        On a syntax error.
    """
    try:
        return _load_checked(_FAST_LOADER, text, file, path)
    except yaml.YAMLError:
        if _FAST_LOADER is yaml.SafeLoader:
            raise
    # libyaml words some syntax errors differently: the pure-Python parser gives the message.
    return _load_checked(yaml.SafeLoader, text, file, path)


# libyaml's parser, where PyYAML was built with it: 20-50x faster on a large matrix.
_FAST_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _load_checked(loader_class: type, text: str, file: str, path: str) -> Any:
    loader = loader_class(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _unique_keys(node, file, path, set())
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _read_yaml(path: Path) -> dict:
    if path.is_dir():
        raise ScenarioError(str(path), "", "expected a scenario file, found a directory")
    if not path.is_file():
        raise ScenarioError(str(path), "", "file not found")
    try:
        data = load_yaml(path.read_text(), str(path))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(str(path), "", f"invalid YAML: {where}{problem}") from None
    except UnicodeDecodeError:
        raise ScenarioError(str(path), "", "expected a UTF-8 text file") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError(
            str(path), "", f"expected a mapping at top level, found {type(data).__name__}"
        )
    return data


# Keys that choose a family of models: a child that picks another family replaces the mapping.
_FAMILY_KEYS = ("type", "model", "kind")


def _merge(base: dict, child: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in child.items():
        old = out.get(key)
        if isinstance(value, dict) and isinstance(old, dict) and not _other_family(old, value):
            out[key] = _merge(old, value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _other_family(base: dict, child: dict) -> bool:
    return any(k in child and k in base and child[k] != base[k] for k in _FAMILY_KEYS)


def load_raw(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict:
    """Parsed YAML with ``extends:`` resolved (paths relative to the extending file).

    Mappings merge recursively, the extending file winning; lists and scalars are replaced, and
    so is a mapping whose ``type``/``model``/``kind`` the extending file changes (another family
    of models keeps none of the old one's keys).
    """
    path = Path(path)
    data = _read_yaml(path)
    base_name = data.pop("extends", None)
    if base_name is None:
        return data
    if not isinstance(base_name, str):
        raise ScenarioError(str(path), "extends", f"expected a file name, found {base_name!r}")
    base_path = (path.parent / base_name).resolve()
    if base_path in _seen or base_path == path.resolve():
        raise ScenarioError(str(path), "extends", f"expected no cycle, found {base_name} again")
    if not base_path.is_file():
        raise ScenarioError(str(path), "extends", f"expected an existing file, found {base_name}")
    return _merge(load_raw(base_path, (*_seen, path.resolve())), data)


def apply_overrides(data: dict, overrides: Sequence[str]) -> dict:
    """Apply ``key.path=value`` overrides; values are parsed as YAML scalars or lists.

    Integer path parts index into lists (``graph.edges.0=[1, 3]``).
    """
    data = copy.deepcopy(data)
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ScenarioError(OVERRIDE_FILE, item, "expected KEY.PATH=VALUE")
        try:
            value = load_yaml(text, OVERRIDE_FILE, key)
        except yaml.YAMLError:
            raise ScenarioError(
                OVERRIDE_FILE, key, f"expected a YAML value, found {text!r}"
            ) from None
        node: Any = data
        parts = key.split(".")
        for depth, part in enumerate(parts):
            last = depth == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    where = ".".join(parts[: depth + 1])
                    raise ScenarioError(
                        OVERRIDE_FILE, where, f"expected a list index < {len(node)}"
                    )
                part = int(part)
            elif not isinstance(node, dict):
                where = ".".join(parts[:depth])
                raise ScenarioError(OVERRIDE_FILE, where, "expected a mapping to set a key in")
            if last:
                node[part] = value
            else:
                if isinstance(node, dict) and not isinstance(node.get(part), dict | list):
                    node[part] = {}
                node = node[part]
    return data


def parse_scenario(data: dict, file: str) -> Scenario:
    """Validate raw data into a `Scenario`, including the model's own section."""
    from etcsim.mechanisms import MECHANISMS, mechanism_entries, section_of

    data = dict(data)
    model = data.get("model")
    if not isinstance(model, str) or model not in MECHANISMS:
        found = "nothing" if model is None else repr(model)
        broken = [e.error for e in mechanism_entries() if e.error and e.name == model]
        found += f" ({broken[0]})" if broken else ""
        raise ScenarioError(
            file, "model", f"expected one of {', '.join(MECHANISMS)}, found {found}"
        )
    mechanism = MECHANISMS[model]
    key = section_of(model)
    section = data.pop(key, None)
    scenario = build(Scenario, data, file)
    params = build(mechanism.Params, section, file, key)
    scenario = dataclasses.replace(scenario, params=params)
    scenario = _model_sampling_period(scenario, mechanism, data.get("monitoring"))
    graphs = _topologies(scenario)
    found = [
        *_horizon_check(scenario),
        *_size_check(scenario, graphs[0][1].n),
        *_links_check(scenario, graphs),
        *_positions_check(scenario, mechanism),
        *_tick_check(scenario, mechanism),
        *_network_check(scenario, mechanism, graphs, file),
    ]
    for key, message in [*found, *mechanism.check(scenario)]:
        raise ScenarioError(file, key, message)
    return scenario


def _model_sampling_period(scenario: Scenario, mechanism, given: Any) -> Scenario:
    """Sampled monitoring without an explicit ``monitoring.Ts`` takes the model's period."""
    monitoring = scenario.monitoring
    explicit = isinstance(given, dict) and "Ts" in given
    if monitoring.mode != "sampled" or explicit or not hasattr(mechanism, "sampling_period"):
        return scenario
    period = mechanism.sampling_period(scenario)
    return dataclasses.replace(scenario, monitoring=dataclasses.replace(monitoring, Ts=period))


def _tick_check(scenario: Scenario, mechanism) -> list[tuple[str, str]]:
    """No periodic grid (sampled monitoring, a model's ticks) has more instants over the horizon
    than ``solver.max_ticks``: an absurd period would otherwise run for ever."""
    periods = dict(mechanism.tick_periods(scenario)) if hasattr(mechanism, "tick_periods") else {}
    if scenario.monitoring.mode == "sampled":
        periods["monitoring.Ts"] = scenario.monitoring.Ts
    limit = scenario.solver.max_ticks
    return [
        (
            key,
            f"expected at most solver.max_ticks = {limit:g} instants over the horizon, "
            f"found {scenario.horizon / period:.3g} (period {period:g} s)",
        )
        for key, period in periods.items()
        if scenario.horizon / period > limit
    ]


def _horizon_check(scenario: Scenario) -> list[tuple[str, str]]:
    """A horizon in which something can happen: one output step at least, and more than the
    engine's time tolerance (below it every instant is "now")."""
    horizon, dt, tol = scenario.horizon, scenario.output.dt, scenario.solver.time_tol
    if horizon < dt:
        return [
            (
                "horizon",
                f"expected at least one output step (output.dt = {dt:g} s), found {horizon:g}",
            )
        ]
    if horizon <= tol:
        return [("horizon", f"expected more than solver.time_tol = {tol:g} s, found {horizon:g}")]
    return []


def _topologies(scenario: Scenario) -> list[tuple[str, Topology]]:
    """Every graph of the scenario with its key, drawn from the run's seeds (as the runner
    does), so that a random generator gives the graph the run will have."""
    seeds = SeedTree(scenario.seed)
    specs = [("graph", scenario.graph)]
    specs += [
        (f"topology_events.{k}.graph", ev.graph) for k, ev in enumerate(scenario.topology_events)
    ]
    return [
        (key, Topology.from_spec(spec, seeds.sequence(SeedTree.TOPOLOGY, k)))
        for k, (key, spec) in enumerate(specs)
    ]


def _links_check(scenario: Scenario, graphs: list[tuple[str, Topology]]) -> list[tuple[str, str]]:
    """Each ``channel.links`` override names existing agents and a link of some graph of the
    scenario (initial or scheduled); self-links and repeats are refused by `ChannelSpec`."""
    n = graphs[0][1].n
    for k, ln in enumerate(scenario.channel.links):
        for end in ("src", "dst"):
            agent = getattr(ln, end)
            if agent > n:
                return [
                    (f"channel.links.{k}.{end}", f"expected an agent id in 1..{n}, found {agent}")
                ]
        if not any(_has_link(tp, ln.src - 1, ln.dst - 1) for _, tp in graphs):
            where = "the graph" if len(graphs) == 1 else "the graph or a topology event"
            return [
                (
                    f"channel.links.{k}",
                    f"expected a link of {where}, found {ln.src} -> {ln.dst}, which is none",
                )
            ]
    return []


def _has_link(topology: Topology, src: int, dst: int) -> bool:
    """Whether `dst` hears `src` (0-based ids) in `topology`."""
    return max(src, dst) < topology.n and topology.adjacency[dst, src] > 0


def _size_check(scenario: Scenario, n: int) -> list[tuple[str, str]]:
    """Arrays the run would allocate, estimated before it starts: the output grid of the `n`
    agents (``output.max_rows``), the segments each agent plans (at most one per
    ``solver.lookahead``), one segment's LTI scan grid, the ODE steps over the horizon."""
    horizon, out, solver = scenario.horizon, scenario.output, scenario.solver
    instants = horizon // out.dt + 1  # a float: horizon / dt may overflow to inf
    if n * instants > out.max_rows:
        return [
            (
                "output.dt",
                f"expected at most output.max_rows = {out.max_rows:g} rows of signals, found "
                f"{n * instants:.3g} ({n} agents x {instants:.3g} instants of horizon / output.dt)"
                "; raise output.dt or output.max_rows, or shorten the horizon",
            )
        ]
    segments = horizon / solver.lookahead
    if segments > solver.max_ticks:
        return [
            (
                "solver.lookahead",
                f"expected at most solver.max_ticks = {solver.max_ticks:g} segments per agent "
                f"over the horizon (horizon / solver.lookahead), found {segments:.3g}; raise "
                "solver.lookahead or shorten the horizon",
            )
        ]
    windows = min(solver.lookahead, horizon) / solver.lti_scan_step
    if windows > MAX_SCAN_WINDOWS:
        return [
            (
                "solver.lti_scan_step",
                f"expected at most {MAX_SCAN_WINDOWS:g} scan windows per segment "
                f"(min(solver.lookahead, horizon) / solver.lti_scan_step), found {windows:.3g}",
            )
        ]
    if solver.max_step is not None and horizon / solver.max_step > solver.max_ticks:
        return [
            (
                "solver.max_step",
                f"expected at most solver.max_ticks = {solver.max_ticks:g} solver steps over the "
                f"horizon (horizon / solver.max_step), found {horizon / solver.max_step:.3g}",
            )
        ]
    return []


def _network_check(
    scenario: Scenario, mechanism, graphs: list[tuple[str, Topology]], file: str
) -> list[tuple[str, str]]:
    """The network rules of spec 07 §13 (`etcsim.engine.network.network_problems`); with
    ``channel.mac.on_violation: warn`` a violation is a `ScenarioWarning` instead. A valid
    network whose demand exceeds its capacity (`etcsim.engine.network.load_problem`) is a
    `ScenarioWarning` too: legal, and what a study of overload runs."""
    channel = scenario.channel
    declared = mechanism.messages(scenario) if hasattr(mechanism, "messages") else {}
    senders: set[int] = set()
    if channel.network:
        if declared and all(spec.senders is not None for spec in declared.values()):
            senders = {s for spec in declared.values() for s in spec.senders}
        else:
            senders = {i for _, tp in graphs for i in range(tp.n) if len(tp.out_neighbours(i))}
    errors, violations = network_problems(
        channel,
        graphs[0][1].n,
        senders,
        declared,
        mechanism.has_positions(scenario),
        scenario.model,
    )
    if not errors and not violations and channel.network and declared:
        overload = load_problem(channel, declared, senders)
        if overload is not None:
            warnings.warn(ScenarioWarning(file, "channel.mac", overload), stacklevel=2)
    if getattr(channel.mac, "on_violation", "error") == "warn":
        for key, message in violations:
            warnings.warn(ScenarioWarning(file, key, message), stacklevel=2)
        return errors
    return errors + violations


def _positions_check(scenario: Scenario, mechanism) -> list[tuple[str, str]]:
    """A ``distance`` delay model needs agents that report positions."""
    if mechanism.has_positions(scenario):
        return []
    channel = scenario.channel
    delays = [("channel.delay", channel.delay)]
    delays += [(f"channel.links.{k}.delay", ln.delay) for k, ln in enumerate(channel.links)]
    return [
        (
            key,
            f"expected a delay model without positions (the {scenario.model} model's "
            "agents have none), found model distance",
        )
        for key, delay in delays
        if delay is not None and delay.model == "distance"
    ]


def load_scenario(
    path: str | Path, overrides: Sequence[str] = (), seed: int | None = None
) -> Scenario:
    """Load, extend, override and validate a scenario file.

    Parameters
    ----------
    path : str or Path
        The YAML file.
    overrides : sequence of str
        ``key.path=value`` items, applied after ``extends:``.
    seed : int, optional
        Replaces the scenario's seed.
    """
    data = apply_overrides(load_raw(path), overrides)
    if seed is not None:
        data["seed"] = seed
    return parse_scenario(data, str(path))


def dump_scenario(scenario: Scenario) -> str:
    """The fully resolved scenario as YAML; loading it gives back an equal scenario."""
    from etcsim.mechanisms import section_of

    data = to_data(scenario)
    data[section_of(scenario.model)] = to_data(scenario.params)
    # libyaml's emitter writes the same text as PyYAML's (checked on every shipped scenario).
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    return yaml.dump(data, Dumper=dumper, sort_keys=False, default_flow_style=None)
