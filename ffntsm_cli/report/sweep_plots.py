"""Plots of a sweep: a metric over one swept axis (a line per controller) or two (a map).

Drawing functions take an ``ax``, draw and return the artist; :func:`sweep_figure` composes them
into a :class:`matplotlib.figure.Figure` (never pyplot) from the rows of ``sweep.csv``. With
more than two axes the metric is drawn against the first axis, every point at its value, and
the title says so.
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np
from matplotlib.figure import Figure

#: Positive values spanning at least this ratio are drawn on a log axis.
LOG_RATIO = 100.0
#: Background of a map: where the metric has no value (NaN: never converged, or failed).
NAN_COLOR = "0.85"


def _numeric(values) -> bool:
    return all(isinstance(v, Real) and not isinstance(v, bool) for v in values)


def _positions(values):
    """Numeric positions of axis values, and tick labels for categories (else None)."""
    if _numeric(values):
        return np.asarray(values, dtype=float), None
    cats = list(dict.fromkeys(str(v) for v in values))
    where = {c: i for i, c in enumerate(cats)}
    return np.array([where[str(v)] for v in values], dtype=float), cats


def _log(x) -> bool:
    x = np.asarray(x, dtype=float)
    return bool(x.size and np.all(x > 0) and x.max() / x.min() >= LOG_RATIO)


def _axis(ax, which: str, key: str, values, cats) -> None:
    getattr(ax, f"set_{which}label")(key)
    if cats is not None:
        getattr(ax, f"set_{which}ticks")(range(len(cats)), cats)
    elif _log(values):
        getattr(ax, f"set_{which}scale")("log")


def _edges(v: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around sorted unique centres (geometric midpoints on a log axis)."""
    w = np.log10(v) if log else v
    if w.size == 1:
        e = np.array([w[0] - 0.5, w[0] + 0.5])
    else:
        mid = (w[1:] + w[:-1]) / 2
        e = np.concatenate([[w[0] - (mid[0] - w[0])], mid, [w[-1] + (w[-1] - mid[-1])]])
    return 10.0 ** e if log else e


def plot_metric_line(ax, x, y, *, label=None, marker="o"):
    """The metric ``y`` over one axis ``x`` (sorted by ``x``; NaN leaves a gap).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    x, y : array_like
        Axis positions and metric values.
    label : str, optional
        Legend entry.
    marker : str
        Marker of the points (``""`` for none).

    Returns
    -------
    matplotlib.lines.Line2D
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    order = np.argsort(x, kind="stable")
    (line,) = ax.plot(x[order], y[order], marker=marker, ms=3, lw=1.2, label=label)
    return line


def plot_metric_scatter(ax, x, y, *, label=None):
    """The metric ``y`` at every point's ``x`` (several points may share an ``x``).

    Returns
    -------
    matplotlib.collections.PathCollection
    """
    return ax.scatter(np.asarray(x, dtype=float), np.asarray(y, dtype=float), s=8,
                      label=label)


def plot_metric_map(ax, x, y, z, *, grid: bool, norm=None, logx=False, logy=False):
    """The metric ``z`` over two axes: cells of a grid, or coloured points.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    x, y, z : array_like
        Positions on both axes and the metric, one entry per point.
    grid : bool
        The points form a product grid: draw cells (``pcolormesh``); else coloured points.
    norm : matplotlib.colors.Normalize, optional
        Shared colour scale.
    logx, logy : bool
        Log axes (the cell edges are then geometric midpoints).

    Returns
    -------
    matplotlib.cm.ScalarMappable
        For a colour bar.
    """
    x, y, z = (np.asarray(a, dtype=float) for a in (x, y, z))
    ax.set_facecolor(NAN_COLOR)  # cells without a value (never converged, failed)
    if not grid:
        return ax.scatter(x, y, c=z, s=14, norm=norm, cmap="viridis")
    xs, ys = np.unique(x), np.unique(y)
    cells = np.full((ys.size, xs.size), np.nan)
    cells[np.searchsorted(ys, y), np.searchsorted(xs, x)] = z
    return ax.pcolormesh(_edges(xs, logx), _edges(ys, logy), np.ma.masked_invalid(cells),
                         norm=norm, cmap="viridis", shading="flat")


def _title(metric: str, keys: list[str]) -> str:
    if len(keys) == 1:
        return f"{metric} over {keys[0]}"
    if len(keys) == 2:
        return f"{metric} over {keys[0]} and {keys[1]}"
    return (f"{metric} against {keys[0]} only ({len(keys)} axes swept: "
            f"each point is drawn at its {keys[0]})")


def sweep_figure(rows: list[dict], keys: list[str], metric: str, labels: list[str], *,
                 grid: bool = True):
    """The figure of a sweep's metric.

    Parameters
    ----------
    rows : list of dict
        Rows of sweep.csv (the axis values under ``keys``, ``label`` and ``metric``).
    keys : list of str
        The swept axes, in order.
    metric : str
        The column drawn.
    labels : list of str
        Controllers, in order (one line each, or one map panel each).
    grid : bool
        The points form a product grid (two axes: cells rather than coloured points).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.colors import Normalize

    z_all = np.array([r[metric] for r in rows], dtype=float)
    xs_all, xcats = _positions([r[keys[0]] for r in rows])
    masks = {lab: np.array([r["label"] == lab for r in rows]) for lab in labels}
    if len(keys) != 2:
        fig = Figure(figsize=(7.0, 4.2), layout="constrained")
        ax = fig.subplots()
        for lab, mask in masks.items():
            if len(keys) == 1:
                plot_metric_line(ax, xs_all[mask], z_all[mask], label=lab,
                                 marker="o" if mask.sum() <= 60 else "")
            else:
                plot_metric_scatter(ax, xs_all[mask], z_all[mask], label=lab)
        _axis(ax, "x", keys[0], xs_all, xcats)
        ax.set_ylabel(metric)
        ax.grid(True, which="both", alpha=0.3)
        if len(labels) > 1:
            ax.legend(fontsize=8)
        ax.set_title(_title(metric, keys), fontsize=9)
        return fig
    finite = z_all[np.isfinite(z_all)]
    norm = Normalize(*(finite.min(), finite.max()) if finite.size else (0.0, 1.0))
    cols = 1 if len(labels) == 1 else 2
    nrows = math.ceil(len(labels) / cols)
    fig = Figure(figsize=(5.2 * cols, 4.0 * nrows), layout="constrained")
    axes = fig.subplots(nrows, cols, squeeze=False).ravel()
    ys_all, ycats = _positions([r[keys[1]] for r in rows])
    logx = xcats is None and _log(xs_all)
    logy = ycats is None and _log(ys_all)
    mappable = None
    for ax, lab in zip(axes, labels, strict=False):
        mask = masks[lab]
        mappable = plot_metric_map(ax, xs_all[mask], ys_all[mask], z_all[mask],
                                   grid=grid, norm=norm, logx=logx, logy=logy)
        _axis(ax, "x", keys[0], xs_all, xcats)
        _axis(ax, "y", keys[1], ys_all, ycats)
        ax.set_title(lab if len(labels) > 1 else _title(metric, keys), fontsize=9)
    for ax in axes[len(labels):]:
        ax.set_visible(False)
    fig.colorbar(mappable, ax=axes[:len(labels)].tolist(), label=metric)
    if np.isnan(z_all).any():
        fig.supxlabel("grey: no value (NaN: never converged, or failed)", fontsize=8)
    if len(labels) > 1:
        fig.suptitle(_title(metric, keys), fontsize=10)
    return fig
