"""The channel: messages, delay and loss models, per-link overrides, deliveries and drops.

A broadcast is one `Message`; for each receiver the channel returns a `Delivery` (stamped with
its arrival time) or a `Drop` (with the reason), and never writes onto the message (style C6).
Every link owns a `numpy.random.Generator` spawned from the run's `SeedSequence`, keyed by the
link itself, so its draws do not depend on the order in which other links are used.

Models (YAML ``delay: {model: ...}`` and ``loss: {model: ...}``):

* delay: ``constant``, ``uniform``, ``exponential``, ``lognormal``, ``distance``
  (propagation at a finite speed, for acoustic links), ``empirical`` (drawn uniformly from a
  list of measured delays);
* loss: ``none``, ``bernoulli``, ``gilbert_elliott`` (two-state bursts), ``outage`` (scheduled
  windows), ``range_table`` (a loss probability piecewise linear in the sender-receiver
  distance, spec 07 §7.1; with or without a MAC) and ``acoustic`` (the packet error rate of an
  acoustic link budget, spec 07 §7.2; needs a MAC).

The network keys (spec 07): ``mac`` switches the shared medium on (`etcsim.engine.network`);
``phy``, ``encoding``, ``sizes``, ``queue`` and ``energy`` describe the modem, the message
sizes, the transmit queues and the modem powers. With ``mac: {model: none}`` (the default)
they are validated but inert, and the channel is exactly the one above.

Plug-ins: an installed distribution adds delay models through the entry-point group
``etcsim.delays`` and loss models through ``etcsim.losses`` (two groups, so that a name is
looked up in its own family only), one entry point per model: its name is the ``model:`` name
and its value (``module:Class``) a configuration class (`etcsim.config.config`, fields declared
with `etcsim.config.param`) with a field ``model: Literal["<name>"]``, validated like the
built-in ones (types, bounds, unknown keys, its ``check()``), and the one method of its family:

* a delay model: ``sample(rng, distance) -> float``, the delay in seconds (finite and >= 0,
  else the run stops with `SchedulingError`); ``distance`` is the sender-receiver distance in
  metres for the built-in ``distance`` model, 0.0 for every other one;
* a loss model: ``lost(rng, t, state) -> bool``, whether a transmission sent at ``t`` is
  lost; ``state`` is a list the model may keep per link (the Gilbert-Elliott chain).

``rng`` is the link's own Generator, the only source of randomness a model may use.
`DELAY_MODELS` and `LOSS_MODELS` find the plug-ins on first need (a name that is not built-in,
or a listing), in each process, and list them after the built-in models. A plug-in that fails
to import, is not such a class, or takes the name of a model of its family (built-in or an
earlier plug-in; it never replaces one) is left out; `channel_model_entries` keeps it, with one
line saying why, which a scenario naming it gets too.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import metadata
from types import MappingProxyType
from typing import Annotated, Literal, get_args, get_type_hints

import numpy as np

from etcsim import plugins
from etcsim.config import Tag, config, param
from etcsim.errors import SchedulingError
from etcsim.network.acoustic import AcousticLoss, reception_per
from etcsim.network.energy import EnergySpec
from etcsim.network.mac import Mac, NoMac
from etcsim.network.phy import PhySpec
from etcsim.network.queue import QueueSpec
from etcsim.network.range_table import RangeTableLoss
from etcsim.network.sizes import EncodingSpec, check_sizes

__all__ = [
    "BUILTIN_DELAYS",
    "BUILTIN_LOSSES",
    "DELAY_GROUP",
    "DELAY_MODELS",
    "LOSS_GROUP",
    "LOSS_MODELS",
    "Channel",
    "ChannelModelEntry",
    "ChannelSpec",
    "Delivery",
    "Drop",
    "EmpiricalDelay",
    "LinkSpec",
    "Message",
    "NETWORK_KEYS",
    "channel_model_entries",
]

DELAY_GROUP = "etcsim.delays"
LOSS_GROUP = "etcsim.losses"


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
    """Message `msg` reaches agent `dst` at `t_recv`.

    With a MAC (spec 07 §6.2) it also carries the on-air start `t_tx` of its transmission and
    the end `t_rx_end` of its reception interval at `dst`; both are None without one.
    """

    msg: Message
    dst: int
    t_recv: float
    t_tx: float | None = None
    t_rx_end: float | None = None


@dataclass(frozen=True, slots=True)
class Drop:
    """Message `msg` never reaches agent `dst`; `reason` names the loss model.

    Without a MAC a drop happens at the send instant. With one (spec 07 §4 M6) `t` is the
    instant of the decision (the on-air start `t_tx` for ``range`` and the loss models, the
    reception end `t_rx_end` for ``half_duplex`` and ``collision``); `t_rx_end` is None for a
    ``range`` drop, whose receiver hears nothing.
    """

    msg: Message
    dst: int
    reason: str
    t: float | None = None
    t_tx: float | None = None
    t_rx_end: float | None = None

    @property
    def t_drop(self) -> float:
        """The instant of the drop row: `t`, else the send instant."""
        return self.msg.t_sent if self.t is None else self.t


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


@config
class EmpiricalDelay:
    """Delay drawn uniformly from measured delays: P(delay = samples[k]) = 1 / len(samples).

    Each draw is one index, uniform over ``0 .. len(samples) - 1``, from the link's stream; a
    value listed twice is twice as likely.
    """

    MAX_SAMPLES = 1_000_000

    model: Literal["empirical"] = param("empirical", doc="delay model: measured delays")
    samples: tuple[float, ...] = param(
        doc="measured delays, in s, each drawn with probability 1 / their count"
    )

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: 1 to `MAX_SAMPLES` delays, each >= 0."""
        n = len(self.samples)
        if not 1 <= n <= self.MAX_SAMPLES:
            return [("samples", f"expected 1 to {self.MAX_SAMPLES} delays, found {n}")]
        negative = next((k for k, v in enumerate(self.samples) if v < 0.0), None)
        if negative is not None:
            found = self.samples[negative]
            return [(f"samples.{negative}", f"expected a delay >= 0, found {found}")]
        return []

    def sample(self, rng: np.random.Generator, distance: float) -> float:
        """Draw one delay in seconds."""
        return self.samples[rng.integers(len(self.samples))]


