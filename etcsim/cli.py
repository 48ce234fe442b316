"""Command-line interface: ``etcsim run | validate | design | info | sweep | plot | list``.

Deliberate errors (`EtcsimError`) print one line and exit with status 2 for bad input
(`ScenarioError`) and 1 otherwise; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path

from etcsim.errors import EtcsimError, ScenarioError, ScenarioWarning
from etcsim.shipped import resolve_scenario as _resolve
from etcsim.shipped import shipped_scenarios
from etcsim.threads import limit_threads

__all__ = ["main", "shipped_scenarios"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit status 2, like bad input."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def _positive(text: str) -> int:
    """An integer >= 1 (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, found {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, found {value}")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="etcsim",
        description="etcsim: simulate networks of agents that communicate when a trigger fires "
        "(run, validate, design, info, sweep, plot, list)",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario and write its run folder")
    run.add_argument("scenario", help="scenario file, or the name of a shipped scenario")
    run.add_argument("--out", type=Path, help="run folder (default runs/<scenario name>)")
    run.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="K=V",
        help="override a scenario key, e.g. --set rendezvous.gain=2",
    )
    run.add_argument("--seed", type=int, help="root seed, replacing the scenario's")
    run.add_argument("--plot", action="store_true", help="also draw the figures")
    run.add_argument(
        "--strict",
        action="store_true",
        help="exit with status 1 when a trigger invariant was violated",
    )
    val = sub.add_parser("validate", help="check a scenario file and print it resolved")
    val.add_argument("scenario")
    val.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V")
    des = sub.add_parser("design", help="print the gain design and bounds of a scenario")
    des.add_argument("scenario")
    des.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V")
    info = sub.add_parser(
        "info",
        help="print the model's report: solvability conditions, gain design, optimality "
        "checks or, with a MAC, the network and its delay bounds",
    )
    info.add_argument("scenario")
    info.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V")
    info.add_argument("--json", action="store_true", help="print the report as JSON")
    sw = sub.add_parser("sweep", help="run a grid of overrides x seeds, then chart and tabulate")
    sw.add_argument("scenario")
    sw.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="vary KEY over values or a range, e.g. logspace(-4,-1,7)",
    )
    sw.add_argument(
        "--zip",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="vary several keys together (same number of values)",
    )
    sw.add_argument(
        "--seeds",
        metavar="N|SEEDS",
        help="seeds per point: a count N spawned from the root seed, or the seeds as given, "
        "e.g. 10,11,12 or range(10,20) (default: the sweep block's, or 1)",
    )
    sw.add_argument("--seed", type=int, help="root seed of the sweep (default: the scenario's)")
    sw.add_argument(
        "--workers", type=_positive, default=os.cpu_count() or 1, help="worker processes"
    )
    sw.add_argument(
        "--max-points",
        type=_positive,
        help="refuse a sweep of more points than this before planning it (default 100000)",
    )
    sw.add_argument(
        "--dask",
        metavar="ADDRESS|local",
        help="run on a Dask scheduler, or on a LocalCluster with 'local'",
    )
    sw.add_argument("--out", type=Path, help="sweep folder (default runs/<scenario name>-sweep)")
    sw.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V")
    pl = sub.add_parser("plot", help="redraw the figures of a sweep folder")
    pl.add_argument("folder", type=Path)
    pl.add_argument("--x", help="column for the x axis (default: the model's error metric)")
    pl.add_argument("--y", help="column for the y axis (default: the model's message metric)")
    pl.add_argument("--by", help="one curve per value of this column")
    ls = sub.add_parser("list", help="list the shipped scenarios, or the models and channel models")
    ls.add_argument(
        "--models",
        action="store_true",
        help="list the models, delay models and loss models instead: built-in, or the "
        "plug-in's distribution and version",
    )
    return parser


def _cmd_run(args) -> int:
    from etcsim.api import run
    from etcsim.scenario import load_scenario

    scenario = load_scenario(_resolve(args.scenario), args.overrides, args.seed)
    out = args.out or Path("runs") / scenario.name
    start = time.perf_counter()
    result = run(scenario, out=out, plot=args.plot, progress=True).result
    totals = result.summary["totals"]
    print(
        f"{scenario.name}: {totals['broadcasts']} broadcasts, {totals['deliveries']} deliveries, "
        f"{totals['drops']} drops in {time.perf_counter() - start:.2f} s -> {out}"
    )
    if result.violations:
        print(_violation_warning(result.violations, result.scenario.solver), file=sys.stderr)
        return 1 if args.strict else 0
    return 0


