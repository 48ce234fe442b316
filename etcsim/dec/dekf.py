"""The distributed EKF of spec 06 §5 (Algorithms 6.1, 6.2) in information form, as pure steps.

At each epoch t_k tracker i corrects its prior with its own range (6.40), sends the corrected
pair (z-tilde, Omega-tilde) to its out-neighbours (6.41), fuses what it holds as a convex
combination (6.42) and predicts to the next epoch (6.43). Spec 06 writes Omega for the
information matrix Y = P^-1 and z for the vector y = P^-1 x (`Information`). These functions
are the steps; the behaviour that runs them over the channel is the model's.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from etcsim.estimation.gaussian import Information, symmetrise

__all__ = ["fuse", "local_correction", "predict_information"]


def local_correction(
    prior: Information, y: float, p: np.ndarray, v: float, dim: int, depth_offset: float = 0.0
) -> Information:
    """Spec 06 (6.40): the EKF update of a range in information form.

    h-hat = ||q-hat - p|| (with the known depth offset h_z), C = [(q-hat - p)^T / h-hat, 0],
    y-tilde = y - h-hat + C x-hat, z-tilde = z + C^T V y-tilde, Omega-tilde = Omega + C^T V C.

    Parameters
    ----------
    prior : Information
        (z_k|k-1, Omega_k|k-1) of the target state x = (q, v).
    y : float
        The measured range, m.
    p : array_like, shape (dim,)
        The tracker's position at t_k.
    v : float
        V, the assumed inverse variance of the range noise, 1/m^2.
    dim : int
        Spatial dimension d; the state has 2 d entries.
    depth_offset : float
        Known vertical offset h_z (spec 06 Remark 6.3).

    Returns
    -------
    Information
        (z-tilde_k, Omega-tilde_k) at the prior's time.
    """
    mean = np.linalg.solve(prior.matrix, prior.vector)
    diff = mean[:dim] - np.asarray(p, dtype=float)
    h = float(np.sqrt(diff @ diff + depth_offset**2))
    c = np.zeros(prior.vector.size)
    c[:dim] = diff / h
    y_tilde = y - h + c @ mean
    return Information(
        prior.t, prior.vector + c * v * y_tilde, symmetrise(prior.matrix + v * np.outer(c, c))
    )


def fuse(pairs: Sequence[Information], weights: Sequence[float]) -> Information:
    """Spec 06 (6.42): z = sum_j pi_j z_j, Omega = sum_j pi_j Omega_j, with sum_j pi_j = 1.

    Raises
    ------
    ValueError
        If the weights are not positive, do not sum to 1, or the pairs' times differ.
    """
    w = np.asarray(weights, dtype=float)
    if len(pairs) != w.size or not np.all(w > 0) or abs(w.sum() - 1.0) > 1e-12:
        raise ValueError(f"fusion weights must be positive and sum to 1, found {w.tolist()}")
    times = {round(pair.t, 9) for pair in pairs}
    if len(times) != 1:
        raise ValueError(f"fusion of pairs at different epochs: {sorted(times)}")
    vector = sum(wj * pair.vector for wj, pair in zip(w, pairs, strict=True))
    matrix = sum(wj * pair.matrix for wj, pair in zip(w, pairs, strict=True))
    return Information(pairs[0].t, vector, symmetrise(matrix))


def predict_information(
    fused: Information, transition: np.ndarray, noise: np.ndarray, dt: float
) -> Information:
    """Spec 06 (6.43): Omega+ = W - W F (Omega + F^T W F)^-1 F^T W, x+ = F x, z+ = Omega+ x+.

    W = Q^-1; by the matrix inversion lemma this is P+ = F P F^T + Q (U4).

    Parameters
    ----------
    fused : Information
        (z_k|k, Omega_k|k).
    transition : ndarray, shape (n, n)
        F over the epoch.
    noise : ndarray, shape (n, n)
        Q over the epoch (with M sub-steps, `etcsim.estimation.motion.substep_noise`).
    dt : float
        The epoch length, s: the prediction's time is ``fused.t + dt``.
    """
    f = np.asarray(transition, dtype=float)
    w = np.linalg.inv(np.asarray(noise, dtype=float))
    mean = f @ np.linalg.solve(fused.matrix, fused.vector)
    wf = w @ f
    matrix = symmetrise(w - wf @ np.linalg.solve(fused.matrix + f.T @ wf, wf.T))
    return Information(fused.t + dt, matrix @ mean, matrix)
