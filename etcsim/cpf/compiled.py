"""The coordination agent's right-hand side for a constant desired speed, compiled (behaviour
rule 14).

`coordination` is `CoordinationAgent.derivative` when v_d = c: gamma' = c + v_c with the
correction (3.26), v_c = -k_c tanh(mu sum_j a_ij (z(gamma) - z(gammahat_ij))) and z = gamma / c
(3.21), while the replica and every estimate advance at c.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from etcsim.engine.compiled import RHS_SIGNATURE

__all__ = ["coordination", "pack_coordination"]


def pack_coordination(speed: float, k_c: float, mu: float, weights) -> np.ndarray:
    """The parameters of `coordination`: c, k_c, mu, then a_ij per estimate slot in order."""
    return np.ascontiguousarray(np.concatenate([[speed, k_c, mu], np.asarray(weights, float)]))


# NOTE: `CoordinationAgent.derivative` written out in numba for the compiled stepper, for
# performance: tools/bench/compare.py's ``coordination`` workload times this run
# (cpf_delay_coordination, 300 s); measured for issue 23, it took 1.2-1.7 s of CPU against
# 2.6-3.0 s with ``solver.compiled=false``. tests/cpf/test_fast_paths.py holds it to (3.19) with
# (3.26) to 1e-12.
@njit(RHS_SIGNATURE, cache=True)
def coordination(t, z, p, dz):
    """dz/dt of z = (gamma, replica, estimates...); `p` from `pack_coordination`."""
    c, k_c, mu = p[0], p[1], p[2]
    s = 0.0
    for k in range(z.size - 2):
        s += p[3 + k] * (z[0] / c - z[2 + k] / c)
    dz[0] = c - k_c * math.tanh(mu * s)
    for i in range(1, z.size):
        dz[i] = c