def _violation_warning(violations, solver) -> str:
    t, agent, trigger, _ = min(violations)
    worst = max(v[3] for v in violations)
    agents = ", ".join(str(a + 1) for a in sorted({v[1] for v in violations}))
    return (
        f"warning: {len(violations)} trigger invariant violation(s) (g above "
        f"solver.invariant_tol={solver.invariant_tol:g} of the threshold without firing) "
        f"at agents {agents}; first: agent {agent + 1}, '{trigger}' at t={t:.9g} s; "
        f"largest excess {worst:.3g}"
    )


def _cmd_validate(args) -> int:
    from etcsim.scenario import dump_scenario, load_scenario

    sys.stdout.write(dump_scenario(load_scenario(_resolve(args.scenario), args.overrides)))
    return 0


def _mechanism_with(args, attribute: str, what: str):
    """The scenario of `args` and its mechanism, which must provide `attribute`."""
    from etcsim.mechanisms import MECHANISMS
    from etcsim.scenario import load_scenario

    path = _resolve(args.scenario)
    scenario = load_scenario(path, args.overrides)
    mechanism = MECHANISMS[scenario.model]
    if not hasattr(mechanism, attribute):
        raise ScenarioError(
            str(path), "model", f"expected a model with {what}, found {scenario.model!r}"
        )
    return scenario, mechanism


def _cmd_design(args) -> int:
    import numpy as np

    scenario, mechanism = _mechanism_with(args, "design_report", "a gain design")
    r = mechanism.design_report(scenario)
    with np.printoptions(precision=6, suppress=False, linewidth=100):
        print(f"K      = {np.array(r['K'])}")
        print(f"c      = {r['c']:.6g}   (tau = {r['tau']:.6g}, mu = {r['mu']:.6g})")
        print(f"a(L)   = {r['a_L']:.6g}")
        print(f"r1     = {r['r1']:.6g}   (2.36, ETC-A; sqrt variant {r['r1_sqrt']:.4g})")
        print(f"r2     = {r['r2']:.6g}   (2.62, ETC-B; sqrt variant {r['r2_sqrt']:.4g})")
        print(f"LMI    = {r['lmi_max_eig']:.6g}   (lambda_max of (2.31c), < 0 is feasible)")
        print(f"tau_1  = {r['tau1_corrected']:.3g} s   (2.60, corrected per errata E3)")
    return 0


def _cmd_info(args) -> int:
    import json

    scenario, mechanism = _mechanism_with(args, "info", "an info report")
    report = mechanism.info(scenario)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    rows = _info_rows(report)
    width = max((len(key) for key, _ in rows), default=0)
    for key, value in rows:
        text = _info_text(value).replace("\n", "\n" + " " * (width + 2))
        print(f"{key:<{width}}  {text}")
    return 0


def _info_rows(report: dict, prefix: str = "") -> list[tuple[str, object]]:
    """The (key, value) rows of an info report: a dict that holds dicts opens into dotted keys
    (``network.kinds.gamma``), a list of dicts into numbered ones (``targets.1``), a dict of
    plain values stays one row."""
    rows = []
    for key, value in report.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and any(isinstance(v, dict) for v in value.values()):
            rows.extend(_info_rows(value, name + "."))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            # A list of records (one per target, say): one row each, numbered from 1.
            rows.extend(_info_rows({str(k): v for k, v in enumerate(value, 1)}, name + "."))
        else:
            rows.append((name, value))
    return rows


def _info_text(value) -> str:
    """One value of an info report: numbers to 6 digits, matrices as numpy prints them, words
    joined by semicolons, an undefined value as ``null``."""
    import numpy as np

    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        width = {k: 11 if isinstance(v, float) else 0 for k, v in value.items()}
        return "  ".join(f"{k} {_info_text(v):>{width[k]}}" for k, v in value.items())
    if value is None:
        return "null"
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return "; ".join(value) if value else "none"
    if isinstance(value, list):
        with np.printoptions(precision=6, linewidth=100):
            return str(np.array(value))
    return str(value)


