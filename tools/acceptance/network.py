"""Acceptance of the network layer over TDMA (spec 07 §12.1-§12.3): what ETC and periodic
communication cost and buy on the same network.

Runs through ``etcsim sweep`` (``etcsim run`` for a single point; the runs are deterministic:
no loss model, fixed delays, so one point per setting):

* the slot sweep of ``scenarios/cpf_delay_coordination_tdma.yaml`` (its ``sweep:`` block),
  with the coordination model without a MAC at 0 s and 2 s delays beside it;
* the bit-rate sweep at the tightest slot (``--zip channel.phy.bit_rate=80,...,1280 --zip
  channel.mac.slot=3.9,...,0.9``, slot = airtime + guard);
* the periodic twin of the coordination model (1 s broadcasts, 4 s slots) with
  ``newest_per_kind`` and ``fifo``, and slot-aligned ETC (``channel.queue.refresh: transmit``,
  the content of the on-air start) at 4, 8 and 16 s slots;
* Mission A: ``cpf_delay`` (no MAC), ``cpf_delay_tdma`` and ``cpf_delay_tdma_periodic`` (its
  policy sweep).

For every point it reads the worst-case age bound and Lemma 3.2's bound from ``etcsim info
--json`` of the point's resolved scenario, prints one table per study (the README's "Networks"
section), checks the hard targets of NET-SC-1 and NET-SC-2 (staleness <= the age bound and
receiver error <= the Lemma 3.2 bound at every ETC point over TDMA, no drops) and draws
``tools/acceptance/figures/tdma_slot_sweep.png``. A sweep resumes: pass ``--fresh`` after the
model changed.

Random access (spec 07 §9.2): ``etcsim sweep`` of ``traffic_aloha``, ``traffic_slotted_aloha``
and ``traffic_csma`` (their sweep blocks: the offered load G, and a = tau / T for CSMA) over
``--seeds`` seeds, each point's throughput S against the exact finite-N value (ALOHA) or spec
07's finite-N reference (CSMA) at the spec's tolerance for one seed of 2e4 s; a point passes
when 9 in 10 of its seeds are within it. Draws
``tools/acceptance/figures/random_access_throughput.png`` (S against G beside the formulas).

Chapter 6 over real media (spec 07 §12.4, §12.5): ``etcsim sweep`` of ``dec_2d_3_etc`` on the
ideal channel, ``dec_2d_3_etc_tdma`` and ``dec_2d_3_etc_csma`` over ``--seeds`` seeds from 10:
DEKF and coord messages, transmissions, energy, tail error, late and lost pairs and staleness,
medians over the seeds, and NET-SC-4 checked seed by seed.

Usage::

    python tools/acceptance/network.py [--out runs/acceptance_network] [--workers 2]
        [--seeds 10] [--quick] [--part tdma|random|dec|all] [--fresh]

Exit status 0 when every target holds, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import statistics
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq
from seeded_sweep import sweep_seeds

from etcsim.network import (
    aloha_pure,
    aloha_pure_finite,
    aloha_slotted,
    aloha_slotted_finite,
    csma_nonpersistent,
)

ROOT = Path(__file__).resolve().parents[2]
FIGURE = ROOT / "tools" / "acceptance" / "figures" / "tdma_slot_sweep.png"

PERIODIC = ("--set", "cpf.comm={mode: periodic, period: 1.0}")
# (study, label column, scenario, sweep arguments)
STUDIES = [
    ("coordination", "no MAC", "cpf_delay_coordination", ("--set", "channel.delay.value=0.0")),
    ("coordination", "no MAC", "cpf_delay_coordination", ()),
    ("coordination", "TDMA slot", "cpf_delay_coordination_tdma", None),
    ("coordination", "periodic 1 s, TDMA 4 s", "cpf_delay_coordination_tdma", (
        *PERIODIC, "--grid", "channel.queue.policy=newest_per_kind,fifo",
    )),
    ("coordination", "slot-aligned ETC", "cpf_delay_coordination_tdma", (
        "--set", "channel.queue.refresh=transmit", "--grid", "channel.mac.slot=4,8,16",
    )),
    ("bit rate", "bit rate", "cpf_delay_coordination_tdma", (
        "--zip", "channel.phy.bit_rate=80,160,320,640,1280",
        "--zip", "channel.mac.slot=3.9,2.3,1.5,1.1,0.9",
    )),
    ("Mission A", "no MAC", "cpf_delay", ()),
    ("Mission A", "ETC, TDMA 4 s", "cpf_delay_tdma", ()),
    ("Mission A", "periodic 1 s, TDMA 4 s", "cpf_delay_tdma_periodic", None),
]  # fmt: skip


@dataclass
class Point:
    study: str
    label: str
    folder: Path
    summary: dict
    bounds: dict

    @property
    def network(self) -> dict:
        return self.summary.get("network", {}).get("totals", {})

    @property
    def etc(self) -> bool:
        return "periodic" not in self.label


def sweep(name: str, folder: Path, workers: int, *arguments: str) -> list[dict]:
    """``etcsim sweep`` of ``scenarios/<name>.yaml`` with `arguments` into `folder`: the rows
    of its ``summary.parquet``."""
    scenario = str(ROOT / "scenarios" / f"{name}.yaml")
    command = [sys.executable, "-m", "etcsim", "sweep", scenario, "--workers", str(workers)]
    command += ["--out", str(folder), *arguments]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    return pq.read_table(folder / "summary.parquet").to_pylist()


def points(name: str, arguments: tuple[str, ...] | None, out: Path, workers: int) -> list[Path]:
    """The run folders of `name` with `arguments`: ``etcsim sweep`` over the scenario's own
    ``sweep:`` block (None) or over the ``--grid``/``--zip`` in `arguments` (the block
    dropped); ``etcsim run`` of one point when `arguments` vary nothing."""
    tag = "-".join(a.split("=")[0].split(".")[-1] for a in arguments or () if "=" in a)
    folder = out / (f"{name}-{tag}" if tag else name)
    scenario = str(ROOT / "scenarios" / f"{name}.yaml")
    if arguments is not None and not {"--grid", "--zip"} & set(arguments):
        command = [sys.executable, "-m", "etcsim", "run", scenario, "--out", str(folder)]
        subprocess.run([*command, *arguments], check=True, stdout=subprocess.DEVNULL)
        return [folder]
    dropped = () if arguments is None else ("--set", "sweep=null", *arguments)
    return [folder / "points" / row["point"] for row in sweep(name, folder, workers, *dropped)]


def bounds(folder: Path) -> dict:
    """``delay_bound`` and ``lemma_3_2.bound`` of the point's resolved scenario (``etcsim info``);
    empty without a MAC."""
    command = [sys.executable, "-m", "etcsim", "info", "--json"]
    report = subprocess.run(
        [*command, str(folder / "scenario.resolved.yaml")],
        check=True,
        capture_output=True,
        text=True,
    )
    network = json.loads(report.stdout).get("network")
    if network is None:
        return {}
    return {"delay": network["delay_bound"], "error": network.get("lemma_3_2", {}).get("bound")}


def setting(folder: Path, label: str) -> str:
    """The point's label: its swept value read back from the resolved scenario."""
    import yaml

    scenario = yaml.safe_load((folder / "scenario.resolved.yaml").read_text())
    channel = scenario["channel"]
    if label == "TDMA slot":
        return f"TDMA {channel['mac']['slot']:g} s"
    if label == "slot-aligned ETC":
        return f"slot-aligned ETC, TDMA {channel['mac']['slot']:g} s"
    if label == "bit rate":
        return f"{channel['phy']['bit_rate']:g} bit/s, slot {channel['mac']['slot']:g} s"
    if "mac" not in channel:
        return f"{label}, {channel['delay'].get('value', 0.0):g} s"
    if "periodic" in label:
        return f"{label}, {channel['queue']['policy']}"
    return label


