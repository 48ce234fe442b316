"""The distributed EKF of spec 06 §5-§6.1 (Algorithms 6.1-6.3) in information form.

At each epoch t_k tracker i corrects its prior with its own range (6.40), sends the corrected
pair (z-tilde, Omega-tilde) to its out-neighbours (6.41), fuses what it holds as a convex
combination (6.42) and predicts to the next epoch (6.43). Spec 06 writes Omega for the
information matrix Y = P^-1 and z for the vector y = P^-1 x (`Information`).

The functions are the steps; `DekfNode` runs them for one tracker, epoch by epoch, as a pure
state machine (no time, no channel): periodic (Algorithm 6.2: every epoch sent, the pairs stamped
k fused) or KLD-triggered (Algorithm 6.3: a pair is sent when D = KL(p || p-bar) (6.67) of the
corrected density from the replica reaches g(t_k) (6.68), and the fusion uses the replicas of the
in-neighbours (6.69), each reset by a reception (6.65) and propagated open loop (6.66)). The
behaviour that runs a node over the channel is the model's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from etcsim.estimation.gaussian import (
    Estimate,
    Information,
    from_information,
    kl_divergence,
    symmetrise,
    to_information,
)

__all__ = ["DekfNode", "DekfSettings", "fuse", "local_correction", "predict_information"]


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


@dataclass(frozen=True)
class DekfSettings:
    """The distributed EKF's constants (spec 06 §5, §6.1).

    Attributes
    ----------
    period : float
        T_s, the epoch length and range period, s.
    transition : ndarray, shape (n, n)
        F(T_s).
    noise : ndarray, shape (n, n)
        Q over one epoch, its M sub-steps summed (spec 06 §5.2).
    v : float
        V, the assumed inverse range variance, 1/m^2.
    pi_self : float
        pi^[i,i] in (0, 1]; the in-neighbours share 1 - pi_self equally. With 1 the fusion keeps
        the local corrected density alone: the neighbours' pairs (still received, counted and,
        with the KLD trigger, kept as replicas) get no weight.
    fusion_delay : float
        tau_f in [0, T_s).
    range_std : float
        Standard deviation of the range noise, m.
    depth_offset : float
        Known vertical offset h_z (Remark 6.3), m.
    mode : {"periodic", "etc"}
        Algorithm 6.2 or 6.3.
    threshold : callable, optional
        g(t) of the KLD trigger (6.68), t in s (mode etc).
    """

    period: float
    transition: np.ndarray
    noise: np.ndarray
    v: float
    pi_self: float
    fusion_delay: float
    range_std: float
    depth_offset: float
    mode: str = "periodic"
    threshold: Callable[[float], float] | None = None


class DekfNode:
    """One tracker's DEKF, epoch by epoch (Algorithms 6.1-6.3; spec 06 §6.1 order, §7 timing).

    `correct` is steps (1)-(2) at t_k, `receive` takes a neighbour's pair whenever it arrives,
    `fuse` is steps (3)-(6) at the epoch's deadline. A pair stamped with an epoch already fused is
    late: dropped by the periodic filter; with the KLD trigger it resets the sender's replica,
    propagated open loop from its stamp to the next epoch fused (issue decision). A pair older
    than one already applied from the same sender is ignored.

    Parameters
    ----------
    me : int
        The tracker's id (0-based).
    neighbours : sequence of int
        Its in-neighbours.
    prior : Estimate
        x-hat_0|-1, P_0|-1.
    settings : DekfSettings
    dim : int
        Spatial dimension d.
    """

    def __init__(self, me: int, neighbours, prior: Estimate, settings: DekfSettings, dim: int):
        self.me, self.neighbours = me, [int(j) for j in neighbours]
        self.settings, self.dim = settings, dim
        self.prior = to_information(prior)
        self.fused_epoch = -1
        self.counts = {"late": 0, "missing": 0}
        self._pending: dict[int, dict[int, Information]] = {}
        # KLD-triggered: every replica as of the next epoch to fuse, and the stamp it came from.
        self.replicas: dict[int, Information] = {}
        self._applied: dict[int, int] = {}

    def correct(self, k: int, y: float, p: np.ndarray) -> tuple[Information | None, dict]:
        """Steps (1)-(2) at epoch k: the local correction (6.40), then, with the KLD trigger,
        D = KL(p || p-bar) (6.67) against g(t_k) (6.68); the first epoch always sends (A8).

        Returns
        -------
        pair : Information or None
            The corrected pair to broadcast; None when the trigger stays quiet.
        record : dict
            The epoch, the range and, with the trigger, ``delta`` (D; NaN at the first epoch),
            ``g`` and ``sent`` (1 or 0).
        """
        s = self.settings
        prior = Information(k * s.period, self.prior.vector, self.prior.matrix)
        corrected = local_correction(prior, y, p, s.v, self.dim, s.depth_offset)
        self._pending.setdefault(k, {})[self.me] = corrected
        record = {"epoch": float(k), "range": y}
        if s.mode == "periodic":
            return corrected, record
        own = self.replicas.get(self.me)
        g = float(s.threshold(k * s.period))
        delta = (
            math.nan
            if own is None
            else kl_divergence(from_information(corrected), from_information(own))
        )
        send = own is None or delta >= g
        if send:
            self.replicas[self.me], self._applied[self.me] = corrected, k  # (6.65)
        record.update(delta=delta, g=g, sent=float(send))
        return (corrected if send else None), record

    def receive(self, src: int, k: int, pair: Information) -> bool:
        """A neighbour's pair stamped k; returns whether it came after epoch k's deadline."""
        if k > self.fused_epoch:
            self._pending.setdefault(k, {})[src] = pair
            return False
        self.counts["late"] += 1
        if self.settings.mode == "etc" and k > self._applied.get(src, -1):
            self.replicas[src] = self._propagate(pair, self.fused_epoch + 1 - k)
            self._applied[src] = k
        return True

    def fuse(self, k: int) -> tuple[Estimate, int]:
        """Steps (3)-(6) at the deadline of epoch k: the receptions' replica resets (6.65), the
        fusion (6.42) / (6.69) with the pi weights renormalised over the pairs present, the
        prediction (6.43) and the replicas' open-loop propagation (6.66).

        Returns
        -------
        Estimate
            x-hat_k|k, P_k|k.
        int
            The number of neighbours' pairs fused.
        """
        s = self.settings
        pairs = self._pending.pop(k, {})
        own = pairs.pop(self.me)
        if s.mode == "etc":
            for j, pair in pairs.items():
                self.replicas[j], self._applied[j] = pair, k
            pairs = {j: r for j, r in self.replicas.items() if j != self.me}
        others = [pairs[j] for j in self.neighbours if j in pairs]
        self.counts["missing"] += len(self.neighbours) - len(others)
        if s.pi_self >= 1.0:
            # pi^[i,i] = 1 leaves the neighbours no weight: the local density alone (documented
            # at `DekfSettings.pi_self`); (6.42) needs positive weights.
            others = []
        share = (1.0 - s.pi_self) / max(len(self.neighbours), 1)
        weights = np.array([s.pi_self] + [share] * len(others))
        fused = fuse([own, *others], weights / weights.sum())
        self.prior = predict_information(fused, s.transition, s.noise, s.period)
        self.replicas = {j: self._propagate(r, 1) for j, r in self.replicas.items()}
        self.fused_epoch = k
        return from_information(fused), len(others)

    def _propagate(self, pair: Information, epochs: int) -> Information:
        """(6.66): x-bar <- F x-bar, P-bar <- F P-bar F^T + Q, `epochs` times."""
        s = self.settings
        for _ in range(epochs):
            pair = predict_information(pair, s.transition, s.noise, s.period)
        return pair
