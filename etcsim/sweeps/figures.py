"""Sweep figures: messages against error, and inter-event-time histograms per threshold.

Both are drawn from the sweep folder alone (``summary.parquet``, ``sweep.json`` and the points'
``events.parquet``), so ``etcsim plot DIR`` can redraw them with other axes. Where the
broadcasts carry several message kinds, each histogram panel shows one histogram per kind.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq

from etcsim.analysis.figures import plt, save_figure
from etcsim.errors import ScenarioError

__all__ = ["draw_sweep"]


def _group_mean(rows: list[dict], key: str, x: str, y: str):
    """Mean and standard deviation of x and y over seeds, per value of `key`, sorted by it."""
    values = sorted({r[key] for r in rows}, key=lambda v: (isinstance(v, str), v))
    out = []
    for v in values:
        xs = np.array([r[x] for r in rows if r[key] == v], dtype=float)
        ys = np.array([r[y] for r in rows if r[key] == v], dtype=float)
        out.append((v, xs.mean(), xs.std(), ys.mean(), ys.std()))
    return out


def draw_sweep(out: Path, x: str | None = None, y: str | None = None, by: str | None = None):
    """Draw ``messages_vs_error.png`` and ``iet_histograms.png`` into the sweep folder `out`.

    Parameters
    ----------
    out : Path
        The sweep folder (``summary.parquet``, ``sweep.json``).
    x, y : str, optional
        Columns of ``summary.parquet`` for the axes; default the model's ``error_metric`` and
        its ``message_metric`` (total broadcasts unless the model names another column).
    by : str, optional
        One curve per value of this column; default the second swept key, if any.

    Raises
    ------
    ScenarioError
        If a requested column is not in the table.
    """
    out = Path(out)
    meta = json.loads((out / "sweep.json").read_text())
    table = pq.read_table(out / "summary.parquet")
    # Zipped keys vary together: one axis, named by the first (folders written before the
    # zip was recorded list every key as its own axis).
    zipped = meta.get("zipped", [])
    keys = [k for k in meta["keys"] if k not in zipped[1:]]
    x = x or meta["error_metric"]
    # Sweep folders written before message_metric existed have none.
    y = y or meta.get("message_metric", "broadcasts")
    by = by if by is not None else (keys[1] if len(keys) > 1 else None)
    along = next((k for k in keys if k != by), None)
    for option, column in (("--x", x), ("--y", y), ("--by", by)):
        if column is not None and column not in table.column_names:
            raise ScenarioError(
                str(out / "summary.parquet"),
                option,
                f"expected one of {', '.join(table.column_names)}, found {column!r}",
            )
    rows = table.to_pylist()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    groups = sorted({r[by] for r in rows}, key=str) if by else [None]
    for g in groups:
        mine = [r for r in rows if by is None or r[by] == g]
        stats = (
            _group_mean(mine, along, x, y)
            if along
            else [(None, r[x], 0.0, r[y], 0.0) for r in mine]
        )
        _, xm, xs, ym, ys = (np.array(col) for col in zip(*stats, strict=True))
        label = f"{by} = {g}" if by else None
        ax.errorbar(xm, ym, xerr=xs, yerr=ys, marker="o", capsize=3, label=label)
        for v, xv, _, yv, _ in stats if along else ():
            ax.annotate(
                f"{v:.3g}" if isinstance(v, float) else str(v),
                (xv, yv),
                fontsize=7,
                textcoords="offset points",
                xytext=(4, 4),
            )
    ax.set(
        xlabel=x,
        ylabel=y,
        title=f"{meta['scenario']}: {y} against {x}" + (f" (labels: {along})" if along else ""),
    )
    if all(r[x] > 0 for r in rows):
        ax.set_xscale("log")
    ax.grid(True, which="both", alpha=0.3)
    if by:
        ax.legend(fontsize="small")
    paths = [save_figure(fig, out / "messages_vs_error.png")]
    if along:
        paths.append(_iet_histograms(out, rows, along))
    return paths


def _iet_histograms(out: Path, rows: list[dict], key: str) -> Path:
    """Inter-event times per value of `key`: gaps between one agent's broadcasts of one kind."""
    values = sorted({r[key] for r in rows}, key=lambda v: (isinstance(v, str), v))
    iets = {v: {} for v in values}
    for r in rows:
        events = pq.read_table(out / "points" / r["point"] / "events.parquet")
        sent = events.filter(pc.equal(events.column("kind"), "broadcast"))
        t = sent.column("t").to_numpy()
        agent = sent.column("agent").to_numpy()
        msg_kind = sent.column("msg_kind").to_numpy(zero_copy_only=False)
        for k in np.unique(msg_kind):
            for a in np.unique(agent):
                gaps = np.diff(np.sort(t[(agent == a) & (msg_kind == k)]))
                iets[r[key]].setdefault(str(k), []).append(gaps)
    kinds = sorted({k for by_kind in iets.values() for k in by_kind})
    several = len(kinds) > 1
    cols = min(4, len(values))
    nrows = math.ceil(len(values) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.2 * cols, 2.6 * nrows), squeeze=False)
    for ax, v in zip(axes.ravel(), values, strict=False):
        gaps = {k: np.concatenate(iets[v].get(k, [np.zeros(0)])) for k in kinds}
        gaps = {k: g[g > 0] for k, g in gaps.items()}
        positive = np.concatenate([np.zeros(0), *gaps.values()])
        if positive.size:
            bins = np.logspace(np.log10(positive.min()), np.log10(positive.max()) + 1e-9, 30)
            for k, g in gaps.items():
                ax.hist(g, bins=bins, histtype="step" if several else "bar", label=k)
            ax.set_xscale("log")
            if several:
                ax.legend(fontsize=7, title="msg_kind", title_fontsize=7)
        ax.set_title(f"{key} = {v:.3g}" if isinstance(v, float) else f"{key} = {v}", fontsize=8)
        ax.set_xlabel("inter-event time [s]", fontsize=8)
    for ax in axes.ravel()[len(values) :]:
        ax.axis("off")
    return save_figure(fig, out / "iet_histograms.png")
