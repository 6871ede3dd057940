"""Compose the plotting functions into the saved figures (the paper's Figures 3-6 layouts).

Figures are built as :class:`matplotlib.figure.Figure` objects with the Agg canvas, never
through pyplot's global state.
"""

from __future__ import annotations

import math
from pathlib import Path

from matplotlib.figure import Figure

from ffntsm_cli.report import plots

PANEL = "abcdefghijklmnopqrstuvwxyz"


def _grid(n: int):
    cols = 1 if n == 1 else 2
    return math.ceil(n / cols), cols


def _panels(trajs, title_fn, draw, size=(5.0, 3.2)):
    rows, cols = _grid(len(trajs))
    fig = Figure(figsize=(size[0] * cols, size[1] * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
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
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.subplots()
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
