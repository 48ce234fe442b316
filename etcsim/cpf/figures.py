"""Figures of cooperative path following (spec 03 §7.5, thesis Figs. 3.6-3.9)."""

from __future__ import annotations

import numpy as np

from etcsim.analysis.figures import pyplot, save_figure, saw_tooth
from etcsim.analysis.metrics import scalar_matrix

__all__ = ["draw"]


def _per_vehicle(ax, t, values, label):
    for i in range(values.shape[1]):
        ax.plot(t, values[:, i], linewidth=1, label=f"vehicle {i + 1}")
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)


def draw(scenario, topology, signals, records, folder, paths) -> list:
    """All CPF figures but the broadcast raster; `paths` is None for the coordination model."""
    p = scenario.params
    n = topology.n
    t, gamma = scalar_matrix(signals, "gamma", n)
    out = []
    if paths is not None:
        _, x = scalar_matrix(signals, "x", n)
        _, y = scalar_matrix(signals, "y", n)
        fig, ax = pyplot().subplots(figsize=(6, 6))
        span = np.linspace(gamma.min(), gamma.max(), 400)
        for i, path in enumerate(paths):
            geo = path.sample(span)
            (line,) = ax.plot(geo[1], geo[0], "-", linewidth=1)
            ax.plot(y[:, i], x[:, i], "-.", color=line.get_color(), label=f"vehicle {i + 1}")
        # North-East display, as in the thesis: y horizontal, x vertical.
        ax.set(
            xlabel="y [m]",
            ylabel="x [m]",
            title="Trajectories and paths (Fig. 3.6)",
            aspect="equal",
        )
        ax.legend(fontsize="small")
        out.append(save_figure(fig, folder / "trajectories.png"))

        fig, axes = pyplot().subplots(2, 1, figsize=(7, 5), sharex=True)
        _, u = scalar_matrix(signals, "u", n)
        _, r = scalar_matrix(signals, "r", n)
        _per_vehicle(axes[0], t, u, "u [m/s]")
        _per_vehicle(axes[1], t, r, "r [rad/s]")
        for ax, bounds in (
            (axes[0], (p.vehicles.u_min, p.vehicles.u_max)),
            (axes[1], (-p.vehicles.r_max, p.vehicles.r_max)),
        ):
            for b in bounds:
                ax.axhline(b, color="black", linestyle="--", linewidth=1)
        axes[0].set_title("Inputs and their bounds (Fig. 3.7)")
        axes[1].set_xlabel("t [s]")
        out.append(save_figure(fig, folder / "inputs.png"))

        fig, ax = pyplot().subplots(figsize=(7, 3.5))
        _, V = scalar_matrix(signals, "V", n)
        _per_vehicle(ax, t, V, "V_i")
        ax.set(xlabel="t [s]", title="Path-following Lyapunov functions (Fig. 3.8)")
        ax.legend(fontsize="small")
        out.append(save_figure(fig, folder / "lyapunov.png"))

    fig, ax = pyplot().subplots(figsize=(7, 3.5))
    _per_vehicle(ax, t, gamma, "gamma_i")
    ax.set(xlabel="t [s]", title="Path parameters (Fig. 3.9a)")
    ax.legend(fontsize="small")
    out.append(save_figure(fig, folder / "gammas.png"))

    if "gamma_err" in signals.column_names:
        fig, axes = pyplot().subplots(n, 1, figsize=(7, 1.2 * n + 0.8), sharex=True, squeeze=False)
        eta = scalar_matrix(signals, "eta", n)[1] if "eta" in signals.column_names else None
        for i, ax in enumerate(axes[:, 0]):
            curve = saw_tooth(signals, records, i + 1, "gamma_err")
            ax.plot(*curve, linewidth=0.8, label="|gamma - gammahat|")
            if eta is not None:
                ax.plot(t, eta[:, i], color="tab:orange", linewidth=1, label="eta")
            ax.set_ylabel(f"vehicle {i + 1}")
        axes[0, 0].legend(fontsize="x-small")
        axes[0, 0].set_title("Estimation errors and thresholds (Fig. 3.9c)")
        axes[-1, 0].set_xlabel("t [s]")
        out.append(save_figure(fig, folder / "estimation_errors.png"))
    return out
