"""Channel statistics against their models, per-link overrides and stream independence."""

import numpy as np
import pytest

from etcsim.engine.channel import (
    BernoulliLoss,
    Channel,
    ChannelSpec,
    ConstantDelay,
    Delivery,
    DistanceDelay,
    Drop,
    ExponentialDelay,
    GilbertElliottLoss,
    LinkSpec,
    LogNormalDelay,
    Message,
    OutageLoss,
    UniformDelay,
)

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
    ("delay", "mean", "std"),
    [
        (ConstantDelay(value=0.2), 0.2, 0.0),
        (UniformDelay(low=0.1, high=0.5), 0.3, 0.4 / np.sqrt(12)),
        (ExponentialDelay(mean=0.05, offset=0.01), 0.06, 0.05),
        (
            LogNormalDelay(mu=-3.0, sigma=0.5),
            np.exp(-3.0 + 0.125),
            np.sqrt((np.exp(0.25) - 1) * np.exp(-6.0 + 0.25)),
        ),
    ],
    ids=["constant", "uniform", "exponential", "lognormal"],
)
def test_mean_delay_matches_model(delay, mean, std):
    """Sample mean within 4 standard errors of the model mean."""
    d = _delays(_send_many(ChannelSpec(delay=delay)))
    assert d.size == N_MESSAGES
    assert abs(d.mean() - mean) <= 4 * std / np.sqrt(d.size) + 1e-12
    assert d.min() >= 0.0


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
