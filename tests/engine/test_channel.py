"""Channel statistics against their models, per-link overrides and stream independence;
the empirical delay; the delay and loss families open to plug-ins."""

from importlib import metadata
from typing import Literal

import numpy as np
import pytest

from etcsim import cli
from etcsim.config import config, param
from etcsim.engine import channel
from etcsim.engine.channel import (
    BUILTIN_DELAYS,
    DELAY_MODELS,
    BernoulliLoss,
    Channel,
    ChannelSpec,
    ConstantDelay,
    Delivery,
    DistanceDelay,
    Drop,
    EmpiricalDelay,
    ExponentialDelay,
    GilbertElliottLoss,
    LinkSpec,
    LogNormalDelay,
    Message,
    OutageLoss,
    UniformDelay,
)
from etcsim.errors import ScenarioError, SchedulingError
from etcsim.scenario.typed import build
from tests.conftest import SCENARIOS

N_MESSAGES = 20000


def _send_many(spec, n=N_MESSAGES, receivers=(1,), dt=0.01, seed=7):
    channel = Channel(spec, np.random.SeedSequence(seed))
    out = []
    for k in range(n):
        msg = Message(0, k + 1, k * dt, "state", np.zeros(1), 64)
        out.extend(channel.transmit(msg, list(receivers), [0.0] * len(receivers)))
    return out


def _delays(outcomes):
    return np.array([o.t_recv - o.msg.t_sent for o in outcomes if isinstance(o, Delivery)])


@pytest.mark.parametrize(
    ("delay", "mean", "std", "support"),
    [
        (ConstantDelay(value=0.2), 0.2, 0.0, (0.2, 0.2)),
        (UniformDelay(low=0.1, high=0.5), 0.3, 0.4 / np.sqrt(12), (0.1, 0.5)),
        (ExponentialDelay(mean=0.05, offset=0.01), 0.06, 0.05, (0.01, np.inf)),
        (
            LogNormalDelay(mu=-3.0, sigma=0.5),
            np.exp(-3.0 + 0.125),
            np.sqrt((np.exp(0.25) - 1) * np.exp(-6.0 + 0.25)),
            (0.0, np.inf),
        ),
    ],
    ids=["constant", "uniform", "exponential", "lognormal"],
)
def test_mean_delay_matches_model(delay, mean, std, support):
    """Sample mean within 4 standard errors of the model mean; every sample in the model's
    support (the offset of the exponential, the bounds of the uniform)."""
    d = _delays(_send_many(ChannelSpec(delay=delay)))
    assert d.size == N_MESSAGES
    assert abs(d.mean() - mean) <= 4 * std / np.sqrt(d.size) + 1e-12
    low, high = support  # to the rounding of t_recv - t_sent
    assert low - 1e-12 <= d.min() and d.max() <= high + 1e-12
    assert d.min() > 0.0  # the lognormal's support is open at 0


def test_distance_delay_is_distance_over_speed():
    channel = Channel(
        ChannelSpec(delay=DistanceDelay(speed=1500.0, offset=0.01)), np.random.SeedSequence(0)
    )
    msg = Message(0, 1, 2.0, "state", np.zeros(1), 64)
    (out,) = channel.transmit(msg, [1], [3000.0])
    assert out.t_recv == pytest.approx(2.0 + 0.01 + 2.0, abs=1e-12)


def test_bernoulli_loss_rate():
    out = _send_many(ChannelSpec(loss=BernoulliLoss(p=0.2)))
    rate = np.mean([isinstance(o, Drop) for o in out])
    assert abs(rate - 0.2) <= 4 * np.sqrt(0.2 * 0.8 / N_MESSAGES)


def _bursts(lost):
    lengths, run = [], 0
    for flag in lost:
        if flag:
            run += 1
        elif run:
            lengths.append(run)
            run = 0
    return np.array(lengths)


def test_gilbert_elliott_loss_rate_and_burst_length():
    """Stationary loss rate p_gb / (p_gb + p_bg) and mean burst 1 / p_bg (loss_bad = 1)."""
    loss = GilbertElliottLoss(p_good_bad=0.05, p_bad_good=0.25)
    lost = [isinstance(o, Drop) for o in _send_many(ChannelSpec(loss=loss), n=60000)]
    assert abs(np.mean(lost) - 0.05 / 0.30) < 0.02
    bursts = _bursts(lost)
    # Geometric burst lengths with mean 4 and standard deviation sqrt(0.75) / 0.25.
    assert abs(bursts.mean() - 4.0) <= 4 * (np.sqrt(0.75) / 0.25) / np.sqrt(bursts.size)


