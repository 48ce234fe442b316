"""Figures of the ``slap`` model (spec 05 §6, thesis Figs. 5.10-5.13).

One tracker (Sim 1) numbers them after Fig. 5.10 (model ``A``) or 5.11 (model ``B``); two or
more trackers (Sim 2) after Fig. 5.12 (``A``) or 5.13 (``B``). The model writes

* ``trajectories.png``: Fig. 5.10a / 5.11a / 5.12a / 5.13a. The trackers' paths p, the targets'
  true paths q and the fusion centre's estimates q-hat, with the 1-sigma position ellipse of each
  estimate every 10 s from t = 0 to the horizon (spec 05 A12); the prior's, at t = 0, is drawn
  in brick red. A 2-D equal-aspect plane: the depth of the 3-D view of Sim 2 is constant per
  vehicle and is left out.
* ``errors.png``: Fig. 5.10b / 5.11b / 5.12b / 5.13b. PosErr (5.60) against time and, for model
  ``B``, VelErr on a second panel. The value at t = 0 is the prior's.
* ``beta.png`` (only with two trackers): Fig. 5.12c / 5.13c. The unsigned angle beta^[1,2;a]
  between the trackers seen from each target, in degrees, with 90 deg dashed (Prop. 5.4).
* ``distances.png``: Fig. 5.10c / 5.11c / 5.12d / 5.13d. Every distance d^[i,a] (5.12) against
  time, with r* dashed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from etcsim.analysis.figures import plt, save_figure
from etcsim.analysis.metrics import scalar_matrix, signal_matrix
from etcsim.estimation.covariances import covariance_matrix

__all__ = ["draw"]

_THESIS = {
    (False, "A"): "5.10",
    (False, "B"): "5.11",
    (True, "A"): "5.12",
    (True, "B"): "5.13",
}
"""Thesis figure number by (several trackers, target model)."""

_PANELS = {
    False: {"trajectories": "a", "errors": "b", "distances": "c"},
    True: {"trajectories": "a", "errors": "b", "beta": "c", "distances": "d"},
}
"""Panel letters by several trackers."""

_COLOURS = tuple(f"C{j}" for j in range(10) if j != 3)
"""Line colours, trackers first, then targets; C3 (red) is left to the prior's ellipse."""

_ELLIPSE_EVERY = 10.0
"""Seconds between the uncertainty ellipses of Fig. 5.10a (spec 05 A12)."""

_BRICK_RED = "#cb4154"
"""The first ellipse's colour (spec 05 §6.2)."""


def _centre_steps(records: pa.Table, n: int) -> dict[str, np.ndarray]:
    """The fusion centre's records (agent n + 1) by column, as float arrays, one row per step."""
    rows = records.filter(records.column("agent").to_numpy() == n + 1)
    return {
        name: rows.column(name).to_numpy(zero_copy_only=False).astype(float)
        for name in rows.column_names
        if name != "hook"
    }


def _estimates(params, steps: dict[str, np.ndarray]) -> list[tuple[np.ndarray, ...]]:
    """Per target, (t, q-hat, P) of shapes (k,), (k, 2) and (k, 2, 2): the prior at t = 0,
    then every step whose estimate the centre recorded (a skipped step leaves NaN)."""
    t_steps = steps["step"] * params.period
    out = []
    for a, target in enumerate(params.targets, start=1):
        mean = np.stack([steps[f"x_hat_{a}_{j}"] for j in (1, 2)], axis=1)
        cov = np.stack([steps[f"P_{a}_{j}"] for j in (1, 2, 3, 4)], axis=1).reshape(-1, 2, 2)
        have = np.isfinite(mean).all(axis=1) & np.isfinite(cov).all(axis=(1, 2))
        have &= t_steps > 0.0
        prior_cov = covariance_matrix(target.prior_cov)[:2, :2]
        out.append(
            (
                np.concatenate([[0.0], t_steps[have]]),
                np.concatenate([np.array(target.prior[:2])[None], mean[have]]),
                np.concatenate([prior_cov[None], cov[have]]),
            )
        )
    return out


