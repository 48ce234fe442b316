"""Matplotlib figures shared by the mechanisms (Agg backend, no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
import pyarrow.compute as pc  # noqa: E402

__all__ = ["plot_raster", "plot_series", "plot_trajectories"]


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120, metadata={"Software": None})
    plt.close(fig)
    return path


def plot_trajectories(x: np.ndarray, path: Path, title: str) -> Path:
    """Planar trajectories of every agent, x of shape (k, N, d >= 2); circles mark the start."""
    fig, ax = plt.subplots(figsize=(5, 5))
    for i in range(x.shape[1]):
        (line,) = ax.plot(x[:, i, 0], x[:, i, 1], label=f"agent {i + 1}")
        ax.plot(x[0, i, 0], x[0, i, 1], "o", color=line.get_color())
        ax.plot(x[-1, i, 0], x[-1, i, 1], "x", color=line.get_color())
    ax.set(xlabel="x1", ylabel="x2", title=title, aspect="equal")
    ax.legend(fontsize="small")
    return _save(fig, path)


def plot_raster(events: pa.Table, n_agents: int, horizon: float, path: Path) -> Path:
    """Broadcast instants, one row per agent (thesis Fig. 1.8b / 2.7a)."""
    fig, ax = plt.subplots(figsize=(7, 0.5 * n_agents + 1.2))
    sent = events.filter(pc.equal(events.column("kind"), "broadcast"))
    t = sent.column("t").to_numpy()
    agent = sent.column("agent").to_numpy()
    for i in range(1, n_agents + 1):
        ti = t[agent == i]
        ax.plot(ti, np.full(ti.size, i), "|", markersize=10, label=None)
    ax.set(
        xlim=(0, horizon),
        ylim=(0.5, n_agents + 0.5),
        xlabel="t [s]",
        ylabel="agent",
        title=f"Broadcasts ({t.size} in all)",
    )
    ax.set_yticks(range(1, n_agents + 1))
    return _save(fig, path)


def plot_series(
    t: np.ndarray, series: dict[str, np.ndarray], path: Path, title: str, *, log: bool = False
) -> Path:
    """Time series on one axis, optionally with a log y-axis."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for label, y in series.items():
        ax.plot(t, y, label=label)
    if log:
        ax.set_yscale("log")
    ax.set(xlabel="t [s]", title=title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return _save(fig, path)
