"""Paths p_d(gamma) and their geometry (spec 03 §1.2), symbolic in CasADi, numeric on demand.

Every path is built as a CasADi expression of gamma; the speed gain g = ||p_d'||, the signed
curvature kappa = (x' y'' - x'' y') / ||p_d'||^3 and the tangent direction psi_P = atan2(y', x')
come from `casadi.jacobian`, so the MPC model and the numeric checks use the same geometry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import casadi as ca
import numpy as np

from etcsim.config import Tag, config, param
from etcsim.expressions import compile_expression, probe_expression

__all__ = [
    "CirclePaths",
    "LinePaths",
    "ParametricPaths",
    "Path",
    "PathsSpec",
    "build_paths",
    "probe_paths",
]


@config
class LinePaths:
    """Parallel lines p_d,i = [a (gamma - s c_i), d_i] (Table 3.2, Mission A); s = c_sign."""

    type: Literal["line"] = param("line", doc="paths: parallel straight lines")
    a: float = param(50.0, doc="metres per unit of gamma", gt=0.0)
    c: tuple[float, ...] = param(doc="along-track offsets c_i, one per vehicle")
    c_sign: Literal[1, -1] = param(1, doc="sign of the offsets (-1: the author's code)")
    d: tuple[float, ...] = param(doc="cross-track positions d_i in m, one per vehicle")


@config
class CirclePaths:
    """Concentric circles p_d,i = [a_i cos gamma, a_i sin gamma] (Table 3.2, Mission B)."""

    type: Literal["circle"] = param("circle", doc="paths: concentric circles")
    a: tuple[float, ...] = param(doc="radius a_i in m, one per vehicle")


@config
class ParametricPaths:
    """Closed-form curves: per vehicle, x_d and y_d as expressions in ``gamma``."""

    type: Literal["parametric"] = param("parametric", doc="paths: closed-form curves")
    x: tuple[str, ...] = param(doc="x_d(gamma) per vehicle, e.g. '40*cos(gamma)'")
    y: tuple[str, ...] = param(doc="y_d(gamma) per vehicle")

    def check(self) -> list[tuple[str, str]]:
        """One y per x, and expressions that compile."""
        if len(self.x) != len(self.y):
            return [("y", f"expected {len(self.x)} expressions, found {len(self.y)}")]
        for key, texts in (("x", self.x), ("y", self.y)):
            for k, text in enumerate(texts):
                try:
                    compile_expression(text, ["gamma"])
                except ValueError as exc:
                    return [(f"{key}.{k}", str(exc))]
        return []


PathsSpec = Annotated[LinePaths | CirclePaths | ParametricPaths, Tag("type")]


@dataclass(frozen=True)
class Path:
    """One vehicle's path with its geometry as a CasADi function of gamma.

    ``geometry(gamma) -> (x_d, y_d, g, kappa, psi_P)``, symbolic or numeric.
    """

    geometry: ca.Function

    @classmethod
    def from_expressions(cls, gamma: ca.SX, xd: ca.SX, yd: ca.SX) -> Path:
        """Differentiate p_d(gamma) = (xd, yd) symbolically."""
        dx, dy = ca.jacobian(xd, gamma), ca.jacobian(yd, gamma)
        ddx, ddy = ca.jacobian(dx, gamma), ca.jacobian(dy, gamma)
        g = ca.sqrt(dx**2 + dy**2)
        kappa = (dx * ddy - ddx * dy) / g**3
        psi = ca.atan2(dy, dx)
        return cls(ca.Function("path", [gamma], [xd, yd, g, kappa, psi]))

    def at(self, gamma: float) -> tuple[float, float, float, float, float]:
        """(x_d, y_d, g, kappa, psi_P) at a numeric gamma."""
        return tuple(float(v) for v in self.geometry(gamma))

    def sample(self, gammas: np.ndarray) -> np.ndarray:
        """Geometry on an array of gammas: shape (5, k) rows x_d, y_d, g, kappa, psi_P."""
        mapped = self.geometry.map(len(gammas))
        return np.vstack([np.asarray(v).ravel() for v in mapped(gammas[None, :])])


def build_paths(spec) -> list[Path]:
    """One `Path` per vehicle from a paths specification."""
    gamma = ca.SX.sym("gamma")
    if isinstance(spec, LinePaths):
        return [
            Path.from_expressions(gamma, spec.a * (gamma - spec.c_sign * c), d + 0 * gamma)
            for c, d in zip(spec.c, spec.d, strict=True)
        ]
    if isinstance(spec, CirclePaths):
        return [Path.from_expressions(gamma, a * ca.cos(gamma), a * ca.sin(gamma)) for a in spec.a]
    out = []
    for tx, ty in zip(spec.x, spec.y, strict=True):
        fx = compile_expression(tx, ["gamma"], backend="casadi")
        fy = compile_expression(ty, ["gamma"], backend="casadi")
        out.append(Path.from_expressions(gamma, fx(gamma) + 0 * gamma, fy(gamma) + 0 * gamma))
    return out


def path_count(spec) -> int:
    """Number of vehicles the paths specification describes."""
    if isinstance(spec, LinePaths):
        return len(spec.c)
    if isinstance(spec, CirclePaths):
        return len(spec.a)
    return len(spec.x)


def probe_paths(spec, gammas: np.ndarray) -> list[tuple[str, str]]:
    """Every path is regular on `gammas`: finite p_d, ||p_d'|| > 0 and a finite curvature.

    Keys are relative to ``cpf.paths``: an expression of a parametric path that is not finite
    is named (``x.0``); a path with a degenerate geometry is named by its vehicle.
    """
    if isinstance(spec, ParametricPaths):
        for key, texts in (("x", spec.x), ("y", spec.y)):
            for k, text in enumerate(texts):
                try:
                    probe_expression(text, ["gamma"], {"gamma": gammas})
                except ValueError as exc:
                    return [(f"{key}.{k}", str(exc))]
    for i, path in enumerate(build_paths(spec)):
        with np.errstate(all="ignore"):
            _, _, g, kappa, _ = geometry = path.sample(gammas)
        bad = ~(np.isfinite(geometry).all(axis=0) & (g > 0))
        if bad.any():
            k = int(np.argmax(bad))
            return [
                (
                    "",
                    f"expected a regular path of vehicle {i + 1} (finite, ||p_d'|| > 0), found "
                    f"||p_d'|| = {g[k]:.3g}, curvature {kappa[k]:.3g} at gamma={gammas[k]:.6g}",
                )
            ]
    return []
