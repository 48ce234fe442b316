"""TDMA arithmetic (spec 07 §5.3, §11.1): slots, windows, fits, next owned slot, age bound.

The set-up of NET-TDMA-1 (§9.1): slot 4 s, guard 1 s, schedule [1, 2, 3], airtime 2.5 s,
tau_max 1 s: windows [4k, 4k + 3], cycle 12 s.
"""

import math

import numpy as np
import pytest

from etcsim import cli
from etcsim.errors import ScenarioError
from etcsim.network import tdma_delay_bound
from etcsim.network.mac import (
    EPS_T,
    AlohaSpec,
    BackoffSpec,
    CsmaSpec,
    Mac,
    NoMac,
    SlottedAlohaSpec,
    TdmaSpec,
    backoff_wait,
    cycle,
    fits,
    guard_problem,
    next_boundary,
    next_owned_slot,
    owned_gap_max,
    owned_slots,
    owned_window_time,
    schedule_problem,
    slot_at,
    slot_fit_problem,
    slot_owner,
    slot_start,
    window_end,
)
from etcsim.network.phy import PROFILES, airtime
from etcsim.scenario.typed import build
from tests.conftest import SCENARIOS

TDMA_1 = TdmaSpec(slot=4.0, guard=1.0, schedule=(1, 2, 3))
AIR = 2.5


def test_slots_windows_and_owners_of_the_hand_trace():
    assert [slot_start(k, TDMA_1) for k in range(4)] == [0.0, 4.0, 8.0, 12.0]
    assert [window_end(k, TDMA_1) for k in range(4)] == [3.0, 7.0, 11.0, 15.0]
    assert [slot_owner(k, TDMA_1) for k in range(6)] == [1, 2, 3, 1, 2, 3]
    assert cycle(TDMA_1) == 12.0


@pytest.mark.parametrize(
    ("agent", "t_ready", "t_tx", "why"),
    [
        (1, 0.0, 0.0, "enqueued at the slot start instant, sent in it"),
        (1, 2.5, 12.0, "the burst continuation at 2.5 does not fit (5.0 > 3)"),
        (2, 3.0, 4.0, "the next slot of agent 2"),
        (2, 6.5, 16.0, "ready at the end of its own transmission; 9.0 > 7"),
        (3, 5.0, 8.0, "the replacing message goes out in agent 3's slot"),
    ],
)
def test_net_tdma_1_transmission_starts(agent, t_ready, t_tx, why):
    """NET-TDMA-1: each message starts now if it fits its owner's current window, else at the
    start of the owner's next slot."""
    k = slot_at(t_ready, TDMA_1)
    if slot_owner(k, TDMA_1) == agent and fits(t_ready, AIR, k, TDMA_1):
        start = t_ready
    else:
        start = slot_start(next_owned_slot(agent, t_ready, TDMA_1), TDMA_1)
    assert start == t_tx, why


def test_net_tdma_1_the_age_bound_and_slot_utilisation():
    """NET-TDMA-1: Delta = 12 + 2.5 + 1.0 = 15.5 s; slot utilisation 5/6, 5/6, 2.5/3 over
    20 s."""
    for agent in (1, 2, 3):
        assert owned_gap_max(agent, TDMA_1) == 12.0
        assert tdma_delay_bound(agent, TDMA_1, AIR, 1.0, 0.0) == 15.5
    airtime_sent = {1: 5.0, 2: 5.0, 3: 2.5}
    utilisation = {a: airtime_sent[a] / owned_window_time(a, 20.0, TDMA_1) for a in (1, 2, 3)}
    assert utilisation == pytest.approx({1: 5 / 6, 2: 5 / 6, 3: 2.5 / 3}, rel=1e-12)


def test_net_tdma_2_anytime_starts_inside_the_window():
    """NET-TDMA-2: ready at 4.3: slot_start -> 16.0; anytime -> 4.3 (4.3 + 2.5 <= 7)."""
    assert fits(4.3, AIR, 1, TDMA_1)
    assert slot_start(next_owned_slot(2, 4.3, TDMA_1), TDMA_1) == 16.0
    assert not fits(4.6, AIR, 1, TDMA_1)


