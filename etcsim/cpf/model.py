"""Path-following error, its dynamics and the auxiliary Lyapunov law (spec 03 §1.3, §4.1, §4.4).

Pure functions on floats or CasADi symbols alike (style C7): the MPC transcribes them
symbolically and the simulation evaluates them numerically.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

__all__ = [
    "error_dynamics",
    "lyapunov",
    "lyapunov_law",
    "lyapunov_rate",
    "lyapunov_rate_under_law",
    "path_error",
    "sinc",
    "unicycle_step",
    "wrap_angle",
]


def wrap_angle(a: float) -> float:
    """Angle in (-pi, pi] (spec 03 §1.3: e_psi is wrapped)."""
    w = math.remainder(a, 2 * math.pi)
    return math.pi if w == -math.pi else w


def path_error(x, y, psi, xd, yd, psi_p) -> tuple[float, float, float]:
    """(3.4): e_P = R_P^I(psi_P) (p - p_d), e_psi = wrap(psi - psi_P)."""
    dx, dy = x - xd, y - yd
    c, s = math.cos(psi_p), math.sin(psi_p)
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(psi - psi_p)


def sinc(e):
    """sin(e) / e with sinc(0) = 1; smooth in CasADi (spec 03 §4.5)."""
    if _symbolic(e):
        small = ca.fabs(e) < 1e-4
        return ca.if_else(small, 1 - e**2 / 6, ca.sin(e) / ca.if_else(small, 1, e))
    return 1.0 - e * e / 6.0 if abs(e) < 1e-4 else math.sin(e) / e


def _symbolic(v) -> bool:
    return isinstance(v, ca.SX | ca.MX)


def _cos(v):
    return ca.cos(v) if _symbolic(v) else np.cos(v)


def _sin(v):
    return ca.sin(v) if _symbolic(v) else np.sin(v)


def _tanh(v):
    return ca.tanh(v) if _symbolic(v) else np.tanh(v)


def _log1p(v):
    return ca.log(1 + v) if _symbolic(v) else np.log1p(v)


def error_dynamics(ex, ey, epsi, v_gamma, r, g, kappa, u):
    """(3.14): d/dt (e_x, e_y, e_psi) for speed u, path rate v_gamma and turn rate r.

    With u = g (v_d + v_c) this is the MPC model (3.40).
    """
    return (
        -g * v_gamma * (1 - kappa * ey) + u * _cos(epsi),
        -kappa * g * v_gamma * ex + u * _sin(epsi),
        r - kappa * g * v_gamma,
    )


def lyapunov(ex, ey, epsi, k3):
    """(3.47): V = k3 / 2 ln(1 + e_x^2 + e_y^2) + e_psi^2 / 2."""
    return 0.5 * k3 * _log1p(ex**2 + ey**2) + 0.5 * epsi**2


def lyapunov_law(ex, ey, epsi, g, kappa, u, k1, k2, k3):
    """(3.45): the auxiliary law u_n = (v_gamma, r) of Lemma 3.3."""
    v_gamma = (u * _cos(epsi) + k1 * _tanh(ex)) / g
    rho = 1 + ex**2 + ey**2
    r = -k3 * ey * u * sinc(epsi) / rho - k2 * _tanh(epsi) + kappa * g * v_gamma
    return v_gamma, r


def lyapunov_rate(ex, ey, epsi, v_gamma, r, g, kappa, u, k3):
    """dV/dx f(x, (v_gamma, r)) in closed form (spec 03 §4.4; the kappa e_x e_y terms cancel)."""
    rho = 1 + ex**2 + ey**2
    return (k3 / rho) * (-g * ex * v_gamma + u * (ex * _cos(epsi) + ey * _sin(epsi))) + epsi * (
        r - kappa * g * v_gamma
    )


def lyapunov_rate_under_law(ex, ey, epsi, k1, k2, k3):
    """(3.68): dV/dt under u_n = -k1 k3 e_x tanh(e_x) / rho - k2 e_psi tanh(e_psi)."""
    rho = 1 + ex**2 + ey**2
    return -k1 * k3 * ex * _tanh(ex) / rho - k2 * epsi * _tanh(epsi)


def unicycle_step(x, y, psi, u, r, h) -> tuple[float, float, float]:
    """Closed-form ZOH step of the unicycle (3.2) over h seconds (spec 03 §1.1)."""
    if abs(r) > 1e-9:
        return (
            x + u / r * (math.sin(psi + r * h) - math.sin(psi)),
            y - u / r * (math.cos(psi + r * h) - math.cos(psi)),
            psi + r * h,
        )
    return x + u * h * math.cos(psi), y + u * h * math.sin(psi), psi