_DELAYS = (
    ConstantDelay
    | UniformDelay
    | ExponentialDelay
    | LogNormalDelay
    | DistanceDelay
    | EmpiricalDelay
)


def _by_name(union) -> Mapping[str, type]:
    """The members of a union of models by their ``model:`` name (their ``Literal``)."""
    return MappingProxyType({get_type_hints(c)["model"].__args__[0]: c for c in get_args(union)})


BUILTIN_DELAYS = _by_name(_DELAYS)
"""The delay models shipped with etcsim, which the README's scenario reference documents."""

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


_LOSSES = NoLoss | BernoulliLoss | GilbertElliottLoss | OutageLoss | RangeTableLoss | AcousticLoss
BUILTIN_LOSSES = _by_name(_LOSSES)
"""The loss models shipped with etcsim, which the README's scenario reference documents."""

# --- the registry of channel models -------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ChannelModelEntry:
    """One delay or loss model name of the registry and where it comes from.

    Parameters
    ----------
    family : str
        ``delay`` or ``loss``.
    name : str
        The ``model:`` name.
    origin : str
        ``built-in``, or the plug-in's distribution name and version.
    cls : type or None
        The configuration class; None when the plug-in is broken.
    error : str or None
        Why a broken plug-in is left out, one line naming its entry point; None when it works.
    """

    family: str
    name: str
    origin: str
    cls: type | None = None
    error: str | None = None