def test_net_tdma_3_a_guard_below_the_propagation_delay_is_a_violation():
    """NET-TDMA-3: slot 3, guard 0.5, schedule [1, 3, 2]: agent 1's window ends at 2.5, agent
    3 sends at 3.0; the guard rule fails with §13's message."""
    spec = TdmaSpec(slot=3.0, guard=0.5, schedule=(1, 3, 2))
    assert window_end(0, spec) == 2.5 and fits(0.0, AIR, 0, spec)
    assert slot_start(next_owned_slot(3, 0.1, spec), spec) == 3.0
    assert guard_problem(spec, 1.0, "range_max / speed") == (
        "expected guard >= the largest propagation delay 1.0 s (range_max / speed), found 0.5"
    )
    assert guard_problem(TDMA_1, 1.0, "range_max / speed") is None


def test_net_tdma_4_a_kind_longer_than_the_window_names_the_minimum_slot():
    """NET-TDMA-4: FSK80, slot 3.8, guard 0.4, a `gamma` kind: refused, minimum slot 3.9 s."""
    gamma = airtime(96, PROFILES["fsk80"])
    spec = TdmaSpec(slot=3.8, guard=0.4, schedule=(1, 2, 3, 4, 5))
    assert slot_fit_problem({"gamma": gamma}, spec) == (
        "expected every message to fit slot - guard = 3.4 s, found 'gamma' needs 3.5 s "
        "(a slot of at least 3.9 s)"
    )
    assert slot_fit_problem({"gamma": gamma}, TdmaSpec(slot=3.9, guard=0.4, schedule=(1,))) is None


@pytest.mark.parametrize(
    ("spec", "keys_airtime", "bound"),
    [
        (TdmaSpec(slot=4.0, guard=0.4, schedule=(1, 2, 3, 4, 5)), 3.5, 23.6),
        (TdmaSpec(slot=4.0, guard=0.4, schedule=(1, 2, 3)), 2 * (0.3 + 512 / 520), 14.669231),
    ],
    ids=["cpf_delay_tdma", "dec_2d_3_etc_tdma"],
)
def test_net_tdma_5_the_bounds_of_the_shipped_tdma_scenarios(spec, keys_airtime, bound):
    """NET-INFO-1 / -3 (§11.2): Delta_i = G_i + A_i + tau_max with tau_max = 0.1 s."""
    for agent in set(spec.schedule):
        assert tdma_delay_bound(agent, spec, keys_airtime, 0.1) == pytest.approx(bound, abs=5e-7)


def test_the_bound_is_none_when_the_keys_do_not_fit_or_propagation_is_unbounded():
    """§11.1: A_i > L_s - g, or tau_max infinite: no bound."""
    assert tdma_delay_bound(1, TDMA_1, 3.0 + 2e-9, 1.0, 0.0) is None
    assert tdma_delay_bound(1, TDMA_1, 3.0, 1.0, 0.0) == 16.0
    assert tdma_delay_bound(1, TDMA_1, AIR, math.inf, 0.0) is None
    assert tdma_delay_bound(1, TDMA_1, AIR, 1.0, 0.25) == 15.75


def test_the_longest_gap_between_owned_slots_is_cyclic():
    """§11.1: G_i over consecutive starts, wrapping around the cycle."""
    spec = TdmaSpec(slot=2.0, schedule=(1, 1, 2, 0, 3))
    assert owned_slots(1, spec) == (0, 1)
    assert owned_gap_max(1, spec) == 8.0  # slot 1 to slot 5 (the next cycle's 0)
    assert owned_gap_max(2, spec) == owned_gap_max(3, spec) == cycle(spec) == 10.0
    even = TdmaSpec(slot=2.0, schedule=(1, 2, 1, 3))
    assert owned_gap_max(1, even) == 4.0
    with pytest.raises(ValueError, match="agent 4 owns no slot"):
        owned_gap_max(4, spec)
    with pytest.raises(ValueError, match="agent 0 owns no slot"):
        next_owned_slot(0, 0.0, spec)


