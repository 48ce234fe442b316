"""Conceptual Figures 4.1-4.4 of thesis Chapter 4 (spec 04 §9.3), with their verdicts as computed.

Every verdict a figure shows is the ``verdict`` of `observability_report` for that scene (see
`verdicts`), and every image target is the twin that the moving-mirror test returns
(`ObservabilityReport.twin`, spec 04 §4.5, §8.3), never a hand-placed point or label.

* Fig. 4.1 (spec 04 §4.3): a tracker accelerating along a line parallel to a constant-velocity
  target, p(t) = (t + 0.05 t^3 / 3, 0), q(t) = (0, 20) + t (1, 0), t in [0, 50]. The virtual
  target q'(t) = (t, -20), mirrored across the tracker's line, has the same ranges: model B is
  unobservable although the tracker accelerates. Right panel: both ranges against time.
* Fig. 4.2 (§4.1): a fixed target (20, 30) seen along the straight path p = (-50 + t, 0),
  t in [0, 100] (black, with the image target (20, -30)), and along a unicycle from (-50, 0)
  heading east at V = 1 m/s, turning at 0.02 rad/s (red); model A.
* Fig. 4.3 (§4.3): the cycloid family r_x = r_y = 10, omega = 1, c_y = 0, c_x in {0, 5, 10, 15},
  t in [0, 20] (circle, looped trochoid, cycloid, curtate trochoid); all pass model B.
* Fig. 4.4 (§5): two trackers, tracker 2 parked at (0, 0), fixed target (20, 30), t in [0, 50].
  Left: tracker 1 on the line through (0, 0) and (-40, -20), p_1 = (-40 + 0.6 t, -20 + 0.3 t),
  with the target's image across that line. Right: tracker 1 on a circular arc off the line (a
  unicycle from (-40, -20) heading east, 1 m/s, 0.03 rad/s; the spec leaves the arc open). Each
  panel gives the ``difference`` and ``stacked`` verdicts of model A.

Usage::

    python tools/figures_ch4.py [--out runs/figures_ch4]
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from etcsim.analysis.figures import plt, save_figure
from etcsim.estimation.trajectories import Cycloid, ExpressionPath, Trajectory, Unicycle
from etcsim.observability import ObservabilityReport, model_ranges, observability_report

ROOT = Path(__file__).resolve().parents[1]
TARGET = (20.0, 30.0)  # the fixed target of Figs. 4.2 and 4.4, m
CYCLOID_DRIFTS = (0.0, 5.0, 10.0, 15.0)  # c_x of Fig. 4.3, m/s
PARKED = ExpressionPath(components=("0", "0"))  # tracker 2 of Fig. 4.4


@dataclass(frozen=True)
class Scene:
    """Tracker paths, a window, a target model and the true target state of one figure part.

    Parameters
    ----------
    trackers : tuple of Trajectory
        One path (single mode) or two (Fig. 4.4).
    window : (float, float)
        Observation window, s.
    model : str
        Target model of `observability_report` (``fixed`` or ``const_velocity`` here).
    x_true : tuple of float, optional
        True state at the window start, q (fixed) or (q0, v) (const_velocity), m and m/s;
        None where the figure draws no target.
    mode : str, optional
        ``difference`` or ``stacked`` for two trackers; None for the default.
    """

    trackers: tuple[Trajectory, ...]
    window: tuple[float, float]
    model: str
    x_true: tuple[float, ...] | None = None
    mode: str | None = None

    def times(self, samples: int = 401) -> np.ndarray:
        """Uniform samples of the window, s."""
        return np.linspace(*self.window, samples)


def _scenes() -> dict[str, Scene]:
    """Every scene of Figs. 4.1-4.4 by name (spec 04 §9.3 parameters)."""
    line = ExpressionPath(components=("-40 + 0.6*t", "-20 + 0.3*t"))  # through (0, 0)
    arc = Unicycle(start=(-40.0, -20.0), speed=1.0, heading=0.0, turn_rate=0.03)
    scenes = {
        "4.1 parallel": Scene(
            (ExpressionPath(components=("t + 0.05*t**3/3", "0")),),
            (0.0, 50.0),
            "const_velocity",
            (0.0, 20.0, 1.0, 0.0),
        ),
        "4.2 line": Scene(
            (ExpressionPath(components=("-50 + t", "0")),), (0.0, 100.0), "fixed", TARGET
        ),
        "4.2 unicycle": Scene(
            (Unicycle(start=(-50.0, 0.0), speed=1.0, turn_rate=0.02),),
            (0.0, 100.0),
            "fixed",
            TARGET,
        ),
    }
    for cx in CYCLOID_DRIFTS:
        cycloid = Cycloid(rx=10.0, ry=10.0, omega=1.0, cx=cx, cy=0.0)
        scenes[f"4.3 cx={cx:g}"] = Scene((cycloid,), (0.0, 20.0), "const_velocity")
    for name, tracker_1 in (("line", line), ("arc", arc)):
        for mode in ("difference", "stacked"):
            scenes[f"4.4 {name} {mode}"] = Scene(
                (tracker_1, PARKED), (0.0, 50.0), "fixed", TARGET, mode
            )
    return scenes


SCENES = _scenes()


@functools.cache
def report(name: str) -> ObservabilityReport:
    """`observability_report` of scene `name` on its window."""
    scene = SCENES[name]
    return observability_report(
        None, list(scene.trackers), scene.model, mode=scene.mode, window=scene.window
    )


def verdicts() -> dict[str, str]:
    """The verdict of every scene by name, as the figures show them."""
    return {name: report(name).verdict for name in SCENES}


def image(name: str) -> np.ndarray | None:
    """The mirror twin of the scene's true state, or None where no twin is known."""
    twin = report(name).twin
    return None if twin is None else twin(np.array(SCENES[name].x_true))