class _Family(plugins.Registry):
    """The working models of one family by name: built-in first, plug-ins found on first need.

    Parameters
    ----------
    family : str
        ``delay`` or ``loss``, as in the messages.
    method : str
        The method every model of the family has (``sample``, ``lost``).
    group : str
        The entry-point group of its plug-ins.
    builtins : Mapping of str to type
        The built-in models by name.
    """

    def __init__(self, family: str, method: str, group: str, builtins: Mapping[str, type]):
        super().__init__(builtins)
        self.family, self.method, self.group = family, method, group

    def _discover(self) -> tuple[ChannelModelEntry, ...]:
        entries = [
            ChannelModelEntry(self.family, n, "built-in", c) for n, c in self.builtins.items()
        ]
        names = set(self.builtins)
        for entry_point in metadata.entry_points(group=self.group):
            entry = self._plugin(entry_point, names)
            names |= {entry.name} if entry.error is None else set()
            entries.append(entry)
        return tuple(entries)

    def _value(self, entry: ChannelModelEntry) -> type:
        return entry.cls

    def _plugin(self, entry_point: metadata.EntryPoint, names: set[str]) -> ChannelModelEntry:
        """Load one entry point; `names` are the model names of the family already in use."""
        name, origin, family = entry_point.name, plugins.origin(entry_point), self.family

        def broken(reason: str) -> ChannelModelEntry:
            where = plugins.where(entry_point)
            return ChannelModelEntry(family, name, origin, error=f"{where}: {reason}")

        if name in names:
            return broken(f"expected a new {family} model name, found {name!r}, one in use")
        cls, failure = plugins.load(entry_point)
        if failure is not None:
            return broken(failure)
        if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
            found = getattr(cls, "__qualname__", type(cls).__name__)
            return broken(f"expected a configuration class (a dataclass), found {found}")
        try:
            tag = get_type_hints(cls).get("model")
        # Its annotations are the plug-in's code too: a bad one must not hide the others.
        except Exception as exc:
            return broken(f"{type(exc).__name__} reading the annotations of {cls.__qualname__}")
        if tag != Literal[name]:
            shown = "none" if tag is None else repr(tag).replace("typing.", "")
            return broken(f"expected a field model: Literal[{name!r}], found {shown}")
        if not callable(getattr(cls, self.method, None)):
            return broken(f"expected a {family} model, found a class without {self.method}")
        return ChannelModelEntry(family, name, origin, cls)

    def left_out(self, name: str) -> str | None:
        """Why `name` is not a model of the family: the line of a broken plug-in, else None."""
        if name in self.builtins:
            return None
        broken = [e.error for e in self.entries() if e.error and e.name == name]
        return broken[0] if broken else None


DELAY_MODELS = _Family("delay", "sample", DELAY_GROUP, BUILTIN_DELAYS)
"""The delay models by ``model:`` name: `BUILTIN_DELAYS`, then the working plug-ins."""

LOSS_MODELS = _Family("loss", "lost", LOSS_GROUP, BUILTIN_LOSSES)
"""The loss models by ``model:`` name: `BUILTIN_LOSSES`, then the working plug-ins."""


def channel_model_entries() -> tuple[ChannelModelEntry, ...]:
    """Every delay, then every loss model with its origin, broken plug-ins included."""
    return DELAY_MODELS.entries() + LOSS_MODELS.entries()


def _family_tag(family: _Family) -> Tag:
    return Tag("model", members=lambda: family, left_out=family.left_out)


# The unions are the documented built-in families (the README's reference); the tags look
# plug-ins up when a scenario is validated.
Delay = Annotated[_DELAYS, _family_tag(DELAY_MODELS)]
Loss = Annotated[_LOSSES, _family_tag(LOSS_MODELS)]

# --- configuration ------------------------------------------------------------------------


@config
class LinkSpec:
    """Override of the delay and/or loss model on one directed link (1-based agent ids)."""

    src: int = param(doc="sending agent id (1-based)", ge=1)
    dst: int = param(doc="receiving agent id (1-based)", ge=1)
    delay: Delay | None = param(None, doc="delay model on this link")
    loss: Loss | None = param(None, doc="loss model on this link")


NETWORK_KEYS = ("mac", "phy", "encoding", "sizes", "queue", "energy")
"""The keys of ``channel`` that only a MAC reads (spec 07 §1.4)."""


