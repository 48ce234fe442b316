"""Command-line interface: ``etcsim run | validate | design | info | sweep | plot | list``.

Deliberate errors (`EtcsimError`) print one line and exit with status 2 for bad input
(`ScenarioError`) and 1 otherwise; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from etcsim.errors import EtcsimError, ScenarioError

__all__ = ["main", "shipped_scenarios"]

_CHECKOUT_SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def shipped_scenarios() -> list[Path]:
    """Scenario files in ./scenarios and in the checkout etcsim was installed from."""
    seen, found = set(), []
    for folder in (Path.cwd() / "scenarios", _CHECKOUT_SCENARIOS):
        for path in sorted(folder.glob("*.yaml")) if folder.is_dir() else ():
            if path.resolve() not in seen:
                seen.add(path.resolve())
                found.append(path)
    return found


def _resolve(name: str) -> Path:
    path = Path(name)
    if path.exists() or path.suffix:
        return path
    for candidate in shipped_scenarios():
        if candidate.stem == name:
            return candidate
    return path


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="etcsim", description=__doc__.splitlines()[0])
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
    info = sub.add_parser("info", help="print the model's report: gain design or solvability")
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
    sw.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="worker processes")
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
    sub.add_parser("list", help="list the shipped scenarios")
    return parser


def _cmd_run(args) -> int:
    from tqdm import tqdm

    from etcsim.results import write_run
    from etcsim.runner import simulate
    from etcsim.scenario import load_scenario

    scenario = load_scenario(_resolve(args.scenario), args.overrides, args.seed)
    out = args.out or Path("runs") / scenario.name
    start = time.perf_counter()
    bar_format = "{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]"
    # delay: the bar appears only on runs longer than a few seconds.
    with tqdm(
        total=scenario.horizon,
        delay=2.0,
        file=sys.stderr,
        leave=False,
        bar_format=bar_format,
        disable=None,
    ) as bar:
        result = simulate(scenario, progress=lambda t: bar.update(t - bar.n))
    write_run(result, out, plot=args.plot)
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


def _cmd_design(args) -> int:
    import numpy as np

    from etcsim.models import MODELS
    from etcsim.scenario import load_scenario

    path = _resolve(args.scenario)
    scenario = load_scenario(path, args.overrides)
    mechanism = MODELS[scenario.model]
    if not hasattr(mechanism, "design_report"):
        raise ScenarioError(
            str(path), "model", f"expected a model with a gain design, found {scenario.model!r}"
        )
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

    from etcsim.models import MODELS
    from etcsim.scenario import load_scenario

    path = _resolve(args.scenario)
    scenario = load_scenario(path, args.overrides)
    mechanism = MODELS[scenario.model]
    if not hasattr(mechanism, "info"):
        raise ScenarioError(
            str(path), "model", f"expected a model with an info report, found {scenario.model!r}"
        )
    report = mechanism.info(scenario)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    width = max(map(len, report), default=0)
    for key, value in report.items():
        text = _info_text(value).replace("\n", "\n" + " " * (width + 2))
        print(f"{key:<{width}}  {text}")
    return 0


def _info_text(value) -> str:
    """One value of an info report: numbers to 6 digits, matrices as numpy prints them."""
    import numpy as np

    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        width = {k: 11 if isinstance(v, float) else 0 for k, v in value.items()}
        return "  ".join(f"{k} {_info_text(v):>{width[k]}}" for k, v in value.items())
    if isinstance(value, list):
        with np.printoptions(precision=6, linewidth=100):
            return str(np.array(value))
    return str(value)


def _cmd_sweep(args) -> int:
    from etcsim.models import MODELS
    from etcsim.scenario import apply_overrides, load_raw, parse_scenario
    from etcsim.sweep.grid import parse_seeds, plan_points, sweep_axes
    from etcsim.sweep.runner import run_sweep

    path = _resolve(args.scenario)
    file = str(path)
    base = apply_overrides(load_raw(path), args.overrides)
    scenario = parse_scenario(base, file)
    block = scenario.sweep
    axes = sweep_axes(block, args.grid, args.zip, file)
    if not axes["grid"] and not axes["zip"] and args.seeds is None and block is None:
        raise ScenarioError(
            file, "sweep", "expected --grid, --zip, --seeds or a sweep: block, found none"
        )
    if args.seeds is not None:
        seeds = parse_seeds(args.seeds, ("<command line>", "--seeds"))
    else:
        seeds = parse_seeds(block.seeds, (file, "sweep.seeds")) if block else 1
    root = args.seed if args.seed is not None else scenario.seed
    points = plan_points(base, file, axes["grid"], axes["zip"], seeds, root)
    out = args.out or Path("runs") / f"{scenario.name}-sweep"
    meta = {
        "scenario": scenario.name,
        "model": scenario.model,
        "source": file,
        "keys": [*axes["grid"], *axes["zip"]],
        "seeds": seeds,
        "root_seed": root,
        "error_metric": MODELS[scenario.model].error_metric,
        "message_metric": getattr(MODELS[scenario.model], "message_metric", "broadcasts"),
    }
    result = run_sweep(points, out, meta, workers=args.workers, dask=args.dask)
    print(
        f"{scenario.name}: {len(points)} points ({result.ran} run now, {result.skipped} "
        f"already done) -> {out / 'summary.parquet'}"
    )
    return 0


def _cmd_plot(args) -> int:
    from etcsim.sweep.figures import draw_sweep

    if not (args.folder / "summary.parquet").is_file():
        raise ScenarioError(str(args.folder), "", "expected a sweep folder with summary.parquet")
    for path in draw_sweep(args.folder, args.x, args.y, args.by):
        print(path)
    return 0


def _cmd_list(args) -> int:
    from etcsim.scenario import load_raw

    for path in shipped_scenarios():
        data = load_raw(path)
        print(f"{path.stem:32s} {data.get('model', '?'):12s} {data.get('description', '')}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``etcsim`` console script; returns the exit status."""
    args = _parser().parse_args(argv)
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
        return command(args)
    except ScenarioError as exc:
        print(exc, file=sys.stderr)
        return 2
    except EtcsimError as exc:
        print(exc, file=sys.stderr)
        return 1
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: not an error of ours.
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        return 0