def cell(value, digits: int = 3) -> str:
    if value is None:
        return "–"
    return f"{value:.{digits}g}" if isinstance(value, float) else str(value)


def table(points: list[Point]) -> list[str]:
    lines = [
        "| network | broadcasts | transmissions | superseded | staleness max [s] | age bound [s] "
        "| max receiver error | its bound | final spread | energy [J] |",
        "|---" * 10 + "|",
    ]
    for p in points:
        n, m = p.network, p.summary["metrics"]
        row = [
            p.label,
            p.summary["totals"]["broadcasts"],
            n.get("transmissions"),
            n.get("superseded"),
            n.get("staleness_max"),
            p.bounds.get("delay"),
            m["max_receiver_error"],
            p.bounds.get("error"),
            m["final_gamma_spread"],
            n.get("energy_j"),
        ]
        lines.append("| " + " | ".join(cell(v, 4) for v in row) + " |")
    return lines


def failures(points: list[Point]) -> list[str]:
    """NET-SC-1, NET-SC-2: every ETC point over TDMA within both bounds, and no drops."""
    out = []
    for p in points:
        if not p.bounds or not p.etc:
            continue
        if p.network["staleness_max"] > p.bounds["delay"]:
            out.append(f"{p.study}, {p.label}: staleness above the age bound")
        if p.summary["metrics"]["max_receiver_error"] > p.bounds["error"]:
            out.append(f"{p.study}, {p.label}: receiver error above Lemma 3.2's bound")
        if p.summary["totals"]["drops"]:
            out.append(f"{p.study}, {p.label}: drops")
    return out