@config
class ChannelSpec:
    """The network channel: default delay and loss, per-link overrides, receiver policy.

    With ``mac`` other than none (spec 07) the channel is a shared half-duplex medium:
    ``delay`` is then the propagation delay of each link, and ``phy``, ``encoding``,
    ``sizes``, ``queue`` and ``energy`` apply (`etcsim.engine.network`).
    """

    delay: Delay = param(default_factory=ConstantDelay, doc="default delay model")
    loss: Loss = param(default_factory=NoLoss, doc="default loss model")
    links: tuple[LinkSpec, ...] = param((), doc="per-link overrides")
    policy: Literal["apply_newest", "apply_all"] = param(
        "apply_newest",
        doc="receiver policy: drop messages older (by sender seq) than the newest applied "
        "of their sender and kind, "
        "or apply every message in arrival order",
    )
    mac: Mac = param(
        default_factory=NoMac,
        doc="medium access control; none: no network layer (the other network keys inert)",
    )
    phy: PhySpec = param(default_factory=PhySpec, doc="the modem: bit rate, frames, range")
    encoding: EncodingSpec = param(
        default_factory=EncodingSpec, doc="bits of a declared message: header and numbers"
    )
    sizes: dict = param(
        default_factory=dict,
        doc="size of a message kind in bits, header included: {kind: bits}, overriding the "
        "model's declaration",
    )
    queue: QueueSpec = param(default_factory=QueueSpec, doc="the transmit queue of each node")
    energy: EnergySpec = param(default_factory=EnergySpec, doc="modem powers by state")

    @property
    def network(self) -> bool:
        """Whether a MAC is set: the shared medium of spec 07 instead of today's channel."""
        return self.mac.model != "none"

    def omitted_fields(self) -> tuple[str, ...]:
        """The fields `etcsim.scenario.typed.to_data` leaves out: the network keys when no MAC
        is set and each is at its default, so that a scenario without a network resolves to
        the text it had before the network layer (spec 07 §1.4)."""
        if self.network or any(getattr(self, k) != getattr(_DEFAULT, k) for k in NETWORK_KEYS):
            return ()
        return NETWORK_KEYS

    def check(self) -> list[tuple[str, str]]:
        """Each override is of a link between two agents, and of each link at most once;
        ``sizes`` holds integers >= 1.

        Whether the agents exist and the link is an edge of a graph of the scenario is checked
        by the loader, which knows the graphs, and so are the checks that need the model (its
        message kinds, its positions) or the MAC (`etcsim.engine.network.network_problems`).
        """
        for kind, message in check_sizes(self.sizes, {}):
            return [(f"sizes.{kind}", message)]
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


_DEFAULT = ChannelSpec()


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
            reason = self.lost(msg.src, dst, msg.t_sent, dist)
            if reason is not None:
                out.append(Drop(msg, dst, reason))
                continue
            out.append(Delivery(msg, dst, msg.t_sent + self.delay(msg.src, dst, msg.t_sent, dist)))
        return out

    def lost(
        self, src: int, dst: int, t: float, distance: float, on_air_bits: int | None = None
    ) -> str | None:
        """One loss draw on link `src` -> `dst` (0-based) for a transmission at `t`: the loss
        model's name when the message is lost, else None.

        ``range_table`` loses it with probability P(`distance`) and ``acoustic`` with the
        packet error rate of `on_air_bits` at `distance` (spec 07 §7), each with one uniform
        draw; the other models decide as their ``lost`` says.
        """
        link = self._link(src, dst)
        loss = link.loss
        if isinstance(loss, RangeTableLoss):
            lost = link.rng.random() < loss.probability(distance)
        elif isinstance(loss, AcousticLoss):
            phy = self.spec.phy
            p = reception_per(distance, on_air_bits, phy.bit_rate, phy.acoustic, loss.modulation)
            lost = link.rng.random() < p
        else:
            lost = loss.lost(link.rng, t, link.state)
        return loss.model if lost else None

    def delay(self, src: int, dst: int, t: float, distance: float) -> float:
        """One delay draw on link `src` -> `dst` (0-based) for a message sent at `t`, in s."""
        link = self._link(src, dst)
        delay = link.delay.sample(link.rng, distance)
        if not 0.0 <= delay < np.inf:  # a plug-in's; NaN fails too
            raise SchedulingError(
                f"delay model {link.delay.model!r} drew {delay!r} s on link "
                f"{src + 1} -> {dst + 1} at t={t!r} s; expected a finite delay >= 0"
            )
        return delay
