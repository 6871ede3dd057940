"""Compose the plotting functions into the saved figures (the paper's Figures 3-6 layouts).

Figures are built as :class:`matplotlib.figure.Figure` objects with the Agg canvas, never
through pyplot's global state. Their margins are fixed in inches (:func:`fixed_margins`)
rather than computed by a layout engine: constrained layout measured every tick label again
and took about 40% of the rendering time of ``ffntsm run``.
"""

from __future__ import annotations

import math
from pathlib import Path

from matplotlib.figure import Figure

from ffntsm_cli.report import plots
from ffntsm_cli.report.base import Report, RunOutputs

PANEL = "abcdefghijklmnopqrstuvwxyz"
#: Margins in inches: left (y label and ticks), right, bottom (x label), top (title), and
#: the gaps between panel columns and rows (a y label / an x label plus the next title).
MARGINS = {"left": 0.75, "right": 0.2, "bottom": 0.5, "top": 0.35, "wgap": 0.8, "hgap": 0.8}


def fixed_margins(fig, rows: int, cols: int, margins=MARGINS) -> None:
    """Place a ``rows x cols`` grid of axes with margins given in inches.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure whose axes come from ``fig.subplots(rows, cols)``.
    rows, cols : int
        The grid.
    margins : dict
        Inches: ``left``, ``right``, ``bottom``, ``top``, ``wgap``, ``hgap``.
    """
    w, h = fig.get_size_inches()
    m = margins
    ax_w = (w - m["left"] - m["right"] - (cols - 1) * m["wgap"]) / cols
    ax_h = (h - m["bottom"] - m["top"] - (rows - 1) * m["hgap"]) / rows
    fig.subplots_adjust(left=m["left"] / w, right=1.0 - m["right"] / w,
                        bottom=m["bottom"] / h, top=1.0 - m["top"] / h,
                        wspace=m["wgap"] / ax_w, hspace=m["hgap"] / ax_h)


def _grid(n: int):
    cols = 1 if n == 1 else 2
    return math.ceil(n / cols), cols


def _panels(trajs, title_fn, draw, size=(5.0, 3.2)):
    rows, cols = _grid(len(trajs))
    fig = Figure(figsize=(size[0] * cols, size[1] * rows))
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    fixed_margins(fig, rows, cols)
    for i, (ax, tr) in enumerate(zip(axes, trajs, strict=False)):
        draw(ax, tr)
        ax.set_title(title_fn(i, tr), fontsize=9)
    for ax in axes[len(trajs):]:
        ax.set_visible(False)
    return fig


def _title(i, tr, controllers):
    name = controllers.get(tr.label, tr.label)
    prefix = f"({PANEL[i]}) " if len(controllers) > 1 else ""
    return f"{prefix}{name}"


def tracking_error_figure(trajs, plant, controllers):
    """All tracking errors on one axis (Figure 3)."""
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.subplots()
    fixed_margins(fig, 1, 1)
    for tr in trajs:
        plots.plot_tracking_error(ax, tr, label=controllers.get(tr.label, tr.label),
                                  unit=plant.units[0])
    ax.axhline(0.0, color="k", lw=0.5)
    ax.legend(fontsize=8)
    ax.set_title("Tracking error of each controller", fontsize=10)
    return fig


def build(kind: str, trajs, plant, controllers: dict[str, str]):
    """The Figure of a given kind.

    Parameters
    ----------
    kind : {"tracking_error", "states", "phase", "control"}
        Which figure.
    trajs : list of Trajectory
        Successful runs.
    plant : Plant
        For state names and units.
    controllers : dict
        Label -> display name.

    Returns
    -------
    matplotlib.figure.Figure
    """
    def title(i, tr):
        return _title(i, tr, controllers)

    if kind == "tracking_error":
        return tracking_error_figure(trajs, plant, controllers)
    if kind == "states":
        return _panels(trajs, title, lambda ax, tr: plots.plot_states(
            ax, tr, names=plant.state_names, units=plant.units[:2]))
    if kind == "phase":
        return _panels(trajs, title, lambda ax, tr: plots.plot_phase(ax, tr, units=plant.units[:2]))
    if kind == "control":
        return _panels(trajs, title, lambda ax, tr: plots.plot_control(ax, tr, unit=plant.units[2]))
    raise ValueError(f"unknown figure kind {kind!r}")


def save(fig, path: Path) -> None:
    """Save a figure as PNG without a timestamp or software version in its metadata."""
    fig.savefig(path, dpi=110, metadata={"Software": None})


class FiguresReport(Report):
    """The figures named in ``output.figures`` (the layouts of the paper's Figures 3-6)."""

    writes = "figures/<output.figures>.png: tracking error, states, phase, control"

    @classmethod
    def wants(cls, experiment) -> bool:
        return bool(experiment.output.figures)

    @classmethod
    def write(cls, run: RunOutputs) -> None:
        ok = [run.trajs[c.label] for c in run.controllers if c.label in run.trajs]
        if not ok:
            return
        (run.directory / "figures").mkdir()
        names = {c.label: c.label for c in run.controllers}
        for kind, fname in run.experiment.output.figures.items():
            save(build(kind, ok, run.plant, names), run.directory / "figures" / fname)