def test_outage_drops_exactly_inside_windows():
    out = _send_many(ChannelSpec(loss=OutageLoss(windows=((1.0, 2.0),))), n=300)
    dropped = [o.msg.t_sent for o in out if isinstance(o, Drop)]
    assert len(dropped) == 100 and min(dropped) == pytest.approx(1.0) and max(dropped) < 2.0
    assert all(o.reason == "outage" for o in out if isinstance(o, Drop))


def test_per_link_override_applies_only_to_its_link():
    spec = ChannelSpec(
        delay=ConstantDelay(value=0.1),
        links=(LinkSpec(src=1, dst=3, delay=ConstantDelay(value=0.7)),),
    )
    out = _send_many(spec, n=3, receivers=(1, 2))
    delays = {(o.dst): o.t_recv - o.msg.t_sent for o in out}
    assert delays == pytest.approx({1: 0.1, 2: 0.7})


def test_link_stream_does_not_depend_on_other_links():
    """Each link draws from its own SeedSequence: adding a receiver changes nothing on link 0->1."""
    spec = ChannelSpec(delay=UniformDelay(low=0.0, high=1.0), loss=BernoulliLoss(p=0.3))
    alone = [o for o in _send_many(spec, n=200, receivers=(1,))]
    shared = [o for o in _send_many(spec, n=200, receivers=(2, 1)) if o.dst == 1]
    assert [type(o) for o in alone] == [type(o) for o in shared]
    np.testing.assert_array_equal(_delays(alone), _delays(shared))
    other_seed = _send_many(spec, n=200, receivers=(1,), seed=8)
    assert not np.array_equal(_delays(alone)[:50], _delays(other_seed)[:50])


# --- the empirical delay --------------------------------------------------------------------

MEASURED = (0.0, 0.012, 0.05, 0.05, 0.31)


def test_empirical_delay_draws_each_sample_with_probability_one_over_their_count():
    """Only listed values come out, each value v with frequency (count of v) / 5 within
    4 binomial standard deviations; 0.05, listed twice, twice as often."""
    # Sent at t = 0, so t_recv - t_sent is the drawn delay exactly.
    d = _delays(_send_many(ChannelSpec(delay=EmpiricalDelay(samples=MEASURED)), dt=0.0))
    assert d.size == N_MESSAGES
    values, counts = np.unique(d, return_counts=True)
    np.testing.assert_array_equal(values, sorted(set(MEASURED)))
    p = np.array([MEASURED.count(v) for v in values]) / len(MEASURED)
    assert np.all(np.abs(counts - N_MESSAGES * p) <= 4 * np.sqrt(N_MESSAGES * p * (1 - p)))


def test_empirical_delay_is_reproducible_and_drawn_from_the_link_stream():
    """The same seed gives the same delays; another seed others; a second receiver leaves the
    draws of link 0 -> 1 as they were."""
    spec = ChannelSpec(delay=EmpiricalDelay(samples=MEASURED), loss=BernoulliLoss(p=0.2))
    alone = _send_many(spec, n=500)
    np.testing.assert_array_equal(_delays(alone), _delays(_send_many(spec, n=500)))
    assert not np.array_equal(_delays(alone), _delays(_send_many(spec, n=500, seed=8)))
    shared = [o for o in _send_many(spec, n=500, receivers=(2, 1)) if o.dst == 1]
    assert [type(o) for o in alone] == [type(o) for o in shared]
    np.testing.assert_array_equal(_delays(alone), _delays(shared))


@pytest.mark.parametrize(
    ("samples", "message"),
    [
        ("[]", "channel.delay.samples: expected 1 to 1000000 delays, found 0"),
        ("[0.1, -0.02]", "channel.delay.samples.1: expected a delay >= 0, found -0.02"),
        ("[0.1, .inf]", "channel.delay.samples.1: expected a finite number, found inf"),
        ("[0.1, .nan]", "channel.delay.samples.1: expected a finite number, found nan"),
        ("[0.1, fast]", "channel.delay.samples.1: expected a number, found str 'fast'"),
        ("0.1", "channel.delay.samples: expected a list of a number, found float 0.1"),
    ],
    ids=["empty", "negative", "infinite", "nan", "string", "scalar"],
)
def test_bad_samples_are_one_line_naming_the_key(capsys, samples, message):
    """`etcsim validate`: exit status 2 and one line naming the entry."""
    path = SCENARIOS / "rendezvous.yaml"
    override = f"channel.delay={{model: empirical, samples: {samples}}}"
    assert cli.main(["validate", str(path), "--set", override]) == 2
    assert capsys.readouterr().err.splitlines() == [f"error: {path}: {message}"]


def test_empirical_delay_takes_at_most_a_million_samples():
    data = {"delay": {"model": "empirical", "samples": [0.0] * 1_000_001}}
    with pytest.raises(ScenarioError, match=r"channel\.delay\.samples: expected 1 to 1000000"):
        build(ChannelSpec, data, "f.yaml", "channel")
    data["delay"]["samples"].pop()
    assert len(build(ChannelSpec, data, "f.yaml", "channel").delay.samples) == 1_000_000


