"""Plotting of a Monte Carlo study's figures (the data: :mod:`ffntsm_cli.app.robustness_figures`).

The ``plot_*`` functions take an ``ax`` and draw one thing from plain arrays (python-control's
model: nothing here computes a statistic beyond what a box plot draws); the ``*_figure``
functions compose them into the saved figures, in the style of :mod:`ffntsm_cli.report.style`
(fixed margins, legends above the axes, never on the data).
"""

from __future__ import annotations

import math

import numpy as np

from ffntsm_cli.report.plots import TIME_LABEL
from ffntsm_cli.report.style import (
    LEGEND_ROW,
    MARGINS,
    REFERENCE_COLOR,
    fixed_margins,
    legend_above,
    line_style,
    new_figure,
)

PANEL = "abcdefghijklmnopqrstuvwxyz"
#: A box plot's axis turns logarithmic when its largest value exceeds its smallest positive
#: one by this factor.
LOG_RATIO = 30.0
#: The CDF's axis reaches a nominal bound up to this many times the largest convergence time.
BOUND_REACH = 5.0


def _unit(u: str) -> str:
    return f" ({u})" if u else ""


def plot_box(ax, groups, ylabel: str):
    """Box plots of groups of values side by side.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    groups : list of (str, ndarray, str)
        ``(label, values, note)``: the tick label is the label over the note (what the values
        leave out). An empty group draws no box.
    ylabel : str
        The axis label, with its unit.

    Returns
    -------
    dict
        :meth:`~matplotlib.axes.Axes.boxplot`'s artists.
    """
    data = [np.asarray(v, dtype=float) if len(v) else np.array([np.nan]) for _, v, _ in groups]
    art = ax.boxplot(data, whis=(5, 95), widths=0.5, patch_artist=True,
                     medianprops={"color": "k", "lw": 1.2},
                     flierprops={"marker": ".", "ms": 3, "mec": REFERENCE_COLOR})
    for i, box in enumerate(art["boxes"]):
        box.set_facecolor(line_style(i)["color"])
        box.set_alpha(0.45)
    ax.set_xticks(range(1, len(groups) + 1),
                  [f"{lab}\n{note}" if note else lab for lab, _, note in groups])
    ax.set_ylabel(ylabel)
    values = np.concatenate([d[np.isfinite(d)] for d in data] or [np.array([])])
    pos = values[values > 0]
    if pos.size and pos.max() > LOG_RATIO * pos.min():
        ax.set_yscale("log")
    ax.grid(axis="x", visible=False)
    return art


def box_figure(panels, u_unit: str, *, dpi: float):
    """Convergence time and TV per controller, one panel each, box plots (whiskers at the 5th
    and 95th percentiles, the samples beyond them as dots).

    Parameters
    ----------
    panels : list of two lists of (str, ndarray, str)
        The groups of :func:`plot_box` for the convergence time, then the TV.
    u_unit : str
        The input's unit (TV has it).
    dpi : float
        The resolution it will be saved at.
    """
    fig = new_figure((6.5, 5.6), dpi)
    axes = fig.subplots(2, 1)
    fixed_margins(fig, 2, 1, {**MARGINS, "top": 0.3, "bottom": 0.55, "hgap": 0.9})
    titles = ("(a) convergence time (first entry into the band)", "(b) total variation of u")
    labels = ("$t_c$ (s)", f"TV{_unit(u_unit)}")
    for ax, groups, title, label in zip(axes, panels, titles, labels, strict=True):
        plot_box(ax, groups, label)
        ax.set_title(title, y=1.0, pad=4.0)
    return fig


def plot_envelope(ax, t, p5, p50, p95, *, style: int = 0):
    """The median of ``|e1|`` and its p5-p95 band over the samples.

    Returns
    -------
    list of Artist
        The band and the median, with their legend labels.
    """
    st = line_style(style)
    band = ax.fill_between(t, p5, p95, color=st["color"], alpha=0.25, lw=0,
                           label="5th-95th percentile")
    (line,) = ax.plot(t, p50, color=st["color"], lw=1.2, label="median")
    return [line, band]


