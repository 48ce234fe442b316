"""Message declarations of the shipped models (spec 07 §2.2): NET-SZ-1 and NET-SZ-2."""

import pytest

from etcsim import cli
from etcsim.mechanisms import MECHANISMS
from etcsim.network.phy import airtime
from etcsim.network.sizes import EncodingSpec, message_bits
from tests.conftest import SCENARIOS, scenario

# (scenario, kind, B in bits) of spec 07 §2.2's table with the shipped files' dimensions.
TABLE = [
    ("rendezvous", "state", 128),
    ("consensus_six_agents", "state", 192),
    ("three_vehicles", "state", 96),
    ("seyboth_average", "state", 96),
    ("cpf_delay", "gamma", 96),
    ("cpf_delay_coordination", "gamma", 96),
    ("slap_sim1_a", "report", 256),
    ("slap_sim2_a", "report", 288),
    ("slap_sim1_a", "command", 480),
    ("dec_2d_3", "dekf", 512),
    ("dec_3d_3", "dekf", 928),
    ("dec_2d_3", "coord", 128),
    ("dec_2d_3_etc", "coord", 96),
    ("dec_coordination_2d", "coord", 128),
]
# The shipped dec_coordination_2d runs the oracle network, which sends nothing.
OVERRIDES = {"dec_coordination_2d": ("dec.coordination.mode=periodic",)}


def declared(name: str, *overrides: str):
    s = scenario(name, *overrides)
    return s, MECHANISMS[s.model].messages(s)


@pytest.mark.parametrize(("name", "kind", "bits"), TABLE, ids=[f"{n}-{k}" for n, k, _ in TABLE])
def test_declared_sizes_are_the_table(name, kind, bits):
    """NET-SZ-1: B = 64 + 32 n from each model's declaration."""
    _, kinds = declared(name, *OVERRIDES.get(name, ()))
    assert message_bits(kind, kinds, EncodingSpec(), {}, None) == bits


def test_ranging_declares_no_messages():
    assert declared("ranging_example1")[1] == {}


def test_periods_senders_and_keys():
    """§2.2's last paragraph: periodic kinds carry their period; the fusion centre sends one
    command key per tracker, the trackers the reports."""
    assert declared("cpf_delay")[1]["gamma"].period is None
    assert declared("cpf_delay_tdma_periodic")[1]["gamma"].period == 1.0
    assert declared("consensus_six_agents_periodic")[1]["state"].period == 0.01
    _, slap = declared("slap_sim2_a")
    assert slap["report"].senders == (0, 1) and slap["report"].keys == 1
    assert (slap["command"].senders, slap["command"].keys) == ((2,), 2)
    assert slap["report"].period == slap["command"].period == 2.0
    _, dec = declared("dec_2d_3")
    assert (dec["dekf"].period, dec["dekf"].min_interval, dec["coord"].period) == (2.0, 2.0, 0.1)
    _, etc = declared("dec_2d_3_etc")
    assert (etc["dekf"].period, etc["dekf"].min_interval, etc["coord"].period) == (None, 2.0, None)


def test_continuous_laws_send_nothing():
    assert declared("consensus_six_agents_continuous")[1] == {}
    assert declared("dec_coordination_2d")[1] == {}
    assert declared("cpf_delay", "cpf.comm.mode=continuous")[1] == {}


def test_a_size_override_wins_and_pads_to_one_frame():
    """NET-SZ-2: ``sizes: {gamma: 200}`` is 200 bits, one padded 256-bit FSK80 frame, 3.5 s."""
    s, kinds = declared("cpf_delay_tdma", "channel.sizes={gamma: 200}")
    bits = message_bits("gamma", kinds, s.channel.encoding, s.channel.sizes, None)
    assert bits == 200
    assert airtime(bits, s.channel.phy) == pytest.approx(3.5, rel=1e-12)
    gamma = MECHANISMS["cpf"].info(s)["network"]["kinds"]["gamma"]
    assert (gamma["bits"], gamma["on_air_bits"]) == (200, 256)


def test_an_unknown_kind_in_sizes_is_refused(capsys):
    """NET-SZ-2: a kind the model does not declare, one line, exit status 2."""
    path = SCENARIOS / "cpf_delay_tdma.yaml"
    assert cli.main(["validate", str(path), "--set", "channel.sizes={gama: 200}"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err == (
        f"error: {path}: channel.sizes.gama: expected one of the model's message kinds gamma, "
        "found 'gama'"
    )


def test_a_kind_that_does_not_fit_the_slot_is_refused(capsys):
    """§13 ``channel.mac.slot``: the message names the kind and the smallest slot."""
    path = SCENARIOS / "cpf_delay_tdma.yaml"
    assert cli.main(["validate", str(path), "--set", "channel.mac.slot=3.8"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith(f"error: {path}: channel.mac.slot: ")
    assert "'gamma' needs 3.5 s (a slot of at least 3.9 s)" in err
