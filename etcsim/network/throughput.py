r"""Closed forms of random-access throughput (spec 07 §9.2), against which the medium is checked.

G is the channel traffic (transmissions per airtime T), S the successful receptions at the sink
per T. With N senders of Poisson rate :math:`\lambda`, :math:`g = \lambda T`, and one-message
queues (a newer arrival supersedes a waiting one), the finite-N results are exact:

* pure ALOHA (Abramson 1970): :math:`G_N = N g / (g + e^{-g})`,
  :math:`S_N = G_N \big(e^{-2g} / (g + e^{-g})\big)^{N-1} \to G e^{-2G}`;
* slotted ALOHA (Roberts 1975), slot = T: :math:`q = 1 - e^{-g}`, :math:`G_N = N q`,
  :math:`S_N = N q (1 - q)^{N-1} \to G e^{-G}`;
* non-persistent, unslotted CSMA (Kleinrock & Tobagi 1975), :math:`a = \tau / T`:
  :math:`S = G e^{-aG} / \big(G (1 + 2a) + e^{-aG}\big)`.
"""

from __future__ import annotations

import math

__all__ = [
    "aloha_pure",
    "aloha_pure_finite",
    "aloha_slotted",
    "aloha_slotted_finite",
    "csma_nonpersistent",
]


def aloha_pure(G: float) -> float:
    """Abramson's pure ALOHA throughput :math:`G e^{-2G}` (infinite population)."""
    return G * math.exp(-2.0 * G)


def aloha_slotted(G: float) -> float:
    """Roberts's slotted ALOHA throughput :math:`G e^{-G}` (infinite population)."""
    return G * math.exp(-G)


def aloha_pure_finite(N: int, lam: float, T: float) -> tuple[float, float]:
    """``(G_N, S_N)`` of pure ALOHA with `N` Poisson senders of rate `lam` (1/s) and airtime
    `T` (s), one-message queues (spec 07 §9.2, exact)."""
    g = lam * T
    renewal = g + math.exp(-g)
    G = N * g / renewal
    return G, G * (math.exp(-2.0 * g) / renewal) ** (N - 1)


def aloha_slotted_finite(N: int, lam: float, T: float) -> tuple[float, float]:
    """``(G_N, S_N)`` of slotted ALOHA, slot = airtime `T`: a node sends in a slot iff an
    arrival fell in the previous one, with probability :math:`q = 1 - e^{-\\lambda T}`."""
    q = 1.0 - math.exp(-lam * T)
    return N * q, N * q * (1.0 - q) ** (N - 1)


def csma_nonpersistent(G: float, a: float) -> float:
    """Kleinrock and Tobagi's non-persistent unslotted CSMA throughput, :math:`a = \\tau / T`."""
    return G * math.exp(-a * G) / (G * (1.0 + 2.0 * a) + math.exp(-a * G))
