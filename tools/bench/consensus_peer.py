"""The peer of `tools/bench/consensus.py`: the §2.7 ETC-A run as the thesis author's scheme,
vectorised, in a process of its own that imports numpy alone.

Fixed-step RK4 (1 ms) of all six agents and their broadcast states at once: x' = A x + f(x) + B u
with u_i = c K sum_j a_ij (x_i - xhat_j) frozen over each step, xhat' = A xhat + f(xhat) (every
receiver holds the sender's replica on the ideal channel), and the trigger ||x_i - xhat_i|| >= h(t)
of (2.29) tested at every step end, where a firing agent resets its xhat_i = x_i.

    python tools/bench/consensus_peer.py PROBLEM.npz OUT.npz

PROBLEM.npz holds A, B, gain (c K), adjacency (row = receiver), x0 (N, n), the threshold
(c0, c1, c2), the sine term (out, in, gain; 0-based), horizon and step; OUT.npz gets the broadcast
instants ``t`` and agents ``agent`` (1-based).
"""

from __future__ import annotations

import sys

import numpy as np


def main(problem_path: str, out_path: str) -> None:
    p = np.load(problem_path)
    A, B, gain, adj, x0 = p["A"], p["B"], p["gain"], p["adjacency"], p["x0"]
    c0, c1, c2 = p["threshold"]
    k_out, k_in, sine_gain = int(p["sine"][0]), int(p["sine"][1]), float(p["sine"][2])
    horizon, dt = float(p["horizon"]), float(p["step"])
    n_agents = x0.shape[0]
    degree = adj.sum(axis=1)[:, None]
    coupling = B @ gain  # (n, n): x' gains B c K (x_i - xhat_j) summed over in-neighbours

    def drift(z):
        out = z @ A.T
        out[:, k_out] += sine_gain * np.sin(z[:, k_in])
        return out

    x, xhat = x0.copy(), x0.copy()
    times, agents = [], []
    steps = int(round(horizon / dt))
    for k in range(steps):
        push = (degree * x - adj @ xhat) @ coupling.T  # input frozen over the step
        z = np.concatenate([x, xhat])
        k1 = drift(z)
        k1[:n_agents] += push
        k2 = drift(z + 0.5 * dt * k1)
        k2[:n_agents] += push
        k3 = drift(z + 0.5 * dt * k2)
        k3[:n_agents] += push
        k4 = drift(z + dt * k3)
        k4[:n_agents] += push
        z = z + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        x, xhat = z[:n_agents], z[n_agents:]
        t_new = (k + 1) * dt
        fired = np.linalg.norm(x - xhat, axis=1) >= c0 + c1 * np.exp(-c2 * t_new)
        if fired.any():
            xhat[fired] = x[fired]
            idx = np.flatnonzero(fired)
            times += [t_new] * idx.size
            agents += (idx + 1).tolist()
    np.savez(out_path, t=np.array(times), agent=np.array(agents, dtype=int))


if __name__ == "__main__":
    main(*sys.argv[1:3])