# --- families open to plug-ins ------------------------------------------------------------


@config
class TriangleDelay:
    """Delay ~ Triangular(0, mode, high) seconds: a plug-in delay model for these tests."""

    model: Literal["triangle"] = param("triangle", doc="delay model: triangular")
    high: float = param(doc="largest delay, in s", gt=0.0)

    def sample(self, rng: np.random.Generator, distance: float) -> float:
        """Draw one delay in seconds."""
        return float(rng.triangular(0.0, self.high / 2, self.high))


@config
class NegativeDelay:
    """A plug-in delay model that breaks its contract: a negative delay."""

    model: Literal["negative"] = param("negative", doc="delay model: broken")

    def sample(self, rng: np.random.Generator, distance: float) -> float:
        """Draw one delay in seconds."""
        return -1.0


@pytest.fixture
def plugins(monkeypatch):
    """`DELAY_MODELS` rediscovered with three entry points of ``etcsim.delays`` (no
    distribution): two working models and one that is not a configuration class."""
    here = "tests.engine.test_channel"
    points = [
        metadata.EntryPoint("triangle", f"{here}:TriangleDelay", channel.DELAY_GROUP),
        metadata.EntryPoint("negative", f"{here}:NegativeDelay", channel.DELAY_GROUP),
        metadata.EntryPoint("function", f"{here}:_send_many", channel.DELAY_GROUP),
    ]

    def entry_points(group):
        return points if group == channel.DELAY_GROUP else []

    monkeypatch.setattr(channel.metadata, "entry_points", entry_points)
    monkeypatch.setattr(DELAY_MODELS, "_entries", None)
    monkeypatch.setattr(DELAY_MODELS, "_working", {})


def test_a_plugin_delay_is_found_validated_and_drawn(plugins):
    """The registry lists it after the built-in models; the schema checks its fields; the
    channel draws from it on the link's stream."""
    assert list(DELAY_MODELS) == [*BUILTIN_DELAYS, "triangle", "negative"]
    spec = build(ChannelSpec, {"delay": {"model": "triangle", "high": 0.2}}, "f.yaml")
    assert spec.delay == TriangleDelay(high=0.2)
    d = _delays(_send_many(spec, n=2000))
    assert 0.0 <= d.min() and d.max() <= 0.2 and abs(d.mean() - 0.1) < 4 * 0.041 / np.sqrt(2000)
    with pytest.raises(ScenarioError, match=r"channel\.delay\.high: expected a value > 0\.0"):
        build(ChannelSpec, {"delay": {"model": "triangle", "high": 0}}, "f.yaml", "channel")
    default = build(ChannelSpec, {"delay": {"value": 0.1}}, "f.yaml", "channel")
    assert default.delay == ConstantDelay(value=0.1)


def test_a_broken_plugin_delay_says_why_in_the_error(plugins):
    (entry,) = [e for e in channel.channel_model_entries() if e.name == "function"]
    assert entry.family == "delay" and entry.cls is None
    assert entry.error == (
        f"plug-in 'function = {__name__}:_send_many' (unknown distribution): "
        "expected a configuration class (a dataclass), found _send_many"
    )
    with pytest.raises(ScenarioError) as caught:
        build(ChannelSpec, {"delay": {"model": "function"}}, "f.yaml", "channel")
    assert str(caught.value) == (
        f"error: f.yaml: channel.delay.model: expected one of {', '.join(BUILTIN_DELAYS)}, "
        f"triangle, negative, found 'function' ({entry.error})"
    )


def test_a_negative_plugin_delay_stops_the_run_naming_model_and_link(plugins):
    spec = build(ChannelSpec, {"delay": {"model": "negative"}}, "f.yaml")
    with pytest.raises(
        SchedulingError, match=r"delay model 'negative' drew -1\.0 s on link 1 -> 2"
    ):
        _send_many(spec, n=1)


def test_built_in_models_need_no_discovery(monkeypatch):
    """Validating a scenario on built-in channel models reads no entry point."""

    def entry_points(group):
        raise AssertionError(f"looked up {group}")

    monkeypatch.setattr(channel.metadata, "entry_points", entry_points)
    monkeypatch.setattr(DELAY_MODELS, "_entries", None)
    monkeypatch.setattr(channel.LOSS_MODELS, "_entries", None)
    data = {
        "delay": {"model": "empirical", "samples": [0.1]},
        "loss": {"model": "bernoulli", "p": 0.1},
    }
    assert build(ChannelSpec, data, "f.yaml").delay == EmpiricalDelay(samples=(0.1,))