def test_a_slot_start_within_the_tolerance_counts_as_reached():
    """§0: s_k >= t within 1e-9 s; slot 3 starts at 12."""
    assert next_owned_slot(1, 12.0 + 0.5 * EPS_T, TDMA_1) == 3
    assert next_owned_slot(1, 12.0 + 2 * EPS_T, TDMA_1) == 6
    assert next_owned_slot(1, 12.0 - 0.5 * EPS_T, TDMA_1) == 3
    decimal = TdmaSpec(slot=0.1, schedule=(1,))
    assert next_owned_slot(1, 0.3, decimal) == 3  # 3 * 0.1 is 0.30000000000000004
    assert slot_at(0.3, decimal) == 3 and slot_at(0.7, decimal) == 7


def test_next_owned_slot_is_the_first_owned_start_not_before_t():
    """Against a scan of the slots, for random schedules, offsets and instants."""
    rng = np.random.default_rng(53)
    for _ in range(300):
        schedule = tuple(int(v) for v in rng.integers(0, 4, size=rng.integers(1, 7)))
        if not any(schedule):
            continue
        spec = TdmaSpec(
            slot=float(rng.uniform(0.1, 5.0)),
            schedule=schedule,
            offset=float(rng.choice([0.0, rng.uniform(0, 10)])),
        )
        agent = int(rng.choice([a for a in schedule if a]))
        t = float(rng.uniform(0.0, 50.0))
        scan = next(
            k
            for k in range(10_000)
            if slot_owner(k, spec) == agent and slot_start(k, spec) >= t - EPS_T
        )
        assert next_owned_slot(agent, t, spec) == scan


def test_the_offset_silences_the_start():
    spec = TdmaSpec(slot=4.0, schedule=(1, 2), offset=2.5)
    assert slot_at(1.0, spec) is None and slot_at(2.5, spec) == 0
    assert next_owned_slot(1, 0.0, spec) == 0 and slot_start(0, spec) == 2.5
    assert owned_window_time(1, 2.0, spec) == 0.0
    assert owned_window_time(1, 12.0, spec) == 4.0 + 1.5  # [2.5, 6.5] and [10.5, 12]


def test_schedule_against_the_agents():
    """§13: ids in [0, N]; `expected every sending agent to own a slot, found agent 4 owns
    none`."""
    spec = TdmaSpec(slot=4.0, schedule=(1, 2, 3))
    assert schedule_problem(spec, 4, [0, 1, 2, 3]) == (
        "schedule",
        "expected every sending agent to own a slot, found agent 4 owns none",
    )
    assert schedule_problem(spec, 3, [0, 1, 2]) is None
    assert schedule_problem(TdmaSpec(slot=4.0, schedule=(1, 6)), 5, [0]) == (
        "schedule.1",
        "expected an agent id in [0, 5] (0: nobody), found 6",
    )


