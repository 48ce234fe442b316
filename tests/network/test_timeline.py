"""Figure ``network_timeline.png`` (spec 07 §10.3): NET-FIG-1 read from the Figure object."""

from collections import Counter

import pytest

from etcsim.analysis.figures import kept_figures
from etcsim.network.mac import NoMac, TdmaSpec
from etcsim.network.timeline import default_window, draw_timeline
from tests.figure_contents import PNG, panels
from tests.network.hand_traces import (
    MAC,
    N_AGENTS,
    PHY,
    T_END,
    net_tdma_1,
    receiver_row,
    sender_row,
    table,
)


def draw(events, tmp_path, mac=MAC, window=None, n_agents=N_AGENTS):
    path = tmp_path / "network_timeline.png"
    with kept_figures() as kept:
        assert draw_timeline(events, n_agents, T_END, mac, PHY, window, path) == path
    assert path.read_bytes().startswith(PNG)
    return kept[path]


def gids(ax) -> Counter:
    return Counter(p.get_gid() for p in ax.patches)


def test_net_fig_1_bars_receptions_and_the_superseded_marker(tmp_path):
    """NET-FIG-1: the figure of NET-TDMA-1 shows 5 transmission bars, 10 delivered reception
    bars and one superseded marker, over the default window [0, 20] s (3 T_c = 36 > t_end)."""
    fig = draw(net_tdma_1(), tmp_path)
    top, bottom = panels(fig)
    assert top.title == "MAC tdma, cycle 12 s, window [0, 20] s"
    counts = gids(fig.axes[0])
    assert counts["transmission"] == 5
    assert counts["reception"] == 10 and counts["reception_lost"] == 0
    assert top.labelled == {"superseded": 1}
    # Owned windows [4k, 4k + 3] for k = 0..4 in [0, 20), each with its 1 s guard.
    assert counts["window"] == 5 and counts["guard"] == 5
    assert top.legend == ("data", "received", "lost", "owned window", "guard", "superseded")
    assert fig.axes[0].get_xlim() == (0.0, 20.0)
    assert bottom.ylabel == "queue length"
    assert bottom.labelled == {"agent 1": 6, "agent 2": 6, "agent 3": 6}


def test_bars_sit_on_their_rows_and_span_their_airtime(tmp_path):
    fig = draw(net_tdma_1(), tmp_path)
    bars = sorted(
        (p.get_x(), p.get_width(), round(p.get_y() + p.get_height() / 2))
        for p in fig.axes[0].patches
        if p.get_gid() == "transmission"
    )
    assert bars == [(0.0, 2.5, 1), (4.0, 2.5, 2), (8.0, 2.5, 3), (12.0, 2.5, 1), (16.0, 2.5, 2)]
    received = sorted(
        (p.get_x() + p.get_width(), round(p.get_y()))
        for p in fig.axes[0].patches
        if p.get_gid() == "reception"
    )
    assert received[:3] == [(3.0, 2), (3.5, 3), (7.0, 1)]
    # Agent 1 at the top: the y axis grows downwards.
    low, high = fig.axes[0].get_ylim()
    assert low > high


def test_a_window_keeps_only_what_overlaps_it(tmp_path):
    fig = draw(net_tdma_1(), tmp_path, window=(6.0, 12.0))
    counts = gids(fig.axes[0])
    # (2, 1) on the air until 6.5, (3, 2) from 8.0; receptions ending in [6, 12] and later.
    assert counts["transmission"] == 2
    assert counts["reception"] == 4  # (2, 1) at 1 and 3; (3, 2) at 1 and 2
    assert "superseded" not in panels(fig)[0].labelled
    assert panels(fig)[0].title.endswith("window [6, 12] s")


def test_losses_are_outlined_and_marked(tmp_path):
    """Collisions (red x at b_j), half-duplex losses (magenta x), link drops (orange + at
    t_tx), overflow and MAC drops (squares); lost receptions outlined."""
    rows = [
        sender_row(0.0, "broadcast", 1, 1, 0.0, 1),
        sender_row(0.0, "tx_start", 1, 1, 0.0, 0, t_tx=0.0),
        receiver_row(3.0, "drop", 2, 1, 1, 0.0, 0.0, "collision"),
        receiver_row(3.5, "drop", 3, 1, 1, 0.0, 0.0, "half_duplex"),
        receiver_row(0.0, "drop", 4, 1, 1, 0.0, 0.0, "range"),
        sender_row(1.0, "overflow", 2, 1, 1.0, 0, reason="drop_new"),
        sender_row(2.0, "mac_drop", 3, 1, 0.5, 0, reason="expired"),
    ]
    fig = draw(table(rows), tmp_path, mac=NoMac(), n_agents=4)
    top = panels(fig)[0]
    assert top.title == "MAC none, window [0, 20] s"
    assert gids(fig.axes[0]) == Counter({"transmission": 1, "reception_lost": 2})
    assert top.labelled == {
        "collision": 1,
        "half duplex": 1,
        "link drop": 1,
        "overflow / mac drop": 2,
    }
    (collision,) = [line for line in fig.axes[0].lines if line.get_label() == "collision"]
    assert list(collision.get_xdata()) == [3.0]


def test_the_default_window_is_three_cycles_or_a_minute():
    assert default_window(100.0, MAC) == (0.0, 36.0)
    assert default_window(20.0, MAC) == (0.0, 20.0)
    assert default_window(100.0, NoMac()) == (0.0, 60.0)
    assert default_window(100.0, TdmaSpec(slot=1.0, schedule=(1, 2))) == (0.0, 6.0)


def test_a_reversed_window_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"`window` must be two numbers 0 <= t0 < t1"):
        draw_timeline(net_tdma_1(), 3, T_END, MAC, PHY, (5.0, 5.0), tmp_path / "x.png")


def test_an_empty_run_draws_empty_rows(tmp_path):
    fig = draw(table([]), tmp_path)
    assert gids(fig.axes[0])["transmission"] == 0
    assert panels(fig)[1].labelled == {"agent 1": 2, "agent 2": 2, "agent 3": 2}
