"""One vehicle of the full CPF loop without its communication (spec 03 §1, §4, §5).

The core state is [x, y, w_x, w_y, psi, gamma, u, r, v_gamma, v_c]. Under held (ZOH) inputs the
unicycle (3.2) is linear in w = u (cos psi, sin psi): x' = w_x, y' = w_y, w' = r S w, psi' = r,
gamma' = v_gamma. At each tick the core runs Algorithm 3.1, steps 4-7: the correction speed
(3.26), the speed (3.39), the path error (3.4) and the MPC input, with the auxiliary law (3.45)
standing in when IPOPT fails.
"""

from __future__ import annotations

import math

import numpy as np

from etcsim.cpf.coordination import correction_speed
from etcsim.cpf.model import lyapunov, lyapunov_law, path_error

__all__ = ["CORE", "VehicleCore", "core_index"]

CORE = ("x", "y", "wx", "wy", "psi", "gamma", "u", "r", "v_gamma", "v_c")
_C = {name: k for k, name in enumerate(CORE)}


class VehicleCore:
    """One vehicle's kinematics, path, MPC and tick computation (no communication).

    Parameters
    ----------
    index : int
        0-based vehicle id.
    path : Path
    mpc : PathFollowerMpc
        Built solver of this vehicle.
    limits : dict
        ``u_min, u_max, r_max``.
    gains : tuple of float
        (k1, k2, k3) of the auxiliary law.
    coordination : dict
        ``speed`` (the `DesiredSpeed`), ``k_c`` and ``mu`` of (3.26).
    """

    def __init__(self, index, path, mpc, limits, gains, coordination) -> None:
        self.index, self.path, self.mpc = index, path, mpc
        self.limits, self.gains, self.coord = limits, gains, coordination
        self.ticks: list[tuple] = []

    def initial(self, x, y, psi, gamma) -> np.ndarray:
        """Core state before the first tick."""
        zc = np.zeros(len(CORE))
        zc[[_C["x"], _C["y"], _C["psi"], _C["gamma"]]] = x, y, psi, gamma
        return zc

    def lti_block(self, zc) -> tuple[np.ndarray, np.ndarray]:
        """(M, b) of the core's segment dynamics under its held inputs."""
        r, v_gamma = zc[_C["r"]], zc[_C["v_gamma"]]
        M = np.zeros((len(CORE), len(CORE)))
        M[_C["x"], _C["wx"]] = M[_C["y"], _C["wy"]] = 1.0
        M[_C["wx"], _C["wy"]], M[_C["wy"], _C["wx"]] = -r, r
        b = np.zeros(len(CORE))
        b[_C["psi"]], b[_C["gamma"]] = r, v_gamma
        return M, b

    def error(self, zc) -> tuple[float, float, float]:
        """Path-following error (3.4) of the current pose."""
        xd, yd, _, _, psi_p = self.path.at(zc[_C["gamma"]])
        return path_error(zc[_C["x"]], zc[_C["y"]], zc[_C["psi"]], xd, yd, psi_p)

    def tick(self, t, zc, estimates, weights) -> np.ndarray:
        """Steps 4-7 of Algorithm 3.1: v_c, u, MPC input; returns the core with new held inputs."""
        c = self.coord
        zc = zc.copy()
        gamma = zc[_C["gamma"]]
        speed = c["speed"]
        v_c = float(correction_speed(gamma, estimates, weights, speed, c["k_c"], c["mu"]))
        _, _, g, kappa, _ = self.path.at(gamma)
        u = g * (float(speed(gamma)) + v_c)
        ex, ey, epsi = self.error(zc)
        k1, k2, k3 = self.gains
        fallback = lyapunov_law(ex, ey, epsi, g, kappa, u, k1, k2, k3)
        z_est = np.atleast_1d(speed.z(np.asarray(estimates, dtype=float)))
        sol = self.mpc.solve(np.array([ex, ey, epsi, gamma]), v_c, z_est, fallback)
        psi = zc[_C["psi"]]
        zc[_C["u"]], zc[_C["r"]], zc[_C["v_gamma"]], zc[_C["v_c"]] = u, sol.r, sol.v_gamma, v_c
        zc[_C["wx"]], zc[_C["wy"]] = u * math.cos(psi), u * math.sin(psi)
        self.ticks.append(
            (t, lyapunov(ex, ey, epsi, k3), sol.solve_ms, sol.success, sol.contractive_residual)
        )
        return zc

    def columns(self, t, Zc) -> dict[str, np.ndarray]:
        """Signals of the core on the output grid (Zc of shape (10, k))."""
        geo = self.path.sample(Zc[_C["gamma"]])
        dx, dy = Zc[_C["x"]] - geo[0], Zc[_C["y"]] - geo[1]
        c, s = np.cos(geo[4]), np.sin(geo[4])
        ex, ey = c * dx + s * dy, -s * dx + c * dy
        epsi = np.angle(np.exp(1j * (Zc[_C["psi"]] - geo[4])))
        names = ("x", "y", "psi", "gamma", "u", "r", "v_gamma", "v_c")
        out = {name: Zc[_C[name]] for name in names}
        out.update(ex=ex, ey=ey, epsi=epsi, V=lyapunov(ex, ey, epsi, self.gains[2]))
        return out

    def report(self) -> dict:
        """Per-tick log: (t, V, solve ms, success, contractive residual)."""
        return {"ticks": self.ticks}


def core_index(name: str) -> int:
    """Position of a named entry in the core state."""
    return _C[name]
