"""The studies' figures (matplotlib, no display needed)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# Series -> group -> values.
Grouped = Mapping[str, Mapping[str, Sequence[float]]]
# Series -> [(x, y)].
Curves = Mapping[str, Sequence[tuple[float, float]]]


def _figure(width: float = 6.4, height: float = 4.0) -> Figure:
    from matplotlib.figure import Figure

    # A bare Figure (no pyplot): no global state and no GUI backend, safe on any worker.
    return Figure(figsize=(width, height), layout="constrained")


def _save(figure: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    return path


def grouped_bars(data: Grouped, groups: Sequence[str], path: Path, *, title: str,
                 ylabel: str) -> Path:
    """Bars of each series' mean per group, with ± one standard deviation."""
    figure = _figure()
    axes = figure.add_subplot()
    width = 0.8 / max(len(data), 1)
    x = np.arange(len(groups))
    for k, (series, per_group) in enumerate(data.items()):
        means = np.array([np.mean(per_group[g]) if len(per_group[g]) else np.nan
                          for g in groups])
        sds = [np.std(per_group[g], ddof=1) if len(per_group[g]) > 1 else 0.0 for g in groups]
        axes.bar(x + (k - (len(data) - 1) / 2) * width, means, width, yerr=sds, capsize=3,
                 label=series)
    long = max((len(g) for g in groups), default=0) > 12
    # Long names (venue specs) tilted so they do not run into each other.
    axes.set_xticks(x, list(groups), rotation=20 if long else 0, ha="right" if long else "center")
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.set_ylim(bottom=0)
    axes.legend()
    return _save(figure, path)


def per_group_points(data: Grouped, groups: Sequence[str], path: Path, *, title: str,
                     ylabel: str, reference: tuple[float | None, str] | None = None) -> Path:
    """Every value as a point per group and series, with the series' median marked."""
    figure = _figure()
    axes = figure.add_subplot()
    width = 0.8 / max(len(data), 1)
    rng = np.random.default_rng(0)   # the horizontal jitter only
    for k, (series, per_group) in enumerate(data.items()):
        offset = (k - (len(data) - 1) / 2) * width
        for g, group in enumerate(groups):
            values = np.asarray(per_group[group], dtype=float)
            if not len(values):
                continue
            xs = g + offset + rng.uniform(-width / 4, width / 4, len(values))
            axes.scatter(xs, values, s=14, alpha=0.7, color=f"C{k}",
                         label=series if g == 0 else None)
            axes.hlines(np.median(values), g + offset - width / 2.5, g + offset + width / 2.5,
                        color=f"C{k}", linewidth=2)
    if reference is not None and reference[0] is not None:
        axes.axhline(reference[0], color="grey", linestyle="--", label=reference[1])
    axes.set_xticks(np.arange(len(groups)), list(groups))
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.set_ylim(bottom=0)
    axes.legend()
    return _save(figure, path)


def _lines(axes: Any, data: Curves) -> None:
    """One line per series, its points sorted by x."""
    for k, (series, points) in enumerate(data.items()):
        ordered = sorted(points)
        if ordered:
            xs, ys = zip(*ordered, strict=True)
            axes.plot(xs, ys, marker="o", markersize=4, color=f"C{k}", label=series)


def curves(data: Curves, path: Path, *, title: str, xlabel: str, ylabel: str,
           log_y: bool = False) -> Path:
    figure = _figure()
    axes = figure.add_subplot()
    _lines(axes, data)
    if log_y:
        axes.set_yscale("log")
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend(fontsize="small")
    return _save(figure, path)


def panel_curves(panels: Mapping[str, Curves], path: Path, *, title: str, xlabels:
                 Mapping[str, str], ylabel: str) -> Path:
    """A row of small plots sharing the y axis: one metric against several knobs."""
    figure = _figure(3.2 * max(len(panels), 1), 3.4)
    axes_row = figure.subplots(1, max(len(panels), 1), sharey=True, squeeze=False)[0]
    for axes, (panel, data) in zip(axes_row, panels.items(), strict=False):
        _lines(axes, data)
        axes.set_xlabel(xlabels.get(panel, panel))
        axes.grid(alpha=0.3)
    axes_row[0].set_ylabel(ylabel)
    axes_row[0].legend(fontsize="small")
    figure.suptitle(title)
    return _save(figure, path)
