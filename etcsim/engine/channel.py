"""The channel: messages, delay and loss models, per-link overrides, deliveries and drops.

A broadcast is one `Message`; for each receiver the channel returns a `Delivery` (stamped with
its arrival time) or a `Drop` (with the reason), and never writes onto the message (style C6).
Every link owns a `numpy.random.Generator` spawned from the run's `SeedSequence`, keyed by the
link itself, so its draws do not depend on the order in which other links are used.

Models (YAML ``delay: {model: ...}`` and ``loss: {model: ...}``):

* delay: ``constant``, ``uniform``, ``exponential``, ``lognormal``, ``distance``
  (propagation at a finite speed, for acoustic links);
* loss: ``none``, ``bernoulli``, ``gilbert_elliott`` (two-state bursts), ``outage`` (scheduled
  windows).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np

from etcsim.config import Tag, config, param

__all__ = [
    "Channel",
    "ChannelSpec",
    "Delivery",
    "Drop",
    "LinkSpec",
    "Message",
]


@dataclass(frozen=True, slots=True)
class Message:
    """One broadcast: immutable; the payload array is made read-only."""

    src: int
    seq: int
    t_sent: float
    kind: str
    payload: np.ndarray
    size_bits: int


@dataclass(frozen=True, slots=True)
class Delivery:
    """Message `msg` reaches agent `dst` at `t_recv`."""

    msg: Message
    dst: int
    t_recv: float


@dataclass(frozen=True, slots=True)
class Drop:
    """Message `msg` never reaches agent `dst`; `reason` names the loss model."""

    msg: Message
    dst: int
    reason: str


# --- delay models -------------------------------------------------------------------------


@config
class ConstantDelay:
    """Delay = value seconds."""

    model: Literal["constant"] = param("constant", doc="delay model: constant")
    value: float = param(0.0, doc="delay, in s", ge=0.0)

    def sample(self, rng: np.random.Generator, distance: float) -> float:
        """Draw one delay in seconds."""
        return self.value


@config
class UniformDelay:
    """Delay ~ Uniform(low, high) seconds."""

    model: Literal["uniform"] = param("uniform", doc="delay model: uniform")
    low: float = param(doc="smallest delay, in s", ge=0.0)
    high: float = param(doc="largest delay, in s", ge=0.0)

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: ``low <= high``."""
        if self.high < self.low:
            return [("high", f"expected high >= low = {self.low}, found {self.high}")]
        return []

    def sample(self, rng: np.random.Generator, distance: float) -> float:
        """Draw one delay in seconds."""
        return float(rng.uniform(self.low, self.high))


@config
class ExponentialDelay:
    """Delay = offset + Exponential(mean) seconds."""

    model: Literal["exponential"] = param("exponential", doc="delay model: exponential")
    mean: float = param(doc="mean of the exponential part, in s", gt=0.0)
    offset: float = param(0.0, doc="fixed part added to every draw, in s", ge=0.0)

    def sample(self, rng: np.random.Generator, distance: float) -> float:
        """Draw one delay in seconds."""
        return self.offset + float(rng.exponential(self.mean))


@config
class LogNormalDelay:
    """Delay = offset + exp(N(mu, sigma^2)) seconds."""

    model: Literal["lognormal"] = param("lognormal", doc="delay model: log-normal")
    mu: float = param(doc="mean of log(delay / 1 s)")
    sigma: float = param(0.1, doc="standard deviation of log(delay / 1 s)", ge=0.0)
    offset: float = param(0.0, doc="fixed part added to every draw, in s", ge=0.0)

    def sample(self, rng: np.random.Generator, distance: float) -> float:
        """Draw one delay in seconds."""
        return self.offset + float(rng.lognormal(self.mu, self.sigma))


@config
class DistanceDelay:
    """Delay = offset + distance / speed: propagation at a finite speed (acoustic links).

    The distance is between sender and receiver positions at the send instant.
    """

    model: Literal["distance"] = param("distance", doc="delay model: distance / speed")
    speed: float = param(1500.0, doc="propagation speed, in m/s", gt=0.0)
    offset: float = param(0.0, doc="processing time added to every message, in s", ge=0.0)

    def sample(self, rng: np.random.Generator, distance: float) -> float:
        """Delay in seconds for a link of length `distance` metres."""
        return self.offset + distance / self.speed


Delay = Annotated[
    ConstantDelay | UniformDelay | ExponentialDelay | LogNormalDelay | DistanceDelay, Tag("model")
]

# --- loss models --------------------------------------------------------------------------


@config
class NoLoss:
    """Every message arrives."""

    model: Literal["none"] = param("none", doc="loss model: none")

    def lost(self, rng: np.random.Generator, t: float, state: list) -> bool:
        """Whether a transmission at `t` is lost."""
        return False


@config
class BernoulliLoss:
    """Each transmission is lost independently with probability p."""

    model: Literal["bernoulli"] = param("bernoulli", doc="loss model: independent losses")
    p: float = param(doc="loss probability", ge=0.0, le=1.0)

    def lost(self, rng: np.random.Generator, t: float, state: list) -> bool:
        """Whether a transmission at `t` is lost."""
        return bool(rng.random() < self.p)


