"""Tracker kinematics of spec 06 §1.1, (6.1)-(6.4) and Remark 6.1: under-actuated vehicles.

The body velocity is [v1, 0, 0] (no sway or heave): p' = R [v1, 0, 0]^T and R' = R S(omega) in
3-D, with u = [v1, omega_1, omega_2, omega_3]; in 2-D p' = v1 [cos psi, sin psi], psi' = omega_3,
u = [v1, omega_3]. The 3-D attitude is a rotation matrix, which avoids the Euler-angle
singularity at theta = +-pi/2: the simulator integrates its nine entries with the rest of the
state, R' = R S(omega) inlined in `etcsim.dec.agent.DecTracker.derivative`, and
re-orthonormalises it (`reorthonormalise`) at every hook (spec 06 §1.1 ASSUMPTION).
The plain formulas (R(psi), p' = R [v1, 0, 0]^T, Rodrigues' step) that the inlined path is held
to live in tests/dec/reference.py.
"""

from __future__ import annotations

import numpy as np

__all__ = ["reorthonormalise"]


def reorthonormalise(rotation: np.ndarray) -> np.ndarray:
    """The rotation nearest to `rotation` in the Frobenius norm: U V^T of its SVD, det +1."""
    u, _, vt = np.linalg.svd(np.asarray(rotation, dtype=float))
    if np.linalg.det(u @ vt) < 0:
        u[:, -1] = -u[:, -1]
    return u @ vt
