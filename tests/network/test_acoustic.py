"""The acoustic link budget (spec 07 §7.2): the worked numbers NET-PHY-1..5 and NET-CAP-1."""

import math

import numpy as np
import pytest

from etcsim.errors import ScenarioError
from etcsim.network import ber, noise_psd, per, thorp, transmission_loss
from etcsim.network.acoustic import (
    AcousticLoss,
    AcousticSpec,
    ConstantNoise,
    WenzNoise,
    ebn0_from_snr,
    noise_level,
    received_level,
    reception_per,
    sir_db,
    snr_db,
)
from etcsim.scenario.typed import build

REL = 1e-4  # the spec's stated tolerance


def close(value: float, stated: str) -> bool:
    """Whether `value` matches the spec's `stated` number to 1e-4 relative, or to half a unit
    of its last printed digit where it is printed with fewer digits."""
    mantissa = stated.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(stated.lower().split("e")[1]) if "e" in stated.lower() else 0
    half_unit = 0.5 * 10.0 ** (exponent - decimals)
    target = float(stated)
    return abs(value - target) <= max(REL * abs(target), half_unit)


# §7.2's table: f = 25 kHz, B_w = 5 kHz, SL = 185 dB, k = 1.5, Wenz s = 0.5, w = 5.
LINK = AcousticSpec(frequency=25.0, bandwidth=5000.0, source_level=185.0)


def test_net_phy_1_thorp_absorption():
    """NET-PHY-1: alpha(10) = 1.18703 and alpha(25) = 6.10481 dB/km."""
    assert thorp(10.0) == pytest.approx(1.18703, rel=REL)
    assert thorp(25.0) == pytest.approx(6.10481, rel=REL)
    assert thorp(10.0) == pytest.approx(0.108911 + 1.047619 + 0.0275 + 0.003, rel=1e-6)


@pytest.mark.parametrize(
    ("d", "f", "tl"),
    [
        (1000.0, 10.0, 46.187),
        (3000.0, 10.0, 55.718),
        (1000.0, 25.0, 51.105),
        (3000.0, 25.0, 70.471),
    ],
)
def test_net_phy_2_transmission_loss(d, f, tl):
    """NET-PHY-2: TL(d, f) with practical spreading k = 1.5."""
    assert transmission_loss(d, f, 1.5) == pytest.approx(tl, rel=REL)


def test_net_phy_3_wenz_noise_spectra():
    """NET-PHY-3: N(25) = 38.548 dB (its four parts), N(10) = 46.090 dB."""
    assert noise_psd(25.0, 0.5, 5.0) == pytest.approx(38.548, rel=REL)
    assert noise_psd(10.0, 0.5, 5.0) == pytest.approx(46.090, rel=REL)
    lf = math.log10(25.0)
    parts = [
        17 - 30 * lf,
        40 + 26 * lf - 60 * math.log10(25.03),
        50 + 7.5 * math.sqrt(5) + 20 * lf - 40 * math.log10(25.4),
        -15 + 20 * lf,
    ]
    assert parts == pytest.approx([-24.938, -7.561, 38.536, 12.959], abs=5e-4)


def test_net_phy_4_noise_level_over_the_band():
    """NET-PHY-4: NL = N(25) + 10 log10(5000) = 75.5378 dB."""
    assert noise_level(LINK) == pytest.approx(75.5378, rel=REL)
    constant = AcousticSpec(
        frequency=25.0, bandwidth=5000.0, source_level=185.0, noise=ConstantNoise(psd=40.0)
    )
    assert noise_level(constant) == pytest.approx(40.0 + 10 * math.log10(5000.0), rel=1e-12)


# (modulation, R, W, d, TL, SNR, Eb/N0, BER, PER) of the worked table of §7.2.
WORKED = [
    ("bpsk", 5000.0, 512, 5000.0, "86.0086", "23.4536", "23.4536", "1.21e-98", "6e-96"),
    ("bpsk", 5000.0, 512, 7000.0, "100.4101", "9.0521", "9.0521", "3.0387e-5", "0.01544"),
    ("bpsk", 5000.0, 512, 7500.0, "103.9120", "5.5503", "5.5503", "3.6883e-3", "0.84922"),
    ("bfsk", 80.0, 256, 9000.0, "114.2569", "-4.7947", "13.1641", "1.5828e-5", "0.00404"),
    ("bfsk", 80.0, 256, 9500.0, "117.6615", "-8.1993", "9.7595", "4.4103e-3", "0.67746"),
    ("bfsk", 80.0, 256, 10000.0, "121.0481", "-11.5858", "6.3730", "5.7144e-2", "1.00000"),
]


@pytest.mark.parametrize("row", WORKED, ids=[f"{r[0]}-{r[3] / 1000:g}km" for r in WORKED])
def test_net_phy_4_the_worked_link_table(row):
    """NET-PHY-4: TL, SNR, Eb/N0, BER and PER of each row, to 1e-4 relative (or the digits
    printed)."""
    modulation, rate, bits, d, tl, snr, eb, bit_error, packet_error = row
    got_tl = transmission_loss(d, LINK.frequency, LINK.spreading)
    got_snr = snr_db(d, LINK)
    got_eb = ebn0_from_snr(got_snr, LINK.bandwidth, rate)
    got_ber = ber(got_eb, modulation)
    got_per = per(got_ber, bits)
    assert close(got_tl, tl) and close(got_snr, snr) and close(got_eb, eb)
    assert close(got_ber, bit_error) and close(got_per, packet_error)
    assert reception_per(d, bits, rate, LINK, modulation) == got_per