def envelope_figure(t, envelopes: dict, notes: dict, threshold: float, unit: str, *,
                    dpi: float, ylabel: str | None = None):
    """The envelope of ``|e1(t)|`` per controller, one panel each, log axis, with the band.

    Parameters
    ----------
    t : ndarray
        The grid's times (s).
    envelopes : dict of str to dict
        Per controller: ``n`` and ``abs_e1_p5``, ``abs_e1_p50``, ``abs_e1_p95`` on ``t``
        (:func:`ffntsm_cli.app.robustness_envelope.quantiles`).
    notes : dict of str to str
        Per controller, what its title says after the label (the samples used and left out).
    threshold : float
        The band ``metrics.threshold`` (drawn as a line).
    unit : str
        The unit of ``e1``.
    dpi : float
        The resolution it will be saved at.
    ylabel : str, optional
        The y axis' label; default ``$|e_1|$`` with ``unit`` (an n-joint study's envelope is
        of the norm ``|e|``).
    """
    n = len(envelopes)
    cols = 1 if n == 1 else 2
    rows = math.ceil(n / cols)
    fig = new_figure((3.6 * cols, 2.5 * rows + 0.3), dpi)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    fixed_margins(fig, rows, cols, {**MARGINS, "top": MARGINS["top"] + 0.05,
                                    "left": 0.75, "right": 0.3})
    handles = []
    floor = threshold * 1e-3
    for i, (ax, (label, env)) in enumerate(zip(axes, envelopes.items(), strict=False)):
        lo = np.maximum(env["abs_e1_p5"], floor)
        drawn = plot_envelope(ax, t, lo, np.maximum(env["abs_e1_p50"], floor),
                              np.maximum(env["abs_e1_p95"], floor), style=i)
        band = ax.axhline(threshold, color=REFERENCE_COLOR, ls="--", lw=0.8,
                          label=f"band {threshold:g} {unit}".rstrip())
        handles = handles or [drawn[0], drawn[1], band]
        ax.set_yscale("log")
        ax.set_ylim(bottom=floor)
        ax.set_xlim(float(t[0]), float(t[-1]))
        note = notes.get(label, f"n = {env['n']}")
        ax.set_title(f"({PANEL[i]}) {label}: {note}", y=1.0, pad=4.0)
        ax.set_xlabel(TIME_LABEL)
        ax.set_ylabel(ylabel or f"$|e_1|${_unit(unit)}")
    for ax in axes[n:]:
        ax.set_visible(False)
    legend_above(fig, handles)
    return fig


def plot_cdf(ax, x, share, t_end: float, *, label: str, style: int = 0):
    """An empirical CDF as a step plot from ``(0, 0)``, held to ``t_end``.

    Returns
    -------
    list of Artist
    """
    xs = np.concatenate([[0.0], x, [max(t_end, float(x[-1]) if x.size else 0.0)]])
    ys = np.concatenate([[0.0], share, [share[-1] if share.size else 0.0]])
    (line,) = ax.step(xs, ys, where="post", label=label, **line_style(style))
    return [line]


def cdf_figure(curves, *, dpi: float):
    """The empirical CDF of the convergence time per controller, each nominal bound marked.

    Parameters
    ----------
    curves : list of (str, ndarray, ndarray, float or None)
        ``(label, x, share, t_max)``: :func:`ffntsm_cli.app.robustness_figures.ecdf` and the
        controller's nominal bound (None without one). The axis reaches the bounds up to
        :data:`BOUND_REACH` times the largest convergence time; a bound on it is a dotted
        line of the curve's colour, and the legend gives every bound's value.
    dpi : float
        The resolution it will be saved at.
    """
    from matplotlib.lines import Line2D

    finite = [float(x[-1]) for _, x, _, _ in curves if x.size]
    last = max(finite) if finite else 1.0
    bounds = [b for *_, b in curves if b is not None and b <= BOUND_REACH * last]
    t_end = 1.05 * max([last, *bounds])
    handles = []
    for i, (label, x, share, t_max) in enumerate(curves):
        shown = t_max is not None and t_max <= t_end
        text = (f"{label} (no bound)" if t_max is None else
                f"{label} ($T_{{max}}$ = {t_max:.3g} s{'' if shown else ', off the axis'})")
        handles.append((i, text, x, share, t_max if shown else None))
    entries = len(handles) + 1
    ncol = min(3, entries)
    rows = math.ceil(entries / ncol)
    fig = new_figure((6.5, 3.4 + LEGEND_ROW * rows), dpi)
    ax = fig.subplots()
    fixed_margins(fig, 1, 1, {**MARGINS, "top": 0.15 + LEGEND_ROW * rows})
    drawn = []
    for i, text, x, share, t_max in handles:
        drawn += plot_cdf(ax, x, share, t_end, label=text, style=i)
        if t_max is not None:
            ax.axvline(t_max, color=line_style(i)["color"], ls=":", lw=1.0)
    drawn.append(Line2D([], [], color=REFERENCE_COLOR, ls=":", lw=1.0,
                        label="nominal bound $T_{max}$"))
    ax.set_xlim(0.0, t_end)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("share of samples with $t_c \\leq t$")
    legend_above(fig, drawn, ncol=ncol)
    return fig
