"""Figures of a ``ranging`` run: spec 04 Figs. 4.5-4.6 (target) and 4.7-4.8 (navigation).

Fig. 4.5 / 4.7: the tracker's (vehicle's) path, the target's (beacon) and both filters'
estimated paths, in the plane or in 3-D. Fig. 4.6 / 4.8: the position error and the velocity
(current) error norms of both filters against time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from etcsim.analysis.figures import plt, save_figure
from etcsim.analysis.metrics import signal_matrix
from etcsim.observability.agent import FILTERS

__all__ = ["draw"]

_LABELS = {"ekf": "EKF", "kf_ltv": "KF-LTV"}


def _vector(signals, name: str) -> np.ndarray:
    """The one agent's vector signal `name` as (k, d)."""
    return signal_matrix(signals, name, 1)[1][:, 0]


def _paths(ax, curves: dict[str, np.ndarray], points: dict[str, np.ndarray]) -> None:
    """Curves with a circle at their start; single points as stars; 2-D or 3-D axes."""
    for label, x in curves.items():
        (line,) = ax.plot(*x.T, label=label, linewidth=1.0)
        ax.plot(*x[:1].T, "o", color=line.get_color())
    for label, x in points.items():
        ax.plot(*np.atleast_2d(x).T, "*", markersize=12, label=label)
    ax.legend(fontsize="small")


def _errors(t, series: dict[str, dict[str, np.ndarray]], path: Path, title: str) -> Path:
    """One panel per error kind, both filters overlaid."""
    fig, axes = plt.subplots(len(series), 1, figsize=(7, 2.4 * len(series) + 0.6), sharex=True)
    for ax, (ylabel, curves) in zip(np.atleast_1d(axes), series.items(), strict=True):
        for label, y in curves.items():
            ax.plot(t, y, label=label, linewidth=1.0)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    np.atleast_1d(axes)[0].set_title(title)
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    return save_figure(fig, path)


def draw(scenario, signals, folder: Path) -> list[Path]:
    """Fig. 4.5 and 4.6 for problem ``target``, Fig. 4.7 and 4.8 for ``navigation``."""
    p = scenario.params
    t = signals.column("t").to_numpy()
    truth = _vector(signals, "q" if p.problem == "target" else "p")
    estimates = {
        f: _vector(signals, ("q_" if p.problem == "target" else "p_") + f) for f in FILTERS
    }
    pos = {_LABELS[f]: np.linalg.norm(estimates[f] - truth, axis=1) for f in FILTERS}
    three_d = truth.shape[1] == 3
    fig = plt.figure(figsize=(6, 5.5))
    ax = fig.add_subplot(projection="3d" if three_d else None)
    curves = {f"{_LABELS[f]} estimate": estimates[f] for f in FILTERS}
    if p.problem == "target":
        curves = {"tracker": _vector(signals, "p"), "target": truth, **curves}
        points, title, names = {}, "Target localisation (Fig. 4.5)", ("4.5", "4.6")
        second, ylabel = ("v", "v_"), "||v - v_hat|| [m/s]"
    else:
        curves = {"vehicle": truth, **curves}
        points, title, names = (
            {"beacon": np.array(p.beacon)},
            "Navigation (Fig. 4.7)",
            ("4.7", "4.8"),
        )
        second, ylabel = ("vc", "vc_"), "||v_c - v_c_hat|| [m/s]"
    _paths(ax, curves, points)
    ax.set(xlabel="x [m]", ylabel="y [m]", title=title)
    if three_d:
        ax.set_zlabel("z [m]")
    else:
        ax.set_aspect("equal")
    out = [save_figure(fig, folder / "trajectories.png")]
    series = {"||position error|| [m]": pos}
    if any(c.startswith(second[1]) for c in signals.column_names):
        true_second = _vector(signals, second[0])
        series[ylabel] = {
            _LABELS[f]: np.linalg.norm(_vector(signals, second[1] + f) - true_second, axis=1)
            for f in FILTERS
        }
    out.append(_errors(t, series, folder / "errors.png", f"Estimation errors (Fig. {names[1]})"))
    return out
