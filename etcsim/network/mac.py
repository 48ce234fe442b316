r"""Medium-access control (spec 07 §5): the ``channel.mac`` family and the TDMA arithmetic.

``channel.mac: {model: ...}`` is a tagged union on ``model``: ``none`` (`NoMac`, today's
channel), ``tdma`` (`TdmaSpec`) and the random-access models ``aloha`` (`AlohaSpec`),
``slotted_aloha`` (`SlottedAlohaSpec`) and ``csma`` (`CsmaSpec`, with `BackoffSpec`).

TDMA (spec 07 §5.3). Slot ``k >= 0`` starts at :math:`s_k = t_0 + k L_s`, is owned by
:math:`S_{k \bmod n_S}` (1-based agent ids, 0 = nobody; an agent may own several), and has the
transmit window :math:`[s_k, s_k + L_s - g]`, the guard being the silent end of the slot. A
transmission of airtime ``T`` *fits* at ``t`` in slot ``k`` iff :math:`s_k \le t` and
:math:`t + T \le s_k + L_s - g`. Cycle :math:`T_c = n_S L_s`.

Every comparison of instants uses :math:`\varepsilon_t = 10^{-9}` s (`EPS_T`, spec 07 §0):
":math:`x \le y`" means :math:`x \le y + \varepsilon_t`, ":math:`x < y`" means
:math:`x < y - \varepsilon_t`.

Worst-case age (spec 07 §11.1): with ``newest_per_kind``, :math:`g \ge \tau_{\max}` and
:math:`A_i \le L_s - g`, the newest content of agent ``i``'s key reaches every logical receiver
within :math:`\bar\Delta_i = G_i + A_i + \tau_{\max} + d_{dec}`, ``G_i`` the longest gap between
starts of its owned slots and ``A_i`` the airtime of all its keys.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Annotated, Literal

from etcsim.config import Tag, config, param

__all__ = [
    "EPS_T",
    "RANDOM_ACCESS",
    "AlohaSpec",
    "BackoffSpec",
    "CsmaSpec",
    "Mac",
    "NoMac",
    "SlottedAlohaSpec",
    "TdmaSpec",
    "backoff_wait",
    "next_boundary",
    "cycle",
    "fits",
    "guard_problem",
    "next_owned_slot",
    "owned_gap_max",
    "owned_slots",
    "owned_window_time",
    "schedule_problem",
    "slot_at",
    "slot_fit_problem",
    "slot_owner",
    "slot_start",
    "tdma_delay_bound",
    "window_end",
]

EPS_T = 1e-9
"""Time tolerance of every MAC comparison of instants, in s (spec 07 §0; the `TickGrid`'s)."""


@config
class NoMac:
    """No medium access (spec 07 §5.2): today's channel, ``channel.delay`` the whole delay."""

    model: Literal["none"] = param("none", doc="medium access: none (no network layer)")


@config
class TdmaSpec:
    """Time-division medium access (spec 07 §5.3): a cyclic schedule of owned slots."""

    model: Literal["tdma"] = param("tdma", doc="medium access: TDMA")
    slot: float = param(doc="slot length L_s, in s", gt=0.0)
    guard: float = param(0.0, doc="silent end of each slot g, in s (0 <= guard < slot)", ge=0.0)
    schedule: tuple[int, ...] = param(
        doc="owner of each slot of the cycle: 1-based agent ids, 0 = nobody"
    )
    offset: float = param(0.0, doc="start of slot 0 t_0, in s ([0, t_0) is silent)", ge=0.0)
    send: Literal["slot_start", "anytime"] = param(
        "slot_start",
        doc="slot_start: transmit at the owner's slot start or in a burst after its own "
        "transmission; anytime: also as soon as a message is ready inside the window",
    )
    on_violation: Literal["error", "warn"] = param(
        "error", doc="a guard shorter than the largest propagation delay: error or warn"
    )

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: ``guard < slot``; a non-empty schedule of ids >= 0.

        Whether each id names an agent and each sending agent owns a slot is checked where
        the agents are known (`schedule_problem`).
        """
        if not self.guard < self.slot:
            return [("guard", f"expected guard < slot = {self.slot:g}, found {self.guard:g}")]
        if not self.schedule:
            return [("schedule", "expected at least one slot owner, found an empty schedule")]
        for k, owner in enumerate(self.schedule):
            if owner < 0:
                return [(f"schedule.{k}", f"expected an agent id >= 0 (0: nobody), found {owner}")]
        return []


@config
class AlohaSpec:
    """Pure ALOHA (spec 07 §5.4, Abramson 1970): a ready message goes on the air at once,
    after an optional random jitter; no sensing, no acknowledgements."""

    model: Literal["aloha"] = param("aloha", doc="medium access: pure ALOHA")
    jitter: float = param(
        0.0, doc="largest random delay J before a ready message is sent (U J, U ~ U(0, 1)), s",
        ge=0.0,
    )  # fmt: skip


@config
class SlottedAlohaSpec:
    """Slotted ALOHA (spec 07 §5.4, Roberts 1975): a ready message goes on the air at the next
    slot boundary ``offset + k slot``, at most one per node per slot."""

    model: Literal["slotted_aloha"] = param("slotted_aloha", doc="medium access: slotted ALOHA")
    slot: float = param(doc="slot length L_a, in s", gt=0.0)
    guard: float = param(0.0, doc="silent end of each slot g_a, in s (0 <= guard < slot)", ge=0.0)
    offset: float = param(0.0, doc="first slot boundary t_0, in s", ge=0.0)

    def check(self) -> list[tuple[str, str]]:
        """``guard < slot``."""
        if not self.guard < self.slot:
            return [("guard", f"expected guard < slot = {self.slot:g}, found {self.guard:g}")]
        return []


@config
class BackoffSpec:
    """The wait after a busy sense of non-persistent CSMA: u U 2^e (spec 07 §5.5)."""

    unit: float = param(1.0, doc="back-off unit u, in s", gt=0.0)
    min_exp: int = param(0, doc="exponent e_0 of the first back-off", ge=0, le=20)
    max_exp: int = param(0, doc="largest exponent e_1", ge=0, le=20)
    beb: bool = param(
        False, doc="binary exponential back-off: e = min(e_0 + a - 1, e_1) after a busy senses"
    )

    def check(self) -> list[tuple[str, str]]:
        """``min_exp <= max_exp``."""
        if self.min_exp > self.max_exp:
            return [
                ("min_exp", f"expected min_exp <= max_exp, found {self.min_exp} > {self.max_exp}")
            ]
        return []


@config
class CsmaSpec:
    """Carrier-sense multiple access (spec 07 §5.5, Kleinrock & Tobagi 1975; the back-off after
    IEEE 802.15.4): sense before sending, over what has reached the node (M5)."""

    model: Literal["csma"] = param("csma", doc="medium access: CSMA")
    persistence: Literal["non_persistent", "p_persistent"] = param(
        "non_persistent",
        doc="non_persistent: back off after a busy sense; p_persistent: wait for the idle "
        "instant, then send with probability p",
    )
    p: float = param(
        1.0, doc="p of p-persistent CSMA, 0 < p <= 1 (1: 1-persistent)", gt=0.0, le=1.0
    )
    slot: float | None = param(
        None, doc="deferral slot sigma of p-persistent CSMA after a lost coin, in s", gt=0.0
    )
    jitter: float = param(
        0.0, doc="largest random delay J before the first sense (U J, U ~ U(0, 1)), s", ge=0.0
    )
    backoff: BackoffSpec = param(default_factory=BackoffSpec, doc="non-persistent back-off")
    max_attempts: int | None = param(
        None, doc="busy senses after which a message is dropped (mac_drop busy); none: no limit",
        ge=1,
    )  # fmt: skip

    def check(self) -> list[tuple[str, str]]:
        """A deferral slot when p-persistent with p < 1."""
        if self.persistence == "p_persistent" and self.p < 1.0 and self.slot is None:
            return [
                (
                    "slot",
                    f"expected a deferral slot for p-persistent CSMA with p = {self.p:g}, "
                    "found none",
                )
            ]
        return []


RANDOM_ACCESS = (AlohaSpec, SlottedAlohaSpec, CsmaSpec)
"""The MAC models without a schedule: their delays have no bound (spec 07 §11.1)."""

Mac = Annotated[NoMac | TdmaSpec | AlohaSpec | SlottedAlohaSpec | CsmaSpec, Tag("model")]
"""``channel.mac``: `NoMac` (the default), `TdmaSpec`, `AlohaSpec`, `SlottedAlohaSpec` or
`CsmaSpec`, chosen by ``model``."""


def cycle(spec: TdmaSpec) -> float:
    """TDMA cycle ``T_c = n_S L_s`` in s (spec 07 §5.3).

    Parameters
    ----------
    spec : TdmaSpec
        The schedule.
    """
    return len(spec.schedule) * spec.slot


def slot_start(k: int, spec: TdmaSpec) -> float:
    """Start ``s_k = t_0 + k L_s`` of slot `k`, in s (spec 07 §5.3).

    Parameters
    ----------
    k : int
        Slot index (>= 0).
    spec : TdmaSpec
        The schedule.
    """
    return spec.offset + k * spec.slot


def slot_owner(k: int, spec: TdmaSpec) -> int:
    """Owner ``S_(k mod n_S)`` of slot `k` (spec 07 §5.3): a 1-based agent id, 0 = nobody.

    Parameters
    ----------
    k : int
        Slot index (>= 0).
    spec : TdmaSpec
        The schedule.
    """
    return spec.schedule[k % len(spec.schedule)]


def window_end(k: int, spec: TdmaSpec) -> float:
    """End ``s_k + L_s - g`` of the transmit window of slot `k`, in s (spec 07 §5.3).

    Parameters
    ----------
    k : int
        Slot index (>= 0).
    spec : TdmaSpec
        The schedule.
    """
    return slot_start(k, spec) + spec.slot - spec.guard


def slot_at(t: float, spec: TdmaSpec) -> int | None:
    """Index of the slot holding instant `t` (``s_k <= t < s_(k+1)``), None before ``t_0``.

    Parameters
    ----------
    t : float
        Instant, in s.
    spec : TdmaSpec
        The schedule.
    """
    if t < spec.offset - EPS_T:
        return None
    k = max(0, math.floor((t - spec.offset) / spec.slot))
    # The division may round across a slot boundary: settle it with the tolerant comparisons.
    while k > 0 and slot_start(k, spec) > t + EPS_T:
        k -= 1
    while slot_start(k + 1, spec) <= t + EPS_T:
        k += 1
    return k


def fits(t: float, airtime: float, k: int, spec: TdmaSpec) -> bool:
    """Whether a transmission of `airtime` started at `t` fits slot `k` (spec 07 §5.3).

    ``s_k <= t`` and ``t + airtime <= s_k + L_s - g``, both within `EPS_T`.

    Parameters
    ----------
    t : float
        Start of the transmission, in s.
    airtime : float
        Its airtime ``T_air``, in s.
    k : int
        Slot index (>= 0).
    spec : TdmaSpec
        The schedule.
    """
    return slot_start(k, spec) <= t + EPS_T and t + airtime <= window_end(k, spec) + EPS_T


def owned_slots(agent: int, spec: TdmaSpec) -> tuple[int, ...]:
    """Positions in the schedule of the slots `agent` owns, in order (spec 07 §11.2).

    Parameters
    ----------
    agent : int
        1-based agent id, as in the schedule.
    spec : TdmaSpec
        The schedule.
    """
    return tuple(k for k, owner in enumerate(spec.schedule) if owner == agent)


def _owned(agent: int, spec: TdmaSpec) -> tuple[int, ...]:
    positions = owned_slots(agent, spec) if agent >= 1 else ()
    if not positions:
        raise ValueError(f"agent {agent} owns no slot of the schedule {list(spec.schedule)}")
    return positions


def next_owned_slot(agent: int, t: float, spec: TdmaSpec) -> int:
    """The first slot `k` owned by `agent` that starts at or after `t` (``s_k >= t``, within
    `EPS_T`; spec 07 §5.3).

    Parameters
    ----------
    agent : int
        1-based agent id, as in the schedule.
    t : float
        Instant, in s.
    spec : TdmaSpec
        The schedule.

    Raises
    ------
    ValueError
        When `agent` owns no slot.
    """
    positions = _owned(agent, spec)
    n = len(spec.schedule)
    k = max(0, math.ceil((t - spec.offset) / spec.slot))
    # The division may round across a slot boundary: settle it with the tolerant comparisons.
    while k > 0 and slot_start(k - 1, spec) >= t - EPS_T:
        k -= 1
    while slot_start(k, spec) < t - EPS_T:
        k += 1
    return k + min((p - k) % n for p in positions)


def owned_gap_max(agent: int, spec: TdmaSpec) -> float:
    """``G_i``: the longest gap between consecutive starts of `agent`'s slots, cyclically, in
    s (spec 07 §11.1); the cycle ``T_c`` for one slot per cycle.

    Parameters
    ----------
    agent : int
        1-based agent id, as in the schedule.
    spec : TdmaSpec
        The schedule.

    Raises
    ------
    ValueError
        When `agent` owns no slot.
    """
    positions = _owned(agent, spec)
    n = len(spec.schedule)
    gaps = [b - a for a, b in zip(positions, positions[1:], strict=False)]
    gaps.append(positions[0] + n - positions[-1])
    return max(gaps) * spec.slot


def owned_window_time(agent: int, t_end: float, spec: TdmaSpec) -> float:
    """Total length of `agent`'s transmit windows within ``[0, t_end]``, in s (spec 07 §10.1,
    the denominator of ``slot_utilisation``).

    Parameters
    ----------
    agent : int
        1-based agent id, as in the schedule.
    t_end : float
        End of the run, in s.
    spec : TdmaSpec
        The schedule.
    """
    positions = set(owned_slots(agent, spec))
    if not positions or t_end <= spec.offset:
        return 0.0
    total = 0.0
    last = slot_at(t_end, spec)
    for k in range(last + 1):
        if k % len(spec.schedule) in positions:
            start = slot_start(k, spec)
            total += max(0.0, min(window_end(k, spec), t_end) - start)
    return total


def tdma_delay_bound(
    agent: int,
    spec: TdmaSpec,
    keys_airtime: float,
    tau_max: float,
    decode_time: float = 0.0,
) -> float | None:
    r"""Worst-case age :math:`\bar\Delta_i = G_i + A_i + \tau_{\max} + d_{dec}` (spec 07 §11.1).

    The bound holds with ``newest_per_kind``, :math:`g \ge \tau_{\max}` (the guard rule, which
    the caller checks: ``guard_ok``), no loss model and every logical receiver in range.

    Parameters
    ----------
    agent : int
        1-based agent id, as in the schedule.
    spec : TdmaSpec
        The schedule.
    keys_airtime : float
        :math:`A_i`: the sum of the airtimes of the agent's message keys, in s.
    tau_max : float
        The largest propagation delay the delay models can produce, in s (may be inf).
    decode_time : float
        :math:`d_{dec}`, in s.

    Returns
    -------
    float or None
        The bound in s; None when the keys do not fit one window
        (:math:`A_i > L_s - g`) or :math:`\tau_{\max}` is infinite.

    Raises
    ------
    ValueError
        When `agent` owns no slot.
    """
    gap = owned_gap_max(agent, spec)
    if keys_airtime > spec.slot - spec.guard + EPS_T or math.isinf(tau_max):
        return None
    return gap + keys_airtime + tau_max + decode_time


def slot_fit_problem(airtimes: Mapping[str, float], spec: TdmaSpec) -> str | None:
    """Why a message does not fit a slot (spec 07 §5.3, §13), or None when every one fits.

    Parameters
    ----------
    airtimes : Mapping of str to float
        Airtime in s of each kind a slot owner sends.
    spec : TdmaSpec
        The schedule.

    Returns
    -------
    str or None
        E.g. ``expected every message to fit slot - guard = 3.4 s, found 'gamma' needs 3.5 s
        (a slot of at least 3.9 s)``, naming the longest kind.
    """
    if not airtimes:
        return None
    window = spec.slot - spec.guard
    kind = max(airtimes, key=airtimes.__getitem__)
    longest = airtimes[kind]
    if longest <= window + EPS_T:
        return None
    return (
        f"expected every message to fit slot - guard = {window:.6g} s, found {kind!r} needs "
        f"{longest:.6g} s (a slot of at least {longest + spec.guard:.6g} s)"
    )


def guard_problem(spec: TdmaSpec, tau_max: float, source: str) -> str | None:
    """Why the guard rule ``g >= tau_max`` fails (spec 07 §5.3, a violation), or None.

    Parameters
    ----------
    spec : TdmaSpec
        The schedule.
    tau_max : float
        The largest propagation delay, in s.
    source : str
        Where `tau_max` comes from, e.g. ``range_max / speed``.

    Returns
    -------
    str or None
        E.g. ``expected guard >= the largest propagation delay 1.0 s (range_max / speed),
        found 0.5``.
    """
    if spec.guard >= tau_max - EPS_T:
        return None
    return (
        f"expected guard >= the largest propagation delay {_seconds(tau_max)} s ({source}), "
        f"found {spec.guard:g}"
    )


def schedule_problem(
    spec: TdmaSpec, n_agents: int, senders: Iterable[int]
) -> tuple[str, str] | None:
    """The first problem of the schedule against the agents (spec 07 §13), or None.

    Every id is in ``[0, n_agents]`` and every sending agent owns a slot.

    Parameters
    ----------
    spec : TdmaSpec
        The schedule.
    n_agents : int
        Number of agents of the scenario.
    senders : iterable of int
        The 0-based agents that send (a model's ``senders``, or every agent with an
        out-neighbour).

    Returns
    -------
    tuple of (str, str) or None
        ``(key, message)`` with the key under ``channel.mac``.
    """
    for k, owner in enumerate(spec.schedule):
        if owner > n_agents:
            return (
                f"schedule.{k}",
                f"expected an agent id in [0, {n_agents}] (0: nobody), found {owner}",
            )
    owners = set(spec.schedule)
    for agent in sorted(senders):
        if agent + 1 not in owners:
            return (
                "schedule",
                f"expected every sending agent to own a slot, found agent {agent + 1} owns none",
            )
    return None


def _seconds(x: float) -> str:
    """A duration as the messages print it: ``1.0``, ``0.1``, ``23.6``."""
    text = f"{x:.6g}"
    return text if any(c in text for c in ".en") else f"{text}.0"


def next_boundary(t: float, spec: SlottedAlohaSpec) -> float:
    """The first slot boundary ``t_0 + k L_a >= t`` (within `EPS_T`) of slotted ALOHA, s."""
    if t <= spec.offset + EPS_T:
        return spec.offset
    k = math.ceil((t - spec.offset - EPS_T) / spec.slot)
    return spec.offset + k * spec.slot


def backoff_wait(attempts: int, u: float, spec: BackoffSpec) -> float:
    """The non-persistent CSMA wait after the `attempts`-th busy sense (spec 07 §5.5):
    ``unit U 2^e``, e = min(e_0 + a - 1, e_1) with ``beb``, else e_0.

    Parameters
    ----------
    attempts : int
        Busy senses of the message so far, a >= 1.
    u : float
        The draw U ~ U(0, 1) of the node's MAC stream.
    spec : BackoffSpec
        The back-off.
    """
    e = min(spec.min_exp + attempts - 1, spec.max_exp) if spec.beb else spec.min_exp
    return spec.unit * u * 2.0**e