def _ellipse(centre: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """The 1-sigma ellipse {x : (x - c)^T P^-1 (x - c) = 1}, c shape (2,), P shape (2, 2).

    x = c + A u with A A^T = P and u on the unit circle; points of shape (2, 100).
    """
    w, vectors = np.linalg.eigh(cov)
    angle = np.linspace(0.0, 2 * np.pi, 100)
    unit = np.stack([np.cos(angle), np.sin(angle)])
    return centre[:, None] + (vectors * np.sqrt(np.clip(w, 0.0, None))) @ unit


def _ellipse_rows(t: np.ndarray, horizon: float) -> np.ndarray:
    """Indices of the estimates at t = 0, 10, 20, ... <= horizon s."""
    m = t / _ELLIPSE_EVERY
    return np.flatnonzero(np.isclose(m, np.round(m), rtol=0.0, atol=1e-6) & (t <= horizon + 1e-9))


def _trajectories(params, signals, estimates, horizon: float, path: Path, title: str) -> Path:
    """Fig. 5.10a: p per tracker, q and q-hat per target, and q-hat's 1-sigma ellipses."""
    n = len(params.trackers)
    t, x = scalar_matrix(signals, "x", n)
    _, y = scalar_matrix(signals, "y", n)
    fig, ax = plt.subplots(figsize=(7, 6.5))
    for i in range(n):
        colour = _COLOURS[i % len(_COLOURS)]
        ax.plot(x[:, i], y[:, i], color=colour, linewidth=1.2, label=f"tracker p [{i + 1}]")
        ax.plot(x[0, i], y[0, i], "o", color=colour)
    truth = [target.position(t) for target in params.target_paths()]
    for a, (q, (t_hat, q_hat, cov)) in enumerate(zip(truth, estimates, strict=True)):
        colour = _COLOURS[(n + a) % len(_COLOURS)]
        ax.plot(*q.T, color=colour, linewidth=1.5, label=f"target q [{a + 1}]")
        ax.plot(*q[0], "o", color=colour)
        ax.plot(*q_hat.T, "--", color=colour, linewidth=0.9, label=f"estimate q_hat [{a + 1}]")
        for j, k in enumerate(_ellipse_rows(t_hat, horizon)):
            prior = t_hat[k] == 0.0
            label = None
            if a == 0 and j < 2:
                label = (
                    "1-sigma, t = 0 (prior)" if prior else f"1-sigma, every {_ELLIPSE_EVERY:g} s"
                )
            ax.plot(
                *_ellipse(q_hat[k], cov[k]),
                color=_BRICK_RED if prior else colour,
                linewidth=1.1 if prior else 0.7,
                label=label,
            )
    ax.set(xlabel="x [m]", ylabel="y [m]", title=title)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small", ncol=2)
    return save_figure(fig, path)


def _initial_errors(params) -> tuple[float, float]:
    """PosErr and VelErr (5.60) of the prior at t = 0 (VelErr NaN for model A)."""
    paths = params.target_paths()
    pos = sum(
        float(np.linalg.norm(np.array(tg.prior[:2]) - path.position(0.0)))
        for tg, path in zip(params.targets, paths, strict=True)
    )
    if params.target_model != "B":
        return pos, float("nan")
    vel = sum(
        float(np.linalg.norm(np.array(tg.prior[2:4]) - path.velocity(0.0)))
        for tg, path in zip(params.targets, paths, strict=True)
    )
    return pos, vel


def _errors(params, steps, path: Path, title: str) -> Path:
    """Fig. 5.10b: PosErr against time, and VelErr for model B on a second panel."""
    panels = [("pos_err", "PosErr [m]")]
    if params.target_model == "B":
        panels.append(("vel_err", "VelErr [m/s]"))
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(7, 2.4 * len(panels) + 0.8), sharex=True, squeeze=False
    )
    t = steps["step"] * params.period
    initial = _initial_errors(params)[: len(panels)]
    for ax, (name, ylabel), first in zip(axes[:, 0], panels, initial, strict=True):
        value = steps[name]
        keep = np.isfinite(value) & (t > 0.0)
        ax.plot(
            np.concatenate([[0.0], t[keep]]),
            np.concatenate([[first], value[keep]]),
            linewidth=1.0,
            marker=".",
            markersize=3,
        )
        ax.set_ylabel(ylabel)
        ax.set_ylim(bottom=0.0)
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("t [s]")
    return save_figure(fig, path)


