"""Figure ``figures/network_timeline.png`` (spec 07 §10.3): who is on the air when, what was lost.

Top panel, one row per agent (1 at the top) over a window: each transmission a filled bar
``[t_tx, t_tx + T_air)`` above the row's centre line, one colour per ``msg_kind``; each
reception at a logical receiver a thin bar below it, grey when it arrived (``deliver`` or
``stale``), outlined red when it was lost; markers: red x at ``b_j`` for a ``collision``,
magenta x for ``half_duplex``, orange + at ``t_tx`` for a link drop (``range`` or a loss model),
an open triangle on the sender's row for ``superseded``, a square for ``overflow`` and
``mac_drop``. With TDMA each owned transmit window is shaded on its owner's row and the slot's
guard hatched. Bottom panel: each agent's queue length (steps, from the ``queue`` column).

The bars are `matplotlib.patches.Rectangle` patches whose ``gid`` says what they show
(``transmission``, ``reception``, ``reception_lost``, ``window``, ``guard``), and each marker
set is one labelled line, so a test reads the figure's contents from the Figure object.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from etcsim.analysis.figures import pyplot, save_figure
from etcsim.network.mac import EPS_T, TdmaSpec, cycle, slot_at, slot_owner, slot_start
from etcsim.network.phy import PhySpec
from etcsim.network.summary import LINK_DROP_FREE, receptions, transmissions

__all__ = ["default_window", "draw_timeline"]

_ROW = 0.45  # half the height of a row's shaded window
_TX = (-0.4, -0.04)  # transmission bar, above the centre line (rows grow downwards)
_RX = (0.08, 0.22)  # reception bar, below it
_MARKERS = {
    # key: (label, matplotlib style)
    "collision": ("collision", {"marker": "x", "color": "red"}),
    "half_duplex": ("half duplex", {"marker": "x", "color": "magenta"}),
    "link": ("link drop", {"marker": "+", "color": "orange", "markersize": 9}),
    "superseded": ("superseded", {"marker": "v", "color": "black", "markerfacecolor": "none"}),
    "lost_in_queue": ("overflow / mac drop", {"marker": "s", "color": "black"}),
}


def default_window(t_end: float, mac) -> tuple[float, float]:
    """The window of spec 07 §10.3: ``[0, min(t_end, 3 T_c)]`` with TDMA, else
    ``[0, min(t_end, 60 s)]``.

    Parameters
    ----------
    t_end : float
        End of the run, in s.
    mac : TdmaSpec or another ``channel.mac`` spec
        The MAC.
    """
    span = 3.0 * cycle(mac) if isinstance(mac, TdmaSpec) else 60.0
    return (0.0, min(t_end, span))


def _overlaps(a: float, b: float, window: tuple[float, float]) -> bool:
    return a < window[1] and b > window[0]


def _inside(t: float, window: tuple[float, float]) -> bool:
    return window[0] - EPS_T <= t <= window[1] + EPS_T


def _draw_slots(ax, mac: TdmaSpec, n_agents: int, window: tuple[float, float]) -> None:
    """Shade every owned transmit window in `window` on its owner's row; hatch its guard."""
    from matplotlib.patches import Rectangle

    first = slot_at(window[0], mac)
    k = 0 if first is None else first
    while slot_start(k, mac) < window[1]:
        owner, s = slot_owner(k, mac), slot_start(k, mac)
        if 1 <= owner <= n_agents:
            width = mac.slot - mac.guard
            ax.add_patch(
                Rectangle(
                    (s, owner - _ROW),
                    width,
                    2 * _ROW,
                    gid="window",
                    zorder=0,
                    facecolor="tab:blue",
                    alpha=0.08,
                    linewidth=0,
                )
            )
            if mac.guard > 0.0:
                ax.add_patch(
                    Rectangle(
                        (s + width, owner - _ROW),
                        mac.guard,
                        2 * _ROW,
                        gid="guard",
                        zorder=0,
                        fill=False,
                        hatch="///",
                        edgecolor="0.75",
                        linewidth=0,
                    )
                )
        k += 1