def draw(points: list[Point]) -> None:
    """Staleness and receiver error against their bounds over the slot sweep."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    swept = [p for p in points if p.label.startswith("TDMA ")]
    slot = [float(p.label.split()[1]) for p in swept]
    fig, (left, right) = plt.subplots(1, 2, figsize=(9.0, 3.6), layout="constrained")
    left.plot(slot, [p.network["staleness_max"] for p in swept], "o-", label="measured")
    left.plot(slot, [p.bounds["delay"] for p in swept], "k--", label=r"bound $\bar\Delta$")
    left.set(xlabel="slot length [s]", ylabel="largest staleness [s]", title="age of what is held")
    right.plot(slot, [p.summary["metrics"]["max_receiver_error"] for p in swept], "o-",
               label="measured")  # fmt: skip
    right.plot(slot, [p.bounds["error"] for p in swept], "k--",
               label=r"Lemma 3.2: $\bar\eta + b\bar\Delta$")  # fmt: skip
    right.set(xlabel="slot length [s]", ylabel=r"max $|\gamma_j - \hat\gamma_{ij}|$",
              title="receiver error")  # fmt: skip
    for ax in (left, right):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle("Coordination of Mission A over a 5-slot FSK80 TDMA network (300 s)")
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=120)
    plt.close(fig)


# Random access against the closed forms (spec 07 §9.2): scenario -> (label, target of a
# point (load G, a) -> S, the tolerance of one seed).
N_SENDERS, T_AIR, LENGTH = 50, 1.0, 20000.0
CSMA_REFERENCE = {
    (0.5, 0.1): 0.30831, (1.0, 0.1): 0.43544, (2.0, 0.1): 0.52036,
    (0.5, 0.5): 0.22192, (1.0, 0.5): 0.24009, (2.0, 0.5): 0.17985,
}  # fmt: skip
RANDOM_ACCESS = {
    "traffic_aloha": (
        "pure ALOHA",
        lambda g, a: aloha_pure_finite(N_SENDERS, g / (N_SENDERS * T_AIR), T_AIR)[1],
        lambda s: 5 * math.sqrt(s * T_AIR / LENGTH),
    ),
    "traffic_slotted_aloha": (
        "slotted ALOHA",
        lambda g, a: aloha_slotted_finite(N_SENDERS, g / (N_SENDERS * T_AIR), T_AIR)[1],
        lambda s: 5 * math.sqrt(s * T_AIR / LENGTH),
    ),
    "traffic_csma": (
        "non-persistent CSMA",
        lambda g, a: CSMA_REFERENCE[(g, a)],
        lambda s: 4 * math.sqrt(s * T_AIR / LENGTH) + 0.003,
    ),
}
RANDOM_FIGURE = ROOT / "tools" / "acceptance" / "figures" / "random_access_throughput.png"


def closed_forms(out: Path, workers: int, seeds: int) -> tuple[list[str], list[str], dict]:
    """The three random-access sweeps over `seeds` seeds: the table lines, the failures (a
    point passes when 9 in 10 of its seeds are within the tolerance) and the measured points
    by scenario, ``{(G, a): [S of each seed]}``."""
    lines = [
        "| MAC | G | a | target S | measured S (mean, min-max) | seeds within |",
        "|---|---|---|---|---|---|",
    ]
    bad, measured = [], {}
    for name, (label, target, tolerance) in RANDOM_ACCESS.items():
        rows = sweep(name, out / f"{name}-seeds", workers, "--seeds", str(seeds))
        by_point: dict = {}
        for row in rows:
            g = round(row["traffic.rate"] * N_SENDERS * T_AIR, 6)
            a = round(row.get("channel.delay.value", 0.0) / T_AIR, 6) if "csma" in name else 0.0
            by_point.setdefault((g, a), []).append(row["throughput"])
        measured[name] = by_point
        for (g, a), values in sorted(by_point.items(), key=lambda item: (item[0][1], item[0][0])):
            s = target(g, a)
            within = sum(abs(v - s) <= tolerance(s) for v in values)
            mean = sum(values) / len(values)
            lines.append(
                f"| {label} | {g:g} | {a:g} | {s:.5f} | {mean:.5f} ({min(values):.5f}-"
                f"{max(values):.5f}) | {within} of {len(values)} |"
            )
            if within < math.ceil(0.9 * len(values)):
                bad.append(f"{label} at G = {g:g}, a = {a:g}: {within} of {len(values)} seeds")
    return lines, bad, measured


def draw_closed_forms(measured: dict) -> None:
    """S against G: the measured points beside Abramson's, Roberts's and Kleinrock-Tobagi's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    g = np.linspace(0.01, 3.0, 300)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    curves = [
        ("pure ALOHA $Ge^{-2G}$", aloha_pure, "traffic_aloha", 0.0, "C0"),
        ("slotted ALOHA $Ge^{-G}$", aloha_slotted, "traffic_slotted_aloha", 0.0, "C1"),
        ("CSMA, $a = 0.1$ (Kleinrock-Tobagi)", lambda x: csma_nonpersistent(x, 0.1),
         "traffic_csma", 0.1, "C2"),
        ("CSMA, $a = 0.5$", lambda x: csma_nonpersistent(x, 0.5), "traffic_csma", 0.5, "C3"),
    ]  # fmt: skip
    for label, formula, name, a, color in curves:
        ax.plot(g, [formula(x) for x in g], color=color, label=label)
        points = sorted((G, v) for (G, aa), vs in measured.get(name, {}).items() if aa == a
                        for v in vs)  # fmt: skip
        if points:
            ax.plot(*zip(*points, strict=True), "o", color=color, markersize=4)
    ax.set(xlabel="channel traffic G [transmissions per packet time]",
           ylabel="throughput S [successes per packet time]",
           title="Random access on the medium: N = 50 senders, 2e4 s per seed (dots)")  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend()
    RANDOM_FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(RANDOM_FIGURE, dpi=120)
    plt.close(fig)


