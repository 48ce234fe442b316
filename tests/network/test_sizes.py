"""Message sizes (spec 07 §2): the three cases of B, the §2.2 table, `channel.sizes` checks."""

import pytest

from etcsim.errors import ScenarioError
from etcsim.network import MessageSpec
from etcsim.network.phy import PROFILES, airtime
from etcsim.network.sizes import EncodingSpec, check_sizes, message_bits
from etcsim.scenario.typed import build

DEFAULT = EncodingSpec()

# (model kind, payload numbers, B) of the table of spec 07 §2.2 with h = 64, b_n = 32.
TABLE = [
    ("rendezvous state", 2, 128),
    ("consensus state n=4", 4, 192),
    ("consensus state n=1", 1, 96),
    ("cpf gamma", 1, 96),
    ("dec 2-D dekf", 4 + 4 * 5 // 2, 512),
    ("dec 3-D dekf", 6 + 21, 928),
    ("coord periodic", 2, 128),
    ("coord etc", 1, 96),
    ("slap report M=1", 5 + 1, 256),
    ("slap report M=2", 5 + 2, 288),
    ("slap command N=6", 1 + 2 * 6, 480),
]


@pytest.mark.parametrize(("numbers", "bits"), [r[1:] for r in TABLE], ids=[r[0] for r in TABLE])
def test_net_sz_1_a_declared_kind_is_header_plus_numbers(numbers, bits):
    """NET-SZ-1: B = h + n b_n reproduces the B column of the §2.2 table."""
    declared = {"k": MessageSpec(numbers)}
    assert message_bits("k", declared, DEFAULT, {}, None) == bits


def test_net_sz_2_sizes_override_the_declaration_and_pad_to_one_fsk80_frame():
    """NET-SZ-2: `sizes: {gamma: 200}` gives 200 bits and 3.5 s (one padded frame) in FSK80."""
    declared = {"gamma": MessageSpec(1)}
    bits = message_bits("gamma", declared, DEFAULT, {"gamma": 200}, 96)
    assert bits == 200
    assert airtime(bits, PROFILES["fsk80"]) == pytest.approx(3.5, abs=1e-12)


def test_net_sz_2_an_unknown_kind_in_sizes_is_refused_naming_the_kinds():
    """NET-SZ-2: a kind the model does not declare is refused with §13's message."""
    declared = {"gamma": MessageSpec(1)}
    assert check_sizes({"gama": 200}, declared) == [
        ("gama", "expected one of the model's message kinds gamma, found 'gama'")
    ]
    assert check_sizes({"gamma": 200}, declared) == []
    assert check_sizes({"anything": 8}, {}) == []  # a model that declares nothing


@pytest.mark.parametrize(
    ("value", "message"),
    [(0, "expected a value >= 1, found 0"), (2.5, "expected an integer number of bits, found 2.5")],
)
def test_a_size_is_an_integer_of_at_least_one_bit(value, message):
    assert check_sizes({"gamma": value}, {"gamma": MessageSpec(1)}) == [("gamma", message)]


def test_net_sz_3_an_undeclared_kind_uses_its_size_bits():
    """NET-SZ-3: a plug-in kind without declaration falls back to `Outgoing.size_bits`."""
    assert message_bits("plug", {"gamma": MessageSpec(1)}, DEFAULT, {}, 333) == 333
    with pytest.raises(ValueError, match="'plug' has no size"):
        message_bits("plug", {}, DEFAULT, {}, None)


def test_the_encoding_sets_header_and_number_bits():
    encoding = EncodingSpec(bits_per_number=16, header_bits=40)
    assert message_bits("k", {"k": MessageSpec(3)}, encoding, {}, None) == 40 + 48


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"bits_per_number": 0}, "bits_per_number"),
        ({"bits_per_number": 65}, "bits_per_number"),
        ({"header_bits": -1}, "header_bits"),
        ({"header_bits": 1.5}, "header_bits"),
    ],
)
def test_the_encoding_bounds_are_refused_by_the_loader(data, key):
    with pytest.raises(ScenarioError, match=rf"channel\.encoding\.{key}: expected"):
        build(EncodingSpec, data, "f.yaml", "channel.encoding")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"numbers": -1}, "numbers"),
        ({"numbers": 1, "keys": 0}, "keys"),
        ({"numbers": 1, "period": 0.0}, "period"),
        ({"numbers": 1, "senders": (-1,)}, "senders"),
    ],
)
def test_a_declaration_out_of_range_is_a_programming_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MessageSpec(**kwargs)
