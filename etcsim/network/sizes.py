r"""Message sizes (spec 07 §2): the declared kinds of a model and their size in bits.

A message of kind ``k`` is ``B_k`` bits before framing (spec 07 §2.1):

.. math::

    B_k = \begin{cases} \texttt{sizes}[k] & \text{if given (total bits)} \\
    h + n_k b_n & \text{if the model declares } n_k \text{ payload numbers} \\
    \texttt{Outgoing.size\_bits} & \text{otherwise (an undeclared plug-in kind)}
    \end{cases}

with ``h`` the header bits (default 64: source 8, sequence 16, kind 8, time stamp 32) and
``b_n`` the bits per number (default 32). Payload values are not quantised: the encoding sets
sizes only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from etcsim.config import config, param

__all__ = ["EncodingSpec", "MessageSpec", "check_sizes", "message_bits"]


@dataclass(frozen=True, slots=True)
class MessageSpec:
    """One message kind a model declares (spec 07 §2.1): its payload and its traffic.

    Parameters
    ----------
    numbers : int
        Payload numbers of one message (>= 0); the header's time stamp is not one of them.
    senders : tuple of int, optional
        The 0-based agents that send the kind; None: every agent with an out-neighbour.
    keys : int
        Distinct addressee sets per sender (>= 1): a kind sent with ``Outgoing.to`` to each of
        ``M`` agents has ``keys = M``.
    period : float, optional
        Broadcast period of a periodic kind, in s (> 0).
    min_interval : float, optional
        Lower bound on the time between two messages of one key, in s (> 0), when the model
        knows one.
    refresh : bool
        Whether the sender's behaviour refreshes the kind when it goes on the air (its
        ``refresh`` hook, spec 07 Decisions 2), for ``channel.queue.refresh: transmit``.

    Raises
    ------
    ValueError
        When a value is out of its range (a model's declaration is code, not scenario input).
    """

    numbers: int
    senders: tuple[int, ...] | None = None
    keys: int = 1
    period: float | None = None
    min_interval: float | None = None
    refresh: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.numbers, bool) or not isinstance(self.numbers, int):
            raise ValueError(f"`numbers` must be an integer, found {self.numbers!r}")
        if self.numbers < 0:
            raise ValueError(f"`numbers` must be >= 0, found {self.numbers}")
        if isinstance(self.keys, bool) or not isinstance(self.keys, int) or self.keys < 1:
            raise ValueError(f"`keys` must be an integer >= 1, found {self.keys!r}")
        if self.senders is not None:
            bad = [s for s in self.senders if isinstance(s, bool) or not isinstance(s, int)]
            if bad or any(s < 0 for s in self.senders):
                raise ValueError(f"`senders` must be 0-based agent ids, found {self.senders!r}")
        for name in ("period", "min_interval"):
            value = getattr(self, name)
            if value is not None and not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"`{name}` must be a finite number > 0, found {value!r}")


@config
class EncodingSpec:
    """How a declared message is counted in bits (spec 07 §2.1): ``B = h + n b_n``."""

    bits_per_number: int = param(32, doc="bits per payload number", ge=1, le=64)
    header_bits: int = param(
        64,
        doc="bits of the header (source, sequence, kind, time stamp) of every message",
        ge=0,
    )


def message_bits(
    kind: str,
    declared: Mapping[str, MessageSpec],
    encoding: EncodingSpec,
    sizes: Mapping[str, int],
    fallback: int | None,
) -> int:
    """Size ``B_k`` of a message of `kind` in bits (spec 07 §2.1, its three cases).

    Parameters
    ----------
    kind : str
        The message kind.
    declared : Mapping of str to MessageSpec
        The model's declared kinds.
    encoding : EncodingSpec
        Header and per-number bits.
    sizes : Mapping of str to int
        ``channel.sizes``: per-kind totals, header included; they win over the declaration.
    fallback : int or None
        ``Outgoing.size_bits`` of the message, used for a kind neither in `sizes` nor declared.

    Returns
    -------
    int
        Bits before framing.

    Raises
    ------
    ValueError
        When the kind is in neither mapping and there is no fallback.
    """
    if kind in sizes:
        return int(sizes[kind])
    spec = declared.get(kind)
    if spec is not None:
        return encoding.header_bits + spec.numbers * encoding.bits_per_number
    if fallback is None:
        raise ValueError(
            f"message kind {kind!r} has no size: not in channel.sizes, not declared by the "
            "model, and no size_bits"
        )
    return int(fallback)


def check_sizes(
    sizes: Mapping[str, object], declared: Mapping[str, MessageSpec]
) -> list[tuple[str, str]]:
    """Problems of ``channel.sizes`` (spec 07 §13) as ``(key, message)`` pairs, keys under it.

    Each value is an integer >= 1; when the model declares any kind, each key is one of them.

    Parameters
    ----------
    sizes : Mapping of str to object
        ``channel.sizes`` as read from the scenario.
    declared : Mapping of str to MessageSpec
        The model's declared kinds (empty: any kind is accepted).

    Returns
    -------
    list of tuple of (str, str)
        ``(kind, message)`` for the first problem, or an empty list.
    """
    for kind, value in sizes.items():
        if declared and kind not in declared:
            kinds = ", ".join(declared)
            return [(kind, f"expected one of the model's message kinds {kinds}, found {kind!r}")]
        if isinstance(value, bool) or not isinstance(value, int):
            return [(kind, f"expected an integer number of bits, found {value!r}")]
        if value < 1:
            return [(kind, f"expected a value >= 1, found {value}")]
    return []
