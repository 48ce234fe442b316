r"""Modem energy (spec 07 §10.1): transmit, receive and idle power over a run.

.. math::

    E_i = P_{tx} T^{tx}_i + P_{rx} T^{rx}_i + P_{idle}\,(t_{end} - T^{tx}_i - T^{rx}_i)

:math:`T^{tx}_i` is the measure of the union of node ``i``'s transmissions and
:math:`T^{rx}_i` that of the union of every reception interval at ``i`` (decoded, lost or
overheard) minus its transmissions, both clipped to :math:`[0, t_{end}]`. Defaults after
ns-3's WHOI Micro-Modem energy model: 50 W, 0.158 W, 0.158 W (no sleep mode).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from etcsim.config import config, param

__all__ = ["EnergySpec", "NodeEnergy", "busy_times", "node_energy", "union_measure"]


@config
class EnergySpec:
    """``channel.energy``: modem powers by state (spec 07 §10.1), in W."""

    tx_power: float = param(50.0, doc="power while transmitting, in W", ge=0.0)
    rx_power: float = param(0.158, doc="power while a signal arrives, in W", ge=0.0)
    idle_power: float = param(0.158, doc="power otherwise, in W", ge=0.0)


@dataclass(frozen=True, slots=True)
class NodeEnergy:
    """Energy of one node over a run, in J, by modem state.

    Parameters
    ----------
    tx : float
        Spent transmitting.
    rx : float
        Spent receiving.
    idle : float
        Spent idle.
    """

    tx: float
    rx: float
    idle: float

    @property
    def total(self) -> float:
        """``tx + rx + idle``, in J."""
        return self.tx + self.rx + self.idle


def union_measure(intervals: Iterable[tuple[float, float]], t0: float, t1: float) -> float:
    """Measure of the union of `intervals`, each clipped to ``[t0, t1]``, in s.

    Parameters
    ----------
    intervals : iterable of (float, float)
        Half-open intervals ``[a, b)``; empty ones (``b <= a``) count nothing.
    t0, t1 : float
        The window.
    """
    clipped = sorted((max(a, t0), min(b, t1)) for a, b in intervals)
    total, end = 0.0, t0
    for a, b in clipped:
        if b <= a:
            continue
        if b > end:
            total += b - max(a, end)
            end = b
    return total


def busy_times(
    tx_intervals: Iterable[tuple[float, float]],
    rx_intervals: Iterable[tuple[float, float]],
    t_end: float,
) -> tuple[float, float]:
    """``(T_tx, T_rx)`` of one node over ``[0, t_end]`` (spec 07 §10.1), in s.

    Parameters
    ----------
    tx_intervals : iterable of (float, float)
        The node's transmissions ``[t_tx, t_tx + T_air)``.
    rx_intervals : iterable of (float, float)
        Every reception interval ``[a, b)`` at the node, whatever its outcome.
    t_end : float
        End of the run, in s.
    """
    tx = list(tx_intervals)
    t_tx = union_measure(tx, 0.0, t_end)
    return t_tx, union_measure(tx + list(rx_intervals), 0.0, t_end) - t_tx


def node_energy(t_tx_union: float, t_rx_union: float, t_end: float, spec: EnergySpec) -> NodeEnergy:
    """Energy of one node (spec 07 §10.1) from its transmit and receive times.

    Parameters
    ----------
    t_tx_union : float
        :math:`T^{tx}`: measure of the union of its transmissions within ``[0, t_end]``, in s.
    t_rx_union : float
        :math:`T^{rx}`: measure of the union of its receptions, minus its transmissions, in s.
    t_end : float
        End of the run, in s.
    spec : EnergySpec
        The powers.
    """
    idle = t_end - t_tx_union - t_rx_union
    if idle < -1e-9 * max(1.0, t_end):
        raise ValueError(
            f"transmit {t_tx_union!r} s and receive {t_rx_union!r} s exceed the run's {t_end!r} s"
        )
    return NodeEnergy(
        tx=spec.tx_power * t_tx_union,
        rx=spec.rx_power * t_rx_union,
        idle=spec.idle_power * max(idle, 0.0),
    )