def test_net_phy_5_losses_at_7_5_km_follow_the_per():
    """NET-PHY-5: 20 000 receptions at 7.5 km (BPSK row) lose 0.84922 +- 0.0127 (5 sigma)."""
    p = reception_per(7500.0, 512, 5000.0, LINK, "bpsk")
    lost = np.random.default_rng(20070).random(20_000) < p
    assert abs(lost.mean() - 0.84922) <= 0.0127


def test_net_cap_1_received_levels_of_the_capture_case():
    """NET-CAP-1: RL_A - RL_C = 51.1048 - 30.6105 = 20.4943 dB (100 m against 1000 m)."""
    rl_a, rl_c = received_level(100.0, LINK), received_level(1000.0, LINK)
    assert 185.0 - rl_a == pytest.approx(30.6105, rel=REL)
    assert rl_a - rl_c == pytest.approx(20.4943, rel=REL)
    assert sir_db(rl_a, [rl_c]) == pytest.approx(20.4943, rel=REL)
    assert sir_db(rl_c, [rl_a]) == pytest.approx(-20.4943, rel=REL)


def test_sir_sums_the_interferers_powers():
    assert sir_db(100.0, [90.0, 90.0]) == pytest.approx(10.0 - 10 * math.log10(2), rel=1e-12)
    assert sir_db(100.0, []) == math.inf


def test_per_is_exact_at_small_error_rates_and_clamped_at_the_ends():
    """PER is -expm1(W log1p(-BER)): no cancellation at BER = 1e-12."""
    assert per(1e-12, 512) == pytest.approx(512e-12, rel=1e-9)
    assert per(0.0, 512) == 0.0 and per(1.0, 512) == 1.0 and per(0.3, 0) == 0.0
    with pytest.raises(ValueError, match="ber"):
        per(1.5, 8)


def test_ber_of_each_modulation_at_0_db():
    """At Eb/N0 = 1: bpsk 0.5 erfc(1), bfsk 0.5 exp(-0.5)."""
    assert ber(0.0, "bpsk") == pytest.approx(0.5 * math.erfc(1.0), rel=1e-12)
    assert ber(0.0, "bfsk") == pytest.approx(0.5 * math.exp(-0.5), rel=1e-12)
    with pytest.raises(ValueError, match="one of bpsk, bfsk, found 'qpsk'"):
        ber(0.0, "qpsk")


def test_distances_below_the_reference_metre_count_as_one_metre():
    assert transmission_loss(0.0, 25.0, 1.5) == transmission_loss(1.0, 25.0, 1.5)
    with pytest.raises(ValueError, match="d_m"):
        transmission_loss(-1.0, 25.0, 1.5)


def test_the_loader_builds_the_noise_union():
    data = {"frequency": 25.0, "bandwidth": 5000.0, "source_level": 185.0}
    assert build(AcousticSpec, data, "f.yaml").noise == WenzNoise()
    data["noise"] = {"model": "constant", "psd": 50.0}
    assert build(AcousticSpec, data, "f.yaml").noise == ConstantNoise(psd=50.0)
    data["noise"] = {"model": "pink"}
    with pytest.raises(ScenarioError, match=r"noise\.model: expected one of wenz, constant"):
        build(AcousticSpec, data, "f.yaml", "channel.phy.acoustic")


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"frequency": 0.0}, "frequency"),
        ({"frequency": 1000.5}, "frequency"),
        ({"bandwidth": 0.0}, "bandwidth"),
        ({"spreading": 0.9}, "spreading"),
        ({"spreading": 2.1}, "spreading"),
        ({"noise": {"shipping": 1.5}}, "noise.shipping"),
        ({"noise": {"wind": -1.0}}, "noise.wind"),
    ],
    ids=lambda v: v if isinstance(v, str) else None,
)
def test_bad_acoustic_values_are_refused_naming_the_key(change, key):
    data = {"frequency": 25.0, "bandwidth": 5000.0, "source_level": 185.0, **change}
    with pytest.raises(ScenarioError, match=rf"channel\.phy\.acoustic\.{key}: expected a value"):
        build(AcousticSpec, data, "f.yaml", "channel.phy.acoustic")


def test_a_source_level_must_be_finite():
    data = {"frequency": 25.0, "bandwidth": 5000.0, "source_level": float("inf")}
    with pytest.raises(ScenarioError, match="source_level: expected a finite number"):
        build(AcousticSpec, data, "f.yaml", "channel.phy.acoustic")


def test_the_acoustic_loss_model_names_its_modulation():
    assert (
        build(AcousticLoss, {"model": "acoustic", "modulation": "bfsk"}, "f").modulation == "bfsk"
    )
    with pytest.raises(ScenarioError, match=r"modulation: expected one of 'bpsk', 'bfsk'"):
        build(AcousticLoss, {"model": "acoustic", "modulation": "qam"}, "f")