@config
class GilbertElliottLoss:
    """Two-state Markov (Gilbert-Elliott) bursts, stepped once per transmission.

    In state good a message is lost with probability ``loss_good``, in state bad with
    ``loss_bad``; the chain moves good -> bad with ``p_good_bad`` and bad -> good with
    ``p_bad_good`` before each transmission. With ``loss_good = 0`` and ``loss_bad = 1`` the mean
    burst length is ``1 / p_bad_good`` messages and the loss rate
    ``p_good_bad / (p_good_bad + p_bad_good)``.
    """

    model: Literal["gilbert_elliott"] = param("gilbert_elliott", doc="loss model: bursts")
    p_good_bad: float = param(doc="probability of moving good -> bad", ge=0.0, le=1.0)
    p_bad_good: float = param(doc="probability of moving bad -> good", gt=0.0, le=1.0)
    loss_good: float = param(0.0, doc="loss probability in the good state", ge=0.0, le=1.0)
    loss_bad: float = param(1.0, doc="loss probability in the bad state", ge=0.0, le=1.0)

    def lost(self, rng: np.random.Generator, t: float, state: list) -> bool:
        """Whether a transmission at `t` is lost; `state` holds the link's chain state."""
        bad = state[0] if state else False
        flip = rng.random() < (self.p_bad_good if bad else self.p_good_bad)
        bad = bad != flip
        state[:] = [bad]
        return bool(rng.random() < (self.loss_bad if bad else self.loss_good))


@config
class OutageLoss:
    """Every transmission sent inside a scheduled window ``[start, end)`` is lost."""

    model: Literal["outage"] = param("outage", doc="loss model: scheduled outages")
    windows: tuple[tuple[float, float], ...] = param(doc="outage windows [[start, end], ...] in s")

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: each window has ``start < end``."""
        return [
            (f"windows.{k}", f"expected start < end, found [{a}, {b}]")
            for k, (a, b) in enumerate(self.windows)
            if not a < b
        ]

    def lost(self, rng: np.random.Generator, t: float, state: list) -> bool:
        """Whether a transmission at `t` is lost."""
        return any(a <= t < b for a, b in self.windows)


Loss = Annotated[NoLoss | BernoulliLoss | GilbertElliottLoss | OutageLoss, Tag("model")]

# --- configuration ------------------------------------------------------------------------


@config
class LinkSpec:
    """Override of the delay and/or loss model on one directed link (1-based agent ids)."""

    src: int = param(doc="sending agent id (1-based)", ge=1)
    dst: int = param(doc="receiving agent id (1-based)", ge=1)
    delay: Delay | None = param(None, doc="delay model on this link")
    loss: Loss | None = param(None, doc="loss model on this link")


@config
class ChannelSpec:
    """The network channel: default delay and loss, per-link overrides, receiver policy."""

    delay: Delay = param(default_factory=ConstantDelay, doc="default delay model")
    loss: Loss = param(default_factory=NoLoss, doc="default loss model")
    links: tuple[LinkSpec, ...] = param((), doc="per-link overrides")
    policy: Literal["apply_newest", "apply_all"] = param(
        "apply_newest",
        doc="receiver policy: drop messages older (by sender seq) than the newest applied "
        "of their sender and kind, "
        "or apply every message in arrival order",
    )

    def check(self) -> list[tuple[str, str]]:
        """Each override is of a link between two agents, and of each link at most once.

        Whether the agents exist and the link is an edge of a graph of the scenario is checked
        by the loader, which knows the graphs.
        """
        first: dict[tuple[int, int], int] = {}
        for k, ln in enumerate(self.links):
            link = f"{ln.src} -> {ln.dst}"
            if ln.src == ln.dst:
                return [
                    (f"links.{k}.dst", f"expected another agent than src, found a self-link {link}")
                ]
            if (ln.src, ln.dst) in first:
                again = f"{link} again (first at links.{first[(ln.src, ln.dst)]})"
                return [(f"links.{k}", f"expected one override per link, found {again}")]
            first[(ln.src, ln.dst)] = k
        return []


class _Link:
    __slots__ = ("delay", "loss", "rng", "state")

    def __init__(self, delay, loss, rng: np.random.Generator) -> None:
        self.delay, self.loss, self.rng, self.state = delay, loss, rng, []


class Channel:
    """Carries broadcasts to receivers with per-link delay and loss.

    Parameters
    ----------
    spec : ChannelSpec
        Models and overrides.
    seed : numpy.random.SeedSequence
        The run's channel seed; link (i, j) draws from ``SeedSequence(seed.entropy,
        spawn_key=seed.spawn_key + (i, j))``.
    """

    def __init__(self, spec: ChannelSpec, seed: np.random.SeedSequence) -> None:
        self.spec = spec
        self._seed = seed
        self._overrides = {(ln.src - 1, ln.dst - 1): ln for ln in spec.links}
        self._links: dict[tuple[int, int], _Link] = {}

    def _link(self, src: int, dst: int) -> _Link:
        link = self._links.get((src, dst))
        if link is None:
            over = self._overrides.get((src, dst))
            delay = over.delay if over and over.delay else self.spec.delay
            loss = over.loss if over and over.loss else self.spec.loss
            seq = np.random.SeedSequence(
                self._seed.entropy, spawn_key=(*self._seed.spawn_key, src, dst)
            )
            link = self._links[(src, dst)] = _Link(delay, loss, np.random.default_rng(seq))
        return link

    def transmit(
        self,
        msg: Message,
        receivers: Sequence[int],
        distances: Sequence[float],
    ) -> list[Delivery | Drop]:
        """Outcome of `msg` at each receiver; `distances` are sender-receiver distances in m."""
        out: list[Delivery | Drop] = []
        for dst, dist in zip(receivers, distances, strict=True):
            link = self._link(msg.src, dst)
            if link.loss.lost(link.rng, msg.t_sent, link.state):
                out.append(Drop(msg, dst, link.loss.model))
                continue
            delay = link.delay.sample(link.rng, dist)
            out.append(Delivery(msg, dst, msg.t_sent + delay))
        return out
