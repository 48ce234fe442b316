"""Centralised references: a whole network under an ideal channel as one ODE, one event per agent.

Independent of the engine: under zero delay and no loss every receiver's estimate of agent j
equals j's replica, so the network is one hybrid system in (x, xhat). It is integrated by
solve_ivp (DOP853 at rtol 1e-12 by default) with a short ``max_step``, restarted at every event,
and each stretch between events is checked on a fine grid, so that the reference itself cannot
have missed an excursion of a trigger function above zero.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def hybrid_events(
    rhs,
    y0,
    gs,
    n_triggers,
    reset,
    t_end,
    *,
    max_step=1e-3,
    rtol=1e-12,
    atol=1e-14,
    check_step=1e-4,
    fire_tol=1e-12,
):
    """Event times of ``y' = rhs(t, y)`` with upward-crossing triggers and resets.

    Parameters
    ----------
    gs : callable
        ``gs(t, Y) -> (n_triggers,)`` or ``(n_triggers, k)`` for ``Y`` of shape ``(d,)`` or
        ``(d, k)``: every trigger function; trigger i fires when ``gs[i]`` reaches zero.
    reset : callable
        ``reset(i, y) -> y`` after agent i fired.

    Returns
    -------
    list of ndarray
        The firing instants of each trigger.
    """
    events = []
    for i in range(n_triggers):

        def event(t, y, i=i):
            return float(gs(t, y)[i])

        event.terminal, event.direction = True, 1.0
        events.append(event)
    times = [[] for _ in range(n_triggers)]
    t, y = 0.0, np.asarray(y0, dtype=float)
    while t < t_end:
        sol = solve_ivp(
            rhs,
            (t, t_end),
            y,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            max_step=max_step,
            events=events,
            dense_output=True,
        )
        hits = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        t_next = min(hits)[0] if hits else t_end
        grid = np.arange(t, t_next, check_step)[1:]
        if grid.size:
            worst = float(np.max(gs(grid, sol.sol(grid))))
            assert worst <= 0.0, f"reference missed a crossing in [{t}, {t_next}]"
        if not hits:
            break
        y = sol.sol(t_next)
        fired = {min(hits)[1]}
        while fired:
            i = fired.pop()
            times[i].append(t_next)
            y = reset(i, y)
            fired |= set(np.flatnonzero(gs(t_next, y) >= -fire_tol).tolist())
        t = t_next
    return [np.array(ts) for ts in times]


def consensus_events(A, f, G, adjacency, x0, threshold, law, t_end, **options):
    """ETC consensus (spec 02 §4) under an ideal channel: law (2.23) or (2.61), trigger (2.29).

    ``x_i' = A x_i + f(x_i) + G sum_j a_ij (s_i - xhat_j)`` with ``G = B c K``, ``s_i = x_i``
    (``etc_a``) or ``xhat_i`` (``etc_b``), ``xhat_i' = A xhat_i + f(xhat_i)``.
    """
    x0 = np.asarray(x0, dtype=float)
    N, n = x0.shape
    adj = np.asarray(adjacency, dtype=float)
    deg = adj.sum(axis=1)

    def rhs(t, y):
        x, xh = y[: N * n].reshape(N, n), y[N * n :].reshape(N, n)
        own = x if law == "etc_a" else xh
        u = (deg[:, None] * own - adj @ xh) @ G.T
        dx = x @ A.T + f(x) + u
        dxh = xh @ A.T + f(xh)
        return np.concatenate([dx.ravel(), dxh.ravel()])

    def gs(t, y):
        e = (y[: N * n] - y[N * n :]).reshape(N, n, -1)
        return np.sqrt(np.einsum("ink,ink->ik", e, e)).reshape((N, *np.shape(t))) - threshold(t)

    def reset(i, y):
        y = y.copy()
        y[N * n + i * n : N * n + (i + 1) * n] = y[i * n : (i + 1) * n]
        return y

    y0 = np.concatenate([x0.ravel(), x0.ravel()])
    return hybrid_events(rhs, y0, gs, N, reset, t_end, **options)


def coordination_events(adjacency, gamma0, v_d, k_c, mu, threshold, t_end, **options):
    """ETC coordination (3.19), (3.26), (3.33) with constant v_d under an ideal channel.

    ``gamma_i' = v_d - k_c tanh(mu sum_j a_ij (gamma_i - gammahat_j) / v_d)``,
    ``gammahat_j' = v_d``; agent i fires when ``|gamma_i - gammahat_i| = eta(t)``.
    """
    adj = np.asarray(adjacency, dtype=float)
    N = len(adj)
    deg = adj.sum(axis=1)

    def rhs(t, y):
        gamma, hat = y[:N], y[N:]
        s = (deg * gamma - adj @ hat) / v_d
        return np.concatenate([v_d - k_c * np.tanh(mu * s), np.full(N, v_d)])

    def gs(t, y):
        return np.abs(y[:N] - y[N:]) - threshold(t)

    def reset(i, y):
        y = y.copy()
        y[N + i] = y[i]
        return y

    y0 = np.concatenate([gamma0, gamma0]).astype(float)
    return hybrid_events(rhs, y0, gs, N, reset, t_end, **options)