CHAPTER_6 = {
    "dec_2d_3_etc": "ideal channel",
    "dec_2d_3_etc_tdma": "TDMA, 3 x 4 s slots",
    "dec_2d_3_etc_csma": "non-persistent CSMA",
}


def chapter_6(out: Path, workers: int, seeds: int) -> tuple[list[str], list[str]]:
    """E2D-3 on the ideal channel, TDMA and CSMA over `seeds` seeds (from 10) through
    ``etcsim sweep``: the table lines (medians over the seeds, min-max) and the failures of
    NET-SC-4 seed by seed (TDMA: staleness within the age bound, no drops, every DEKF pair
    late)."""
    import pyarrow.compute as pc

    columns = {
        "DEKF messages per tracker": lambda s, e: s["metrics"]["dekf_broadcasts"] / 3,
        "coord messages": lambda s, e: s["metrics"]["coord_broadcasts"],
        "transmissions": lambda s, e: s.get("network", {}).get("totals", {}).get("transmissions"),
        "energy [J]": lambda s, e: s.get("network", {}).get("totals", {}).get("energy_j"),
        "tail error [m]": lambda s, e: s["metrics"]["xtilde_tail_mean"],
        "late pairs": lambda s, e: s["metrics"]["dekf_late"],
        "lost pairs": lambda s, e: s["metrics"]["dekf_lost"],
        "staleness max [s]": lambda s, e: (
            s.get("network", {}).get("totals", {}).get("staleness_max")
        ),
    }
    lines = ["| channel | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
    bad = []
    for name, label in CHAPTER_6.items():
        folders = sweep_seeds(name, list(range(10, 10 + seeds)), workers, out)
        values: dict[str, list] = {c: [] for c in columns}
        bound = bounds(next(iter(folders.values()))) if "tdma" in name else None
        for seed, point in folders.items():
            summary = json.loads((point / "summary.json").read_text())
            events = pq.read_table(point / "events.parquet", columns=["kind", "msg_kind"])
            for c, read in columns.items():
                values[c].append(read(summary, events))
            if bound is not None:
                kinds = events.column("kind")
                delivered = pc.and_(
                    pc.equal(kinds, "deliver"), pc.equal(events.column("msg_kind"), "dekf")
                )
                if summary["network"]["totals"]["staleness_max"] > bound["delay"]:
                    bad.append(f"{name} seed {seed}: staleness above the age bound")
                late = summary["metrics"]["dekf_late"]
                if summary["totals"]["drops"] or late != pc.sum(delivered).as_py():
                    bad.append(f"{name} seed {seed}: drops, or a DEKF pair on time")
        cells = []
        for c in columns:
            got = [v for v in values[c] if v is not None]
            cells.append(
                "–" if not got else
                f"{statistics.median(got):.3g} ({min(got):.3g}-{max(got):.3g})"
            )  # fmt: skip
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines, bad


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "acceptance_network")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", type=int, default=10, help="seeds per random-access point")
    parser.add_argument("--quick", action="store_true", help="2 seeds per random-access point")
    parser.add_argument(
        "--part", choices=("tdma", "random", "dec", "all"), default="all", help="which to run"
    )
    parser.add_argument("--fresh", action="store_true", help="delete earlier points first")
    args = parser.parse_args(argv)
    if args.fresh and args.out.exists():
        shutil.rmtree(args.out)
    bad = []
    if args.part in ("random", "all"):
        lines, bad, measured = closed_forms(args.out, args.workers, 2 if args.quick else args.seeds)
        print("\nrandom access against the closed forms\n")
        print("\n".join(lines))
        draw_closed_forms(measured)
    if args.part in ("dec", "all"):
        lines, failed = chapter_6(args.out, args.workers, 2 if args.quick else args.seeds)
        print("\nE2D-3 (dec_2d_3_etc) over real media\n")
        print("\n".join(lines))
        bad += failed
    if args.part in ("random", "dec"):
        print("\n" + ("\n".join(bad) if bad else "every target holds"))
        return 1 if bad else 0
    found = []
    for study, label, name, arguments in STUDIES:
        for folder in points(name, arguments, args.out, args.workers):
            summary = json.loads((folder / "summary.json").read_text())
            found.append(Point(study, setting(folder, label), folder, summary, bounds(folder)))
    for study in dict.fromkeys(p.study for p in found):
        print(f"\n{study}\n")
        print("\n".join(table([p for p in found if p.study == study])))
    draw([p for p in found if p.study == "coordination"])
    bad += failures(found)
    print("\n" + ("\n".join(bad) if bad else "every target holds"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
