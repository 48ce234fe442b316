"""Framing and airtime (spec 07 §3): padding, frame counts, the two reference profiles."""

import pytest

from etcsim.errors import ScenarioError
from etcsim.network.phy import (
    PROFILES,
    FrameSpec,
    PhySpec,
    airtime,
    check_phy,
    frame_count,
    frame_payloads,
    frames_problem,
    on_air_bits,
)
from etcsim.scenario.typed import build

FSK80, PSK520 = PROFILES["fsk80"], PROFILES["psk520"]


def test_net_air_1_fsk80_pads_96_bits_to_one_256_bit_frame():
    """NET-AIR-1: B = 96 in FSK80: one frame, W = 256, T_air = 0.3 + 3.2 = 3.5 s."""
    assert frame_count(96, FSK80.frame) == 1
    assert on_air_bits(96, FSK80.frame) == 256
    assert airtime(96, FSK80) == pytest.approx(3.5, abs=1e-12)


def test_net_air_2_psk520_three_full_frames_is_the_micro_modem_signal():
    """NET-AIR-2: three full 512-bit frames: 0.3 + 1536/520 = 3.253846 s."""
    assert frame_payloads(1536, PSK520.frame) == (512, 512, 512)
    assert airtime(1536, PSK520) == pytest.approx(0.3 + 1536 / 520, rel=1e-12)
    assert airtime(1536, PSK520) == pytest.approx(3.253846, abs=5e-7)


def test_net_air_3_overhead_and_padding_per_frame():
    """NET-AIR-3: F=100, o=16, m=64, B=230: frames 100, 100, 30 -> 116 + 116 + 64 = 296."""
    frame = FrameSpec(max_payload_bits=100, overhead_bits=16, min_bits=64)
    assert frame_payloads(230, frame) == (100, 100, 30)
    assert on_air_bits(230, frame) == 296
    assert on_air_bits(230, frame) == sum(max(p + 16, 64) for p in frame_payloads(230, frame))


# (B, FSK80 airtime or None when refused, PSK520 airtime) of the §2.2 table.
TABLE = [
    (128, 3.5, 1.284615),
    (192, 3.5, 1.284615),
    (96, 3.5, 1.284615),
    (512, None, 1.284615),
    (928, None, 2.269231),
    (256, 3.5, 1.284615),
    (288, None, 1.284615),
    (480, None, 1.284615),
]


@pytest.mark.parametrize(("bits", "fsk", "psk"), TABLE, ids=[str(r[0]) for r in TABLE])
def test_the_airtime_columns_of_the_size_table(bits, fsk, psk):
    """§2.2: airtimes to the table's six digits; 'refused' is more frames than FSK80's one."""
    assert airtime(bits, PSK520) == pytest.approx(psk, abs=5e-7)
    assert frames_problem("k", bits, PSK520.frame) is None
    if fsk is None:
        assert frames_problem("k", bits, FSK80.frame) is not None
    else:
        assert frames_problem("k", bits, FSK80.frame) is None
        assert airtime(bits, FSK80) == pytest.approx(fsk, abs=1e-12)


def test_the_profiles_airtimes_by_frame_count():
    """§3.3: PSK520 1.284615 s (1 frame), 2.269231 s (2), 3.253846 s (3)."""
    got = [airtime(512 * n, PSK520) for n in (1, 2, 3)]
    assert got == pytest.approx([1.284615, 2.269231, 3.253846], abs=5e-7)


def test_a_message_over_the_frame_limit_is_refused_with_the_spec_message():
    """§13: `expected 'dekf' (512 bits) in at most 1 frame of 256 bits, found 2 frames`."""
    assert frames_problem("dekf", 512, FSK80.frame) == (
        "expected 'dekf' (512 bits) in at most 1 frame of 256 bits, found 2 frames"
    )
    assert frames_problem("dekf", 2000, PSK520.frame) == (
        "expected 'dekf' (2000 bits) in at most 3 frames of 512 bits, found 4 frames"
    )


def test_without_a_frame_size_a_message_is_one_frame_of_any_size():
    frame = FrameSpec(overhead_bits=8)
    assert frame_payloads(10_000, frame) == (10_000,)
    assert on_air_bits(10_000, frame) == 10_008
    assert on_air_bits(0, FrameSpec(min_bits=32)) == 32  # an empty message is one padded frame


def test_airtime_needs_a_bit_rate():
    with pytest.raises(ValueError, match="bit_rate"):
        airtime(96, PhySpec())


def test_a_mac_needs_a_bit_rate():
    """§13: `expected channel.phy.bit_rate with channel.mac tdma, found none`."""
    message = "expected channel.phy.bit_rate with channel.mac tdma, found none"
    assert check_phy(None, "tdma") == [("phy.bit_rate", message)]
    assert check_phy(PhySpec(), "tdma") == [("phy.bit_rate", message)]
    assert check_phy(FSK80, "tdma") == []
    assert check_phy(None, "none") == []


def test_capture_needs_the_acoustic_link():
    """§13: `expected channel.phy.acoustic for capture, found none`."""
    with pytest.raises(
        ScenarioError,
        match=r"channel\.phy\.capture: expected channel\.phy\.acoustic for capture, found none$",
    ):
        build(PhySpec, {"bit_rate": 80.0, "capture": 10.0}, "f.yaml", "channel.phy")


def test_the_loader_builds_the_profile_from_yaml():
    data = {
        "bit_rate": 80.0,
        "preamble": 0.3,
        "frame": {"max_payload_bits": 256, "min_bits": 256, "max_frames": 1},
    }
    phy = build(PhySpec, data, "f.yaml", "channel.phy")
    assert phy == FSK80
    assert phy.range_max is None and phy.decode_time == 0.0  # None: unlimited


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"bit_rate": 0.0}, "bit_rate"),
        ({"preamble": -0.1}, "preamble"),
        ({"decode_time": -1.0}, "decode_time"),
        ({"range_max": 0.0}, "range_max"),
        ({"capture": 0.0}, "capture"),
        ({"frame": {"max_payload_bits": 0}}, "frame.max_payload_bits"),
        ({"frame": {"overhead_bits": -1}}, "frame.overhead_bits"),
        ({"frame": {"min_bits": -1}}, "frame.min_bits"),
        ({"frame": {"max_frames": 0}}, "frame.max_frames"),
    ],
    ids=lambda v: v if isinstance(v, str) else None,
)
def test_bad_phy_values_are_refused_naming_the_key(data, key):
    with pytest.raises(ScenarioError, match=rf"channel\.phy\.{key}: expected a value"):
        build(PhySpec, data, "f.yaml", "channel.phy")
