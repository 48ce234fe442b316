"""Matplotlib figures shared by the mechanisms (Agg backend, no screen needed)."""

from __future__ import annotations

import contextlib
import contextvars
import functools
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyarrow as pa

__all__ = [
    "kept_figures",
    "plot_components",
    "plot_errors",
    "plot_raster",
    "plot_series",
    "plot_trajectories",
    "pyplot",
    "save_figure",
]

_KEPT: contextvars.ContextVar[dict | None] = contextvars.ContextVar("kept_figures", default=None)
"""Where `save_figure` files the figures it writes, inside `kept_figures` (else None)."""


@functools.cache
def pyplot():
    """``matplotlib.pyplot`` on the Agg backend, imported by the first figure drawn.

    A run without figures never loads matplotlib (about half a second).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot

    return matplotlib.pyplot


def __getattr__(name: str):
    # ``from etcsim.analysis.figures import plt`` in a figure module loads pyplot then.
    if name == "plt":
        return pyplot()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def save_figure(fig, path: Path) -> Path:
    """Lay out, write as PNG (without a software stamp, so bytes do not depend on it), close.

    Inside `kept_figures` the closed figure, which keeps its axes and artists, is filed under
    `path`.
    """
    fig.tight_layout()
    fig.savefig(path, dpi=120, metadata={"Software": None})
    pyplot().close(fig)
    kept = _KEPT.get()
    if kept is not None:
        kept[Path(path)] = fig
    return path


@contextlib.contextmanager
def kept_figures() -> Iterator[dict[Path, object]]:
    """Keep every figure `save_figure` writes in the block: ``{path: matplotlib Figure}``.

    The seam through which tests read what a figure holds (axes, lines, labels) rather than
    its PNG bytes; the files written are the same.
    """
    kept: dict[Path, object] = {}
    token = _KEPT.set(kept)
    try:
        yield kept
    finally:
        _KEPT.reset(token)


def plot_trajectories(x: np.ndarray, path: Path, title: str) -> Path:
    """Planar trajectories of every agent, x of shape (k, N, d >= 2); circles mark the start."""
    fig, ax = pyplot().subplots(figsize=(5, 5))
    for i in range(x.shape[1]):
        (line,) = ax.plot(x[:, i, 0], x[:, i, 1], label=f"agent {i + 1}")
        ax.plot(x[0, i, 0], x[0, i, 1], "o", color=line.get_color())
        ax.plot(x[-1, i, 0], x[-1, i, 1], "x", color=line.get_color())
    ax.set(xlabel="x1", ylabel="x2", title=title, aspect="equal")
    ax.legend(fontsize="small")
    return save_figure(fig, path)


def plot_raster(events: pa.Table, n_agents: int, horizon: float, path: Path) -> Path:
    """Broadcast instants, one row per agent (thesis Fig. 1.8b / 2.7a)."""
    fig, ax = pyplot().subplots(figsize=(7, 0.5 * n_agents + 1.2))
    import pyarrow.compute as pc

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
    return save_figure(fig, path)


def plot_series(
    t: np.ndarray,
    series: dict[str, np.ndarray],
    path: Path,
    title: str,
    *,
    log: bool = False,
    lines: dict[str, float] | None = None,
) -> Path:
    """Time series on one axis, optionally log-scaled, with labelled horizontal lines."""
    fig, ax = pyplot().subplots(figsize=(7, 3.5))
    for label, y in series.items():
        ax.plot(t, y, label=label)
    for label, level in (lines or {}).items():
        ax.axhline(level, linestyle="--", color="grey", linewidth=1)
        ax.annotate(label, (t[-1], level), ha="right", va="bottom", fontsize="small")
    if log:
        ax.set_yscale("log")
    ax.set(xlabel="t [s]", title=title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return save_figure(fig, path)


def plot_components(t: np.ndarray, x: np.ndarray, path: Path, title: str) -> Path:
    """One panel per state component, all agents overlaid (thesis Fig. 2.6); x (k, N, n)."""
    n = x.shape[2]
    fig, axes = pyplot().subplots(n, 1, figsize=(7, 1.8 * n + 0.8), sharex=True, squeeze=False)
    for k, ax in enumerate(axes[:, 0]):
        for i in range(x.shape[1]):
            ax.plot(t, x[:, i, k], label=f"agent {i + 1}" if k == 0 else None)
        ax.set_ylabel(f"x_{k + 1}")
    axes[0, 0].set_title(title)
    axes[0, 0].legend(fontsize="x-small", ncol=min(6, x.shape[1]))
    axes[-1, 0].set_xlabel("t [s]")
    return save_figure(fig, path)


def saw_tooth(
    signals: pa.Table, records: pa.Table, agent: int, name: str
) -> tuple[np.ndarray, np.ndarray]:
    """An error signal of one agent through its values just before each reset.

    Signals are sampled on the output grid and right-continuous at events, so they never show
    the error reaching its threshold. The trigger hooks record the error just before the reset
    (column `name` of the records, hook ``trigger``); each is inserted at its instant, followed
    by the zero the replica reset leaves, so every tooth of the drawn curve touches the threshold.

    Returns
    -------
    t, value : ndarray
        The merged curve of agent `agent` (1-based), in time order.
    """
    t = signals.column("t").to_numpy()
    mine = signals.column("agent").to_numpy() == agent
    t, value = t[mine], signals.column(name).to_numpy()[mine]
    if name in records.column_names:
        hook = records.column("hook").to_numpy(zero_copy_only=False)
        at = (records.column("agent").to_numpy() == agent) & (hook == "trigger")
        t_k = records.column("t").to_numpy()[at]
        peak = records.column(name).to_numpy()[at]
        # (t_k, peak) before any grid sample at t_k (which is post-reset), then (t_k, 0).
        t = np.concatenate([t, t_k, t_k])
        value = np.concatenate([value, peak, np.zeros_like(peak)])
        rank = np.concatenate([np.ones(mine.sum()), np.zeros(t_k.size), np.ones(t_k.size)])
        order = np.lexsort((rank, t))
        t, value = t[order], value[order]
    return t, value


def plot_errors(signals: pa.Table, records: pa.Table, n_agents: int, path: Path) -> Path:
    """Per agent, ||e_i(t)|| against the threshold h_i(t) (thesis Fig. 2.7b), through the
    error just before each broadcast (`saw_tooth`)."""
    fig, axes = pyplot().subplots(
        n_agents, 1, figsize=(7, 1.2 * n_agents + 0.8), sharex=True, squeeze=False
    )
    t = signals.column("t").to_numpy()
    agent = signals.column("agent").to_numpy()
    h = signals.column("h").to_numpy()
    for i, ax in enumerate(axes[:, 0], start=1):
        mine = agent == i
        ax.plot(*saw_tooth(signals, records, i, "e_norm"), linewidth=0.8, label="||e_i||")
        ax.plot(t[mine], h[mine], "--", linewidth=0.8, label="h_i")
        ax.set_ylabel(f"agent {i}")
    axes[0, 0].legend(fontsize="x-small")
    axes[0, 0].set_title("Error against threshold (Fig. 2.7b)")
    axes[-1, 0].set_xlabel("t [s]")
    return save_figure(fig, path)
