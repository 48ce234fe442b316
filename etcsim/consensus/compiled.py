"""The consensus right-hand side of the §2.7 sine model, compiled (behaviour rule 14).

`sine_network` is `ConsensusAgent.derivative` for f_out = gain sin(x_in) (2.2): every copy
(own state, replica, estimates) follows x' = A x + f(x), and the own state adds B u with u the
law (2.23)/(2.61) on the current estimates, ``u = C z``, or the held sample under ZOH.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from etcsim.engine.compiled import RHS_SIGNATURE

__all__ = ["pack_sine_network", "sine_network"]

# Header of the packed parameters: n, m, copies, k_out, k_in, gain, u_start.
_HEADER = 7


def pack_sine_network(A, B, C, copies: int, k_out: int, k_in: int, gain: float, u_start: int):
    """The parameters of `sine_network` in one array: the header, then A, B, C row-major.

    ``C`` (m, size) is the law u = C z; ``u_start`` the index of the held input under ZOH, or
    -1 for u = C z. Components are 0-based.
    """
    n, m = np.shape(B)
    header = [n, m, copies, k_out, k_in, gain, u_start]
    parts = [np.asarray(header, dtype=float)] + [np.ravel(M).astype(float) for M in (A, B, C)]
    return np.ascontiguousarray(np.concatenate(parts))


# NOTE: `ConsensusAgent.derivative` written out in numba for the compiled stepper, for
# performance: tools/bench/consensus.py times the six-agent run against its
# ``solver.compiled=false`` twin (scipy's RK45 on the numpy path); measured for issue 23, the
# 10 s run took 0.6-1.1 s of CPU against 2.7-3.8 s, and one call 0.6 us against 11 us.
# tests/consensus/test_fast_paths.py holds it to Algorithm 2.1 to 1e-12.
@njit(RHS_SIGNATURE, cache=True)
def sine_network(t, z, p, dz):
    """dz/dt of the agent's state, replica and estimates; `p` from `pack_sine_network`."""
    n, m, copies = int(p[0]), int(p[1]), int(p[2])
    k_out, k_in, gain, u_start = int(p[3]), int(p[4]), p[5], int(p[6])
    a, b = _HEADER, _HEADER + n * n
    c = b + n * m
    dz[:] = 0.0
    for copy in range(copies):
        o = copy * n
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += p[a + i * n + j] * z[o + j]
            dz[o + i] = s
        dz[o + k_out] += gain * math.sin(z[o + k_in])
    size = z.size
    for r in range(m):
        if u_start >= 0:
            u = z[u_start + r]
        else:
            u = 0.0
            for j in range(size):
                u += p[c + r * size + j] * z[j]
        for i in range(n):
            dz[i] += p[b + i * m + r] * u