def test_the_mac_family_is_chosen_by_model():
    """§13: `expected one of none, tdma, ... found 'tdm'`; no model: none."""
    assert build(Mac, {}, "f.yaml", "channel.mac") == NoMac()
    data = {"model": "tdma", "slot": 4.0, "guard": 0.4, "schedule": [1, 2, 3, 4, 5]}
    spec = build(Mac, data, "f.yaml", "channel.mac")
    assert spec == TdmaSpec(slot=4.0, guard=0.4, schedule=(1, 2, 3, 4, 5))
    assert (spec.offset, spec.send, spec.on_violation) == (0.0, "slot_start", "error")
    with pytest.raises(
        ScenarioError, match=r"^error: f\.yaml: channel\.mac\.model: expected one of none, tdma,? "
    ):
        build(Mac, {"model": "tdm"}, "f.yaml", "channel.mac")


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"slot": 0.0}, r"channel\.mac\.slot: expected a value > 0"),
        ({"guard": -0.1}, r"channel\.mac\.guard: expected a value >= 0"),
        ({"guard": 4.0}, r"channel\.mac\.guard: expected guard < slot = 4, found 4$"),
        ({"schedule": []}, r"channel\.mac\.schedule: expected at least one slot owner"),
        ({"schedule": [1, -2]}, r"channel\.mac\.schedule\.1: expected an agent id >= 0"),
        ({"offset": -1.0}, r"channel\.mac\.offset: expected a value >= 0.0, found -1.0$"),
        ({"send": "now"}, r"channel\.mac\.send: expected one of 'slot_start', 'anytime'"),
        ({"on_violation": "ignore"}, r"channel\.mac\.on_violation: expected one of"),
    ],
    ids=lambda v: None,
)
def test_bad_tdma_values_are_refused_with_one_line(change, match):
    data = {"model": "tdma", "slot": 4.0, "guard": 0.4, "schedule": [1, 2, 3], **change}
    with pytest.raises(ScenarioError, match=match):
        build(Mac, data, "f.yaml", "channel.mac")


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"model": "aloha", "jitter": -1.0}, r"channel\.mac\.jitter: expected a value >= 0"),
        ({"model": "slotted_aloha"}, r"channel\.mac\.slot: "),
        ({"model": "slotted_aloha", "slot": 0.0}, r"channel\.mac\.slot: expected a value > 0"),
        (
            {"model": "slotted_aloha", "slot": 2.0, "guard": 2.0},
            r"channel\.mac\.guard: expected guard < slot = 2, found 2$",
        ),
        ({"model": "csma", "p": 0.0}, r"channel\.mac\.p: expected a value > 0"),
        ({"model": "csma", "p": 1.5}, r"channel\.mac\.p: expected a value <= 1"),
        (
            {"model": "csma", "persistence": "p_persistent", "p": 0.5},
            r"channel\.mac\.slot: expected a deferral slot for p-persistent CSMA with p = 0\.5, "
            r"found none$",
        ),
        ({"model": "csma", "persistence": "eager"}, r"channel\.mac\.persistence: expected one"),
        (
            {"model": "csma", "backoff": {"min_exp": 3, "max_exp": 2}},
            r"channel\.mac\.backoff\.min_exp: expected min_exp <= max_exp, found 3 > 2$",
        ),
        ({"model": "csma", "backoff": {"max_exp": 21}}, r"channel\.mac\.backoff\.max_exp: "),
        ({"model": "csma", "backoff": {"unit": 0.0}}, r"channel\.mac\.backoff\.unit: "),
        (
            {"model": "csma", "max_attempts": 0},
            r"channel\.mac\.max_attempts: expected a value >= 1",
        ),
    ],
    ids=lambda v: None,
)
def test_bad_random_access_values_are_refused_with_one_line(data, match):
    """§13's rows of ``aloha``, ``slotted_aloha`` and ``csma``."""
    with pytest.raises(ScenarioError, match=match):
        build(Mac, data, "f.yaml", "channel.mac")


def test_random_access_defaults():
    assert build(Mac, {"model": "csma"}, "f.yaml", "channel.mac") == CsmaSpec(
        persistence="non_persistent", p=1.0, backoff=BackoffSpec(unit=1.0, min_exp=0, max_exp=0)
    )
    assert build(Mac, {"model": "aloha"}, "f.yaml", "channel.mac") == AlohaSpec(jitter=0.0)


def test_slotted_aloha_refuses_a_kind_longer_than_its_window(capsys):
    """§13: every declared kind fits slot - guard, as with TDMA."""
    path = SCENARIOS / "cpf_delay_tdma.yaml"
    mac = "channel.mac={model: slotted_aloha, slot: 3.8, guard: 0.4}"
    assert cli.main(["validate", str(path), "--set", mac]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {path}: channel.mac.slot: ") and len(err.splitlines()) == 1
    assert "'gamma' needs 3.5 s (a slot of at least 3.9 s)" in err


def test_next_boundary_and_backoff_wait():
    spec = SlottedAlohaSpec(slot=2.5, offset=1.0)
    assert [next_boundary(t, spec) for t in (0.0, 1.0, 1.1, 3.5, 3.5 + 1e-12)] == [
        1.0, 1.0, 3.5, 3.5, 3.5,
    ]  # fmt: skip
    beb = BackoffSpec(unit=0.1, min_exp=1, max_exp=3, beb=True)
    assert [backoff_wait(a, 0.5, beb) for a in (1, 2, 3, 4)] == pytest.approx([0.1, 0.2, 0.4, 0.4])
    assert backoff_wait(4, 0.5, BackoffSpec(unit=0.1, min_exp=1, max_exp=3)) == pytest.approx(0.1)
