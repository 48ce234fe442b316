"""Figures of the ``dec`` and ``dec_coordination`` models (spec 06 §9.4, thesis Figs. 6.8-6.22).

Model ``dec`` writes

* ``trajectories.png``: Fig. 6.8 (2-D) / 6.11 (3-D), or 6.15a / 6.19a with event-triggered
  coordination. Every tracker's path p, its desired point p_d and its estimate q-hat of the
  target, the true target q, and the 95 % position regions of the fused P_k|k at the first and
  the last fused epoch, centred at that epoch's x-hat (spec 06 §5.3). 2-D: ellipses in an
  equal-aspect plane (chi-square quantile 5.991). 3-D: a 3-D axes with the ellipsoids as
  wireframes (quantile 7.815), not their projections.
* ``errors.png``: Fig. 6.9 / 6.12 (6.15b / 6.19b): ||e|| and ||x-tilde|| against time.
* ``path_parameters.png`` (only with several trackers): Fig. 6.10 / 6.13 (6.16 / 6.20):
  gamma and gamma' against time, with bar-omega dashed.

Model ``dec_coordination`` writes ``path_parameters.png`` alone. With
``dec.coordination.mode: etc`` both also write ``gamma_errors.png`` (Fig. 6.17b / 6.21b:
gamma-tilde and +-h per tracker); with ``dec.dekf.mode: etc`` model ``dec`` writes ``kld.png``
(Fig. 6.18b / 6.22b: delta_k against g per epoch); with either, one broadcast raster per message
kind, ``broadcasts_<kind>.png`` (Figs. 6.17a / 6.21a for ``coord``, 6.18a / 6.22a for ``dekf``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from etcsim.analysis.figures import plot_raster, plt, save_figure, saw_tooth
from etcsim.analysis.metrics import scalar_matrix, signal_matrix

__all__ = ["draw"]

_CHI2_95 = {2: 5.991, 3: 7.815}
"""The 95 % quantile of chi-square with 2 and 3 degrees of freedom (spec 06 §5.3)."""

_THESIS = {
    (2, False): {"trajectories": "6.8", "errors": "6.9", "gammas": "6.10"},
    (3, False): {"trajectories": "6.11", "errors": "6.12", "gammas": "6.13"},
    (2, True): {
        "trajectories": "6.15a",
        "errors": "6.15b",
        "gammas": "6.16",
        "gamma_err": "6.17b",
        "kld": "6.18b",
    },
    (3, True): {
        "trajectories": "6.19a",
        "errors": "6.19b",
        "gammas": "6.20",
        "gamma_err": "6.21b",
        "kld": "6.22b",
    },
}
"""Thesis figure numbers by (dimension, event-triggered coordination)."""


def _per_tracker(ax, t: np.ndarray, values: np.ndarray, ylabel: str) -> None:
    """One curve per tracker, values of shape (k, N)."""
    for i in range(values.shape[1]):
        ax.plot(t, values[:, i], linewidth=1.0, label=f"tracker {i + 1}")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _region(centre: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Boundary of {x : (x - c)^T P^-1 (x - c) <= chi2_95}, c shape (d,), P shape (d, d).

    x = c + sqrt(chi2_95) A u with A A^T = P and u on the unit circle (d = 2: points of shape
    (2, 100)) or the unit sphere (d = 3: a mesh of shape (3, 7, 13)).
    """
    d = centre.size
    w, vectors = np.linalg.eigh(cov)
    scale = np.sqrt(_CHI2_95[d]) * vectors * np.sqrt(np.clip(w, 0.0, None))
    if d == 2:
        angle = np.linspace(0.0, 2 * np.pi, 100)
        unit = np.stack([np.cos(angle), np.sin(angle)])
    else:
        polar, azimuth = np.meshgrid(
            np.linspace(0.0, np.pi, 7), np.linspace(0.0, 2 * np.pi, 13), indexing="ij"
        )
        unit = np.stack(
            [np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)]
        )
    return centre.reshape((d,) + (1,) * (unit.ndim - 1)) + np.tensordot(scale, unit, axes=1)