def _cmd_sweep(args) -> int:
    from etcsim.api import run_planned_sweep
    from etcsim.sweeps.grid import split_arguments

    given = {
        option: split_arguments(items, option)
        for option, items in (("grid", args.grid), ("zip", args.zip))
    }
    result = run_planned_sweep(
        _resolve(args.scenario),
        args.overrides,
        given,
        args.seeds,
        args.seed,
        args.out,
        workers=args.workers,
        dask=args.dask,
        progress=True,
        max_points=args.max_points,
        source=("<command line>", "--{option} {key}", "--seeds"),
    )
    print(
        f"{result.name}: {len(result.table)} points ({result.ran} run now, {result.skipped} "
        f"already done) -> {result.folder / 'summary.parquet'}"
    )
    return 0


def _cmd_plot(args) -> int:
    import pyarrow as pa

    from etcsim.sweeps.figures import draw_sweep

    missing = [n for n in ("summary.parquet", "sweep.json") if not (args.folder / n).is_file()]
    if missing:
        found = ", ".join(missing)
        raise ScenarioError(str(args.folder), "", f"expected a sweep folder, found no {found}")
    try:
        paths = draw_sweep(args.folder, args.x, args.y, args.by)
    except ScenarioError:
        raise  # a column not in the table: already one line (and a ValueError)
    except FileNotFoundError as exc:  # a point's events.parquet, for the histograms
        raise ScenarioError(
            str(args.folder),
            "",
            f"expected a complete sweep folder, found no {exc.filename or exc}",
        ) from None
    except (pa.ArrowInvalid, ValueError, OSError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError(
            str(args.folder), "", f"expected a readable sweep folder: {first}"
        ) from None
    for path in paths:
        print(path)
    return 0


def _cmd_list(args) -> int:
    from etcsim.scenario import load_raw

    if args.models:
        return _list_models()
    for path in shipped_scenarios():
        data = load_raw(path)
        print(f"{path.stem:32s} {data.get('model', '?'):12s} {data.get('description', '')}")
    return 0


def _list_models() -> int:
    """One line per model, delay model and loss model: the scenario key it goes under
    (``model``, ``channel.delay``, ``channel.loss``), its name and origin; a broken plug-in
    says why it is left out."""
    from etcsim.engine.channel import channel_model_entries
    from etcsim.mechanisms import mechanism_entries

    rows = [("model", e.name, e.origin, e.error) for e in mechanism_entries()]
    rows += [(f"channel.{e.family}", e.name, e.origin, e.error) for e in channel_model_entries()]
    widths = [max(len(row[k]) for row in rows) for k in range(3)]
    for *columns, error in rows:
        line = "  ".join(f"{c:<{w}}" for c, w in zip(columns, widths, strict=True))
        print(f"{line}  broken: {error}" if error else line.rstrip())
    return 0


_INTERRUPTED = {"run": "no run folder written"}


def _show(caught: list[warnings.WarningMessage]) -> None:
    """Print the warnings a finished command raised, each once. A command that stops with an
    error prints that one line only: its warnings (numpy's overflow before a solver failure)
    are the error's symptoms, not news."""
    seen = set()
    for w in caught:
        key = (w.category, str(w.message), w.filename, w.lineno)
        if key not in seen:
            seen.add(key)
            if issubclass(w.category, ScenarioWarning):  # a relaxed rule: one line, like errors
                sys.stderr.write(f"warning: {w.message}\n")
                continue
            sys.stderr.write(warnings.formatwarning(w.message, w.category, w.filename, w.lineno))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``etcsim`` console script; returns the exit status."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error already printed in one line
        return exc.code
    commands = {
        "run": _cmd_run,
        "validate": _cmd_validate,
        "design": _cmd_design,
        "info": _cmd_info,
        "sweep": _cmd_sweep,
        "plot": _cmd_plot,
        "list": _cmd_list,
    }
    command = commands[args.command]
    try:
        with limit_threads(), warnings.catch_warnings(record=True) as caught:
            status = command(args)
        _show(caught)
        return status
    except ScenarioError as exc:
        print(exc, file=sys.stderr)
        return 2
    except EtcsimError as exc:
        print(exc, file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        # Ctrl-C: one line and the shell's status for SIGINT; nothing half-written stays.
        what = str(exc) or _INTERRUPTED.get(args.command, "")
        print(f"error: interrupted{'; ' + what if what else ''}", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: not an error of ours.
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        return 0