def draw_timeline(
    events: pa.Table,
    n_agents: int,
    t_end: float,
    mac,
    phy: PhySpec,
    window: tuple[float, float] | None,
    path: Path,
) -> Path:
    """Draw the network timeline of spec 07 §10.3 into `path` (through `save_figure`).

    Parameters
    ----------
    events : pyarrow.Table
        The event rows of a run with a MAC (spec 07 §6.2; ``t_rx_end`` places the reception
        bars of loss-model drops, which otherwise get their marker only).
    n_agents : int
        Number of agents; agent ids are 1-based.
    t_end : float
        End of the run, in s.
    mac : TdmaSpec or another ``channel.mac`` spec
        The MAC: its name and, for TDMA, the cycle and the owned windows.
    phy : PhySpec
        The modem, for airtimes and the decode time.
    window : tuple of (float, float) or None
        ``output.network_window`` ``[t0, t1]``, in s; None: `default_window`.
    path : Path
        The PNG to write, normally ``figures/network_timeline.png``.

    Returns
    -------
    Path
        `path`.

    Raises
    ------
    ValueError
        When the window is not ``0 <= t0 < t1``.
    """
    t0, t1 = default_window(t_end, mac) if window is None else (float(window[0]), float(window[1]))
    if not 0.0 <= t0 < t1:
        raise ValueError(f"`window` must be two numbers 0 <= t0 < t1, found [{t0!r}, {t1!r}]")
    span = (t0, t1)
    from matplotlib.patches import Patch, Rectangle
    from matplotlib.ticker import MaxNLocator

    plt = pyplot()
    sent = transmissions(events, phy)
    heard = receptions(events, phy)

    height = 0.45 * n_agents + 1.4
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(10, height + 2.0), sharex=True, height_ratios=[height, 2.0]
    )
    if isinstance(mac, TdmaSpec):
        _draw_slots(top, mac, n_agents, span)
        title = f"MAC {mac.model}, cycle {cycle(mac):g} s, window [{t0:g}, {t1:g}] s"
    else:
        title = f"MAC {mac.model}, window [{t0:g}, {t1:g}] s"

    kinds = sorted({tx.msg_kind for tx in sent})
    palette = plt.colormaps["tab10"]
    colour = {k: palette(j % 10) for j, k in enumerate(kinds)}
    for tx in sent:
        if _overlaps(tx.t_tx, tx.end, span):
            top.add_patch(
                Rectangle(
                    (tx.t_tx, tx.agent + _TX[0]),
                    tx.airtime,
                    _TX[1] - _TX[0],
                    gid="transmission",
                    zorder=2,
                    facecolor=colour[tx.msg_kind],
                    edgecolor="0.2",
                    linewidth=0.6,
                )
            )

    marks: dict[str, list[tuple[float, float]]] = {key: [] for key in _MARKERS}
    for r in heard:
        if r.interval is not None and _overlaps(*r.interval, span):
            a, b = r.interval
            style = (
                {"gid": "reception_lost", "facecolor": "none", "edgecolor": "red"}
                if r.lost
                else {"gid": "reception", "facecolor": "0.6", "edgecolor": "none"}
            )
            top.add_patch(
                Rectangle(
                    (a, r.agent + _RX[0]), b - a, _RX[1] - _RX[0], zorder=2, linewidth=0.8, **style
                )
            )
        if not r.lost:
            continue
        y = r.agent + (_RX[0] + _RX[1]) / 2
        if r.reason in LINK_DROP_FREE:
            b = r.interval[1] if r.interval is not None else r.t
            if _inside(b, span):
                marks[r.reason].append((b, y))
        elif _inside(r.t_tx, span):
            marks["link"].append((r.t_tx, y))

    kind = events.column("kind").to_numpy(zero_copy_only=False)
    agent = events.column("agent").to_numpy(zero_copy_only=False)
    t = events.column("t").to_numpy(zero_copy_only=False)
    for key, names in (
        ("superseded", ("superseded",)),
        ("lost_in_queue", ("overflow", "mac_drop")),
    ):
        for i in np.flatnonzero(np.isin(kind, names)):
            if _inside(t[i], span):
                marks[key].append((float(t[i]), agent[i] - 0.22))

    handles = [Patch(facecolor=colour[k], edgecolor="0.2", label=k) for k in kinds]
    handles.append(Patch(facecolor="0.6", label="received"))
    handles.append(Patch(facecolor="none", edgecolor="red", label="lost"))
    if isinstance(mac, TdmaSpec):
        handles.append(Patch(facecolor="tab:blue", alpha=0.15, label="owned window"))
        if mac.guard > 0.0:
            handles.append(Patch(fill=False, hatch="///", edgecolor="0.6", label="guard"))
    for key, points in marks.items():
        if points:
            label, style = _MARKERS[key]
            x, y = zip(*points, strict=True)
            (line,) = top.plot(x, y, linestyle="none", label=label, zorder=3, **style)
            handles.append(line)

    top.set_ylim(n_agents + 0.5, 0.5)
    top.set_yticks(range(1, n_agents + 1))
    top.set(ylabel="agent", title=title)
    top.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")

    queue = pc.fill_null(events.column("queue").cast(pa.int64()), -1).to_numpy()
    queued = queue >= 0
    for i in range(1, n_agents + 1):
        mine = np.flatnonzero(queued & (agent == i))
        x = np.concatenate(([0.0], t[mine], [max(t1, t[mine][-1] if mine.size else t1)]))
        q = queue[mine]
        y = np.concatenate(([0], q, [q[-1] if q.size else 0]))
        bottom.step(x, y, where="post", label=f"agent {i}", linewidth=1.0)
    bottom.set(xlabel="t [s]", ylabel="queue length", xlim=span)
    bottom.set_ylim(bottom=-0.04 * max(1, int(queue.max(initial=0))))
    bottom.yaxis.set_major_locator(MaxNLocator(integer=True))
    if n_agents <= 10:
        bottom.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    return save_figure(fig, path)