def _distances(params, signals, path: Path, title: str) -> Path:
    """Fig. 5.10c / 5.12d: d^[i,a](t) for every tracker i and target a, with r* dashed."""
    n = len(params.trackers)
    t, d = signal_matrix(signals, "distance", n)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for i in range(n):
        for a in range(d.shape[2]):
            ax.plot(t, d[:, i, a], linewidth=1.0, label=f"d [{i + 1},{a + 1}]")
    ax.axhline(params.r_star, color="black", linestyle="--", linewidth=1.0, label="r*")
    ax.set(xlabel="t [s]", ylabel="distance [m]", title=title)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", ncol=2)
    return save_figure(fig, path)


def _beta(params, signals, path: Path, title: str) -> Path:
    """Fig. 5.12c: beta^[1,2;a] = arccos(cos(bearing^[1,a] - bearing^[2,a])) per target, deg."""
    t, bearing = signal_matrix(signals, "bearing", 2)
    beta = np.degrees(np.arccos(np.clip(np.cos(bearing[:, 0, :] - bearing[:, 1, :]), -1.0, 1.0)))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for a in range(beta.shape[1]):
        ax.plot(t, beta[:, a], linewidth=1.0, label=f"beta [1,2;{a + 1}]")
    ax.axhline(90.0, color="black", linestyle="--", linewidth=1.0, label="90 deg")
    ax.set(xlabel="t [s]", ylabel="beta [deg]", title=title, ylim=(0.0, 180.0))
    ax.set_yticks([0.0, 45.0, 90.0, 135.0, 180.0])
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return save_figure(fig, path)


def draw(scenario, topology, signals: pa.Table, records: pa.Table, folder: Path) -> list[Path]:
    """The figures of the module docstring, written into `folder`.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario; its ``params`` are the section ``slap:``.
    topology : Topology
        The star graph: the trackers 1..p and the fusion centre p + 1.
    signals : pyarrow.Table
        The signals on a common grid (the trackers' rows; the centre has none).
    records : pyarrow.Table
        The behaviours' records; the centre's carry the estimates and PosErr, VelErr per step.
    folder : Path
        An existing folder.

    Returns
    -------
    list of Path
        The files written, in the order of the module docstring.
    """
    params = scenario.params
    n = len(params.trackers)
    several = n > 1
    number = _THESIS[several, params.target_model]
    panel = _PANELS[several]
    signals = signals.filter(signals.column("agent").to_numpy() <= n)
    steps = _centre_steps(records, n)
    estimates = _estimates(params, steps)
    out = [
        _trajectories(
            params,
            signals,
            estimates,
            scenario.horizon,
            folder / "trajectories.png",
            f"Trajectories and 1-sigma ellipses (Fig. {number}{panel['trajectories']})",
        ),
        _errors(
            params,
            steps,
            folder / "errors.png",
            f"Estimation errors (Fig. {number}{panel['errors']})",
        ),
    ]
    if n == 2:
        out.append(
            _beta(
                params,
                signals,
                folder / "beta.png",
                f"Angles between the trackers at each target (Fig. {number}{panel['beta']})",
            )
        )
    out.append(
        _distances(
            params,
            signals,
            folder / "distances.png",
            f"Tracker-target distances (Fig. {number}{panel['distances']})",
        )
    )
    return out
