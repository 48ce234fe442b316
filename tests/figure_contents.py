"""What a matplotlib figure holds, read for the figure tests: panels, labels, curves, legends.

Figures are kept open through `etcsim.analysis.figures.kept_figures`, so a test asserts on
what was drawn (axes, series and their lengths, labels) rather than on PNG bytes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

PNG = b"\x89PNG\r\n\x1a\n"


@dataclass(frozen=True)
class Panel:
    """One visible axes of a figure.

    ``lines`` holds (label, number of points) of every plotted line, in drawing order; a line
    drawn without a label has matplotlib's ``_child<k>``. ``legend`` holds the legend's texts.
    """

    title: str
    xlabel: str
    ylabel: str
    zlabel: str
    xscale: str
    yscale: str
    lines: tuple[tuple[str, int], ...]
    legend: tuple[str, ...]
    patches: int
    collections: int

    @property
    def labelled(self) -> dict[str, int]:
        """The lines drawn with a label, label: number of points."""
        return {label: n for label, n in self.lines if not label.startswith("_")}


def panels(fig) -> list[Panel]:
    """The visible axes of `fig`, in the order they were added."""
    out = []
    for ax in fig.axes:
        # A 3-D axes keeps ``axison`` False and says whether it is on in ``_axis3don``.
        if not (ax.axison or getattr(ax, "_axis3don", False)):
            continue
        legend = ax.get_legend()
        out.append(
            Panel(
                title=ax.get_title(),
                xlabel=ax.get_xlabel(),
                ylabel=ax.get_ylabel(),
                zlabel=ax.get_zlabel() if hasattr(ax, "get_zlabel") else "",
                xscale=ax.get_xscale(),
                yscale=ax.get_yscale(),
                lines=tuple((line.get_label(), len(line.get_xdata())) for line in ax.lines),
                legend=tuple(t.get_text() for t in legend.get_texts()) if legend else (),
                patches=len(ax.patches),
                collections=len(ax.collections),
            )
        )
    return out


def drawn(paths: list[Path], kept: dict, folder: Path) -> dict[str, list[Panel]]:
    """The panels of each written figure by file name, checking each is a PNG in `folder`."""
    out = {}
    for path in paths:
        assert path.parent == folder
        assert path.read_bytes().startswith(PNG), path
        out[path.name] = panels(kept[path])
    return out