def target_path(state: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Planar target q(t) = sum_j x_j (t - t0)^j / j! of a state x = (q0, v, ...), shape (N, 2)."""
    delta = t - t[0]
    blocks = np.reshape(state, (-1, 2))
    return sum(np.outer(delta**j / math.factorial(j), x) for j, x in enumerate(blocks))


def _start_marked(ax, p: np.ndarray, **style) -> None:
    """A path with a circle at its start."""
    (line,) = ax.plot(*p.T, **style)
    ax.plot(*p[0], "o", color=line.get_color())


def _finish(ax, title: str, *, aspect: str = "equal", legend: str = "best", ncol: int = 1) -> None:
    """Axis labels, aspect, grid and legend."""
    ax.set(xlabel="x [m]", ylabel="y [m]", title=title, aspect=aspect)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc=legend, ncol=ncol)


def _image(ax, twin: np.ndarray | None, color: str, label: str) -> None:
    """The image target as a hollow star, joined to the target by a dotted segment."""
    if twin is not None:
        ax.plot(*np.stack([TARGET, twin]).T, ":", color="grey", linewidth=0.8)
        ax.plot(*twin, "*", color=color, mfc="none", markersize=14, label=label)


def fig4_1(path: Path) -> Path:
    """Tracker, target and virtual target, and their ranges: model B fails (§4.3)."""
    name = "4.1 parallel"
    scene, t = SCENES[name], SCENES[name].times()
    p = scene.trackers[0].position(t)
    x_true, x_twin = np.array(scene.x_true), image(name)
    r, r_twin = (model_ranges(scene.model, t, p, x) for x in (x_true, x_twin))
    difference = np.max(np.abs(r - r_twin)) / np.max(r)
    fig, (ax, ax_r) = plt.subplots(1, 2, figsize=(11, 4))
    _start_marked(ax, p, color="k", label="tracker p(t)")
    _start_marked(ax, target_path(x_true, t), color="C0", label="target q(t)")
    _start_marked(ax, target_path(x_twin, t), color="C3", ls="--", label="virtual target q'(t)")
    for k in np.linspace(0, t.size - 1, 5).astype(int)[1:-1]:
        for q in (target_path(x_true, t), target_path(x_twin, t)):
            ax.plot(*np.stack([p[k], q[k]]).T, ":", color="grey", linewidth=0.8)
    ax.set_ylim(-40, 70)
    _finish(ax, "Tracker parallel to the target", aspect="auto", legend="upper left")
    ax_r.plot(t, r, color="C0", label="r(t), target")
    ax_r.plot(t, r_twin, "--", color="C3", label="r'(t), virtual target")
    ax_r.set(xlabel="t [s]", ylabel="range [m]", title="Ranges")
    ax_r.grid(True, alpha=0.3)
    ax_r.legend(fontsize="small")
    verdict = report(name).verdict
    fig.suptitle(f"Fig. 4.1: model B {verdict}; max |r - r'| / max r = {difference:.1e}")
    return save_figure(fig, path)


def fig4_2(path: Path) -> Path:
    """A fixed target seen along a straight path and along a turning unicycle (§4.1)."""
    fig, ax = plt.subplots(figsize=(6, 5))
    for name, color, label in (
        ("4.2 line", "k", "straight path"),
        ("4.2 unicycle", "r", "unicycle"),
    ):
        scene = SCENES[name]
        p = scene.trackers[0].position(scene.times())
        _start_marked(ax, p, color=color, label=f"{label}: model A {report(name).verdict}")
    ax.plot(*TARGET, "*", color="C0", markersize=14, label="target")
    _image(ax, image("4.2 line"), "k", "image target (straight path)")
    ax.set_ylim(-40, 100)
    _finish(ax, "Fig. 4.2: fixed target, one tracker", legend="upper right")
    return save_figure(fig, path)


def fig4_3(path: Path) -> Path:
    """The cycloid family, each path labelled with its model-B verdict (§4.3)."""
    fig, ax = plt.subplots(figsize=(10, 3.2))
    for cx in CYCLOID_DRIFTS:
        name = f"4.3 cx={cx:g}"
        scene = SCENES[name]
        p = scene.trackers[0].position(scene.times(1001))
        _start_marked(ax, p, linewidth=1.0, label=f"c_x = {cx:g}: model B {report(name).verdict}")
    ax.set_ylim(-15, 40)
    _finish(
        ax,
        "Fig. 4.3: cycloid-type trackers, r_x = r_y = 10, omega = 1",
        legend="upper center",
        ncol=2,
    )
    return save_figure(fig, path)


def fig4_4(path: Path) -> Path:
    """Two trackers, a fixed target: tracker 1 on a line through tracker 2, or on an arc (§5)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), sharex=True, sharey=True)
    for ax, kind in zip(axes, ("line", "arc"), strict=True):
        scene = SCENES[f"4.4 {kind} difference"]
        p_1, p_2 = (tracker.position(scene.times()) for tracker in scene.trackers)
        _start_marked(ax, p_1, color="r", label=f"tracker 1 ({kind})")
        ax.plot(*p_2[0], "s", color="k", label="tracker 2 (parked)")
        ax.plot(*TARGET, "*", color="C0", markersize=14, label="target")
        _image(ax, image(f"4.4 {kind} difference"), "C3", "image target")
        modes = [
            f"{mode}: {report(f'4.4 {kind} {mode}').verdict}" for mode in ("difference", "stacked")
        ]
        _finish(ax, "model A\n" + "\n".join(modes), legend="upper left")
    fig.suptitle("Fig. 4.4: two trackers, fixed target")
    return save_figure(fig, path)


FIGURES = {"fig4_1": fig4_1, "fig4_2": fig4_2, "fig4_3": fig4_3, "fig4_4": fig4_4}


def main(argv: list[str] | None = None) -> int:
    """Write fig4_1.png .. fig4_4.png under --out and print every scene's verdict."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "figures_ch4")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for stem, draw in FIGURES.items():
        print(draw(args.out / f"{stem}.png"))
    for name, verdict in verdicts().items():
        print(f"{name:22s} {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