def _fused_epochs(records: pa.Table, agent: int, d: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(x-hat position, position block of P_k|k) of tracker `agent` (1-based) at its first
    and its last fused epoch (hook ``late_tick``)."""
    hook = records.column("hook").to_numpy(zero_copy_only=False)
    mine = np.flatnonzero((hook == "late_tick") & (records.column("agent").to_numpy() == agent))
    rows = records.take(mine[[0, -1]])
    n = 2 * d
    x_hat = np.stack([rows.column(f"x_hat_{j + 1}").to_numpy() for j in range(d)], axis=1)
    cov = np.stack([rows.column(f"P_{j + 1}").to_numpy() for j in range(n * n)], axis=1)
    return list(zip(x_hat, cov.reshape(2, n, n)[:, :d, :d], strict=True))


def _trajectories(signals, records, n: int, d: int, path: Path, fig_no: str) -> Path:
    """Fig. 6.8 / 6.11: p, p_d and q-hat per tracker, q, and the first and last 95 % regions."""
    _, p = signal_matrix(signals, "p", n)
    _, p_d = signal_matrix(signals, "p_d", n)
    _, q_hat = signal_matrix(signals, "q_hat", n)
    _, q = signal_matrix(signals, "q", n)
    fig = plt.figure(figsize=(7, 6.5))
    ax = fig.add_subplot(projection="3d" if d == 3 else None)
    ax.plot(*q[:, 0].T, color="black", linewidth=1.5, label="target q")
    ax.plot(*q[:1, 0].T, "o", color="black")
    for i in range(n):
        colour = f"C{i}"
        ax.plot(*p[:, i].T, color=colour, linewidth=1.2, label=f"p [{i + 1}]")
        ax.plot(*p[:1, i].T, "o", color=colour)
        ax.plot(*p_d[:, i].T, ":", color=colour, linewidth=1.0, label=f"p_d [{i + 1}]")
        ax.plot(*q_hat[:, i].T, "--", color=colour, linewidth=0.8, label=f"q_hat [{i + 1}]")
        for (centre, cov), style, when in zip(
            _fused_epochs(records, i + 1, d), ("--", "-"), ("first", "last"), strict=True
        ):
            label = f"95 % region, {when} epoch" if i == 0 else None
            edge = _region(centre, cov)
            if d == 2:
                ax.plot(*edge, style, color=colour, linewidth=0.9, label=label)
            else:
                ax.plot_wireframe(
                    *edge, color=colour, linestyle=style, linewidth=0.4, alpha=0.6, label=label
                )
            ax.plot(*centre[:, None], "+", color=colour, markersize=8)
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"Trajectories and 95 % regions (Fig. {fig_no})")
    if d == 3:
        ax.set_zlabel("z [m]")
    ax.set_aspect("equal")
    ax.legend(fontsize="x-small", ncol=2)
    return save_figure(fig, path)


def _errors(signals, n: int, path: Path, fig_no: str) -> Path:
    """Fig. 6.9 / 6.12: the pursuit error ||e|| and the localisation error ||x-tilde||."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    t, e = scalar_matrix(signals, "e", n)
    _, xtilde = scalar_matrix(signals, "xtilde", n)
    _per_tracker(axes[0], t, e, "||e|| [m]")
    _per_tracker(axes[1], t, xtilde, "||x_tilde||")
    axes[0].set_title(f"Pursuit and localisation errors (Fig. {fig_no})")
    axes[0].legend(fontsize="small")
    axes[1].set_xlabel("t [s]")
    return save_figure(fig, path)


def _path_parameters(signals, n: int, omega_bar: float, path: Path, fig_no: str) -> Path:
    """Fig. 6.10 / 6.13: gamma and gamma' per tracker, bar-omega dashed."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    t, gamma = scalar_matrix(signals, "gamma", n)
    _, gamma_dot = scalar_matrix(signals, "gamma_dot", n)
    _per_tracker(axes[0], t, gamma, "gamma [rad]")
    _per_tracker(axes[1], t, gamma_dot, "gamma' [rad/s]")
    axes[1].axhline(omega_bar, color="black", linestyle="--", linewidth=1, label="bar-omega")
    axes[0].set_title(f"Path parameters and their rates (Fig. {fig_no})")
    axes[0].legend(fontsize="small")
    axes[1].legend(fontsize="small")
    axes[1].set_xlabel("t [s]")
    return save_figure(fig, path)


def _gamma_errors(signals, records, n: int, path: Path, fig_no: str) -> Path:
    """Fig. 6.17b / 6.21b: gamma-tilde of trigger (6.75) against +-h, one panel per tracker,
    with the value just before each broadcast inserted (`saw_tooth`): every tooth touches h."""
    fig, axes = plt.subplots(n, 1, figsize=(7, 1.3 * n + 0.9), sharex=True, squeeze=False)
    t, h = scalar_matrix(signals, "h", n)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(
            *saw_tooth(signals, records, i + 1, "gamma_tilde"), linewidth=0.8, label="gamma_tilde"
        )
        ax.plot(t, h[:, i], "--", color="black", linewidth=0.8, label="+-h")
        ax.plot(t, -h[:, i], "--", color="black", linewidth=0.8)
        ax.set_ylabel(f"tracker {i + 1}")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize="x-small")
    axes[0, 0].set_title(f"Coordination error against its threshold (Fig. {fig_no})")
    axes[-1, 0].set_xlabel("t [s]")
    return save_figure(fig, path)


def _kld(records, n: int, path: Path, fig_no: str) -> Path:
    """Fig. 6.18b / 6.22b: the KLD statistic delta_k = D of (6.67) against g per epoch, one
    panel per tracker; filled markers where the tracker broadcast (its replica reset)."""
    hook = records.column("hook").to_numpy(zero_copy_only=False)
    rows = np.isin(hook, ("start", "tick")) & ~np.isnan(records.column("g").to_numpy())
    agent = records.column("agent").to_numpy()[rows]
    epoch = records.column("epoch").to_numpy()[rows]
    delta = records.column("delta").to_numpy()[rows]
    g = records.column("g").to_numpy()[rows]
    sent = records.column("sent").to_numpy()[rows] == 1.0
    fig, axes = plt.subplots(n, 1, figsize=(7, 1.3 * n + 0.9), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        mine = agent == i + 1
        ax.plot(epoch[mine], delta[mine], ".-", linewidth=0.6, markersize=3, label="delta_k")
        ax.plot(epoch[mine & sent], delta[mine & sent], "o", markersize=4, label="broadcast")
        ax.plot(epoch[mine], g[mine], "--", color="black", linewidth=0.8, label="g")
        ax.set_ylabel(f"tracker {i + 1}")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize="x-small")
    axes[0, 0].set_title(f"KLD trigger statistic against its threshold (Fig. {fig_no})")
    axes[-1, 0].set_xlabel("epoch k")
    return save_figure(fig, path)


def _rasters(events: pa.Table, n: int, horizon: float, folder: Path) -> list[Path]:
    """One broadcast raster per message kind (Figs. 6.17a and 6.18a), ``broadcasts_<kind>.png``."""
    sent = events.filter(pc.equal(events.column("kind"), "broadcast"))
    kinds = sorted(set(sent.column("msg_kind").to_pylist()) - {None})
    return [
        plot_raster(
            sent.filter(pc.equal(sent.column("msg_kind"), kind)),
            n,
            horizon,
            folder / f"broadcasts_{kind}.png",
        )
        for kind in kinds
    ]


def draw(scenario, topology, events, signals, records, folder: Path, full: bool) -> list[Path]:
    """The figures of the module docstring, written into `folder`.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario; its ``params`` are the section ``dec:``.
    topology : Topology
        The graph; ``topology.n`` trackers.
    events, signals, records : pyarrow.Table
        The run's event log, signals on a common grid, and the behaviours' records.
    folder : Path
        An existing folder.
    full : bool
        True for model ``dec``, False for ``dec_coordination`` (path parameters only).

    Returns
    -------
    list of Path
        The files written, in the order of the module docstring.
    """
    p, n = scenario.params, topology.n
    kld = full and p.dekf.mode == "etc"
    etc = p.coordination.mode == "etc"
    numbers = _THESIS[p.target.dim if full else 2, etc or kld]
    out = []
    if full:
        d = p.target.dim
        out.append(
            _trajectories(
                signals, records, n, d, folder / "trajectories.png", numbers["trajectories"]
            )
        )
        out.append(_errors(signals, n, folder / "errors.png", numbers["errors"]))
    if n > 1 or not full:
        gammas = folder / "path_parameters.png"
        out.append(_path_parameters(signals, n, p.curve.omega_bar, gammas, numbers["gammas"]))
    if etc:
        out.append(
            _gamma_errors(signals, records, n, folder / "gamma_errors.png", numbers["gamma_err"])
        )
    if kld:
        out.append(_kld(records, n, folder / "kld.png", numbers["kld"]))
    if etc or kld:
        out.extend(_rasters(events, n, scenario.horizon, folder))
    return out
