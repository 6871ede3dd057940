"""Compose the plotting functions into the saved figures (the paper's Figures 3-6 layouts).

Figures are built as :class:`matplotlib.figure.Figure` objects with the Agg canvas, never
through pyplot's global state, in the shared style of :mod:`ffntsm_cli.report.style`. Their
margins are fixed in inches (:func:`fixed_margins`) rather than computed by a layout engine:
constrained layout measured every tick label again and took about 40% of the rendering time.
Legends sit above the axes (outside the data); Figure 3 has a zoom inset on the steady state
and Figure 6 one on a :data:`ZOOM_SECONDS` window of each input. The ``spectrum`` figure is
the PSD of each input on log-log axes (:func:`spectrum_figure`).

The format of a file follows its name (:data:`FORMATS`); PNG files are written at
``output.dpi``, and ``output.format`` writes every figure once more in another format.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from ffntsm_cli.config.models import DEFAULT_DPI, FIGURE_FORMATS
from ffntsm_cli.model import chattering
from ffntsm_cli.report import plots
from ffntsm_cli.report.base import Report, RunOutputs
from ffntsm_cli.report.style import (
    LEGEND_ROW,
    MARGINS,
    REFERENCE_COLOR,
    figure_style,
    fixed_margins,
    legend_above,
    new_figure,
)
from ffntsm_cli.report.template import FigurePool

PANEL = "abcdefghijklmnopqrstuvwxyz"
#: File formats a figure can be written in (from its file name's extension), and the
#: resolution of PNG files unless ``output.dpi`` says otherwise.
FORMATS, DPI = FIGURE_FORMATS, DEFAULT_DPI
#: Length of the zoom window of Figure 6 (s), starting at :data:`ZOOM_AT` of the horizon.
ZOOM_SECONDS = 0.2
ZOOM_AT = 0.7
#: Figure 3's inset starts where every ``|e1|`` stays below this fraction of its peak.
STEADY_FRACTION = 0.05


def _grid(n: int):
    cols = 1 if n == 1 else 2
    return math.ceil(n / cols), cols


def _legend_above(fig, handles) -> None:
    legend_above(fig, handles)


def _panels(trajs, title_fn, draw, size=(4.6, 2.9), dpi=DPI, legend=True, pool=None):
    rows, cols = _grid(len(trajs))
    top = 0.25 if legend else 0.0
    fig, axes = (pool or FigurePool()).subplots((size[0] * cols, size[1] * rows + top), dpi,
                                               rows, cols)
    fixed_margins(fig, rows, cols, {**MARGINS, "top": MARGINS["top"] - 0.25 + top})
    handles = []
    for i, (ax, tr) in enumerate(zip(axes, trajs, strict=False)):
        drawn = draw(ax, tr)
        handles = handles or drawn
        ax.set_title(title_fn(i, tr), y=1.0, pad=4.0)  # a fixed y: no layout pass
    for ax in axes[len(trajs):]:
        ax.set_visible(False)
    return fig, axes[:len(trajs)], handles


def _title(i, tr, controllers):
    name = controllers.get(tr.label, tr.label)
    prefix = f"({PANEL[i]}) " if len(controllers) > 1 else ""
    return f"{prefix}{name}"


def _range(*arrays, pad: float):
    """``(lo, hi)`` of the finite values of ``arrays``, widened by ``pad`` of the span."""
    v = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays])
    v = v[np.isfinite(v)]
    lo, hi = (float(v.min()), float(v.max())) if v.size else (-1.0, 1.0)
    span = hi - lo if hi > lo else max(abs(hi), 1e-12)
    return lo - pad * span, hi + pad * span


def steady_window(trajs, fraction: float = STEADY_FRACTION):
    """The time window of Figure 3's inset: from when every ``|e1|`` stays small to the end.

    Each trajectory has settled, for this purpose, after its last sample with ``|e1|`` above
    ``fraction`` of its own peak; the window starts at the latest such time (rounded up to
    0.5 s, and no later than 80% of the horizon) and ends at the horizon.

    Returns
    -------
    (float, float)
    """
    t_end = max(float(tr.t[-1]) for tr in trajs)
    start = 0.0
    for tr in trajs:
        e = np.abs(tr.column("e1"))
        big = np.flatnonzero(e > fraction * np.nanmax(e)) if np.isfinite(e).any() else []
        if len(big):
            start = max(start, float(tr.t[min(big[-1] + 1, tr.t.size - 1)]))
    return min(math.ceil(start * 2.0) / 2.0, 0.8 * t_end), t_end


def tracking_error_figure(trajs, plant, controllers, *, dpi=DPI, decimate=True):
    """All tracking errors on one axis, with a zoom inset on the steady state (Figure 3)."""
    fig = new_figure((6.5, 3.6), dpi)
    ax = fig.subplots()
    fixed_margins(fig, 1, 1, {**MARGINS, "top": 0.35})
    unit = plant.units[0]
    handles = []
    for i, tr in enumerate(trajs):
        handles += plots.plot_tracking_error(ax, tr, label=controllers.get(tr.label, tr.label),
                                             unit=unit, style=i, decimate=decimate)
    ax.axhline(0.0, color="k", lw=0.5)
    window = steady_window(trajs)
    w = [plots._window(tr.t, window) for tr in trajs]
    ylim = _range(*(tr.column("e1")[s] for tr, s in zip(trajs, w, strict=True)), pad=0.15)
    # The errors decay towards zero: the inset goes on the side they start away from.
    upper = np.nanmean([tr.column("e1")[0] for tr in trajs]) >= 0
    inset = plots.zoom_inset(ax, [0.40, 0.36 if upper else 0.09, 0.57, 0.55], window, ylim)
    for i, tr in enumerate(trajs):
        plots.plot_tracking_error(inset, tr, unit=unit, style=i, window=window,
                                  decimate=decimate)
    inset.axhline(0.0, color="k", lw=0.4)
    inset.set_xlabel("")
    inset.set_ylabel("")
    inset.set_title(f"steady state, {window[0]:g}-{window[1]:g} s", fontsize=7, y=1.0, pad=2)
    _legend_above(fig, handles)
    return fig


def control_figure(trajs, plant, title, *, dpi=DPI, decimate=True, pool=None):
    """The input of each controller, each with a :data:`ZOOM_SECONDS` zoom inset (Figure 6)."""
    unit = plant.units[2]
    fig, axes, _ = _panels(trajs, title, lambda ax, tr: plots.plot_control(
        ax, tr, unit=unit, decimate=decimate), dpi=dpi, legend=False, pool=pool)
    t_end = max(float(tr.t[-1]) for tr in trajs)
    t0 = round(ZOOM_AT * t_end, 1)
    window = (t0, min(t0 + ZOOM_SECONDS, t_end))
    for ax, tr in zip(axes, trajs, strict=True):
        u = tr.column(plots.control_signal(tr)[0])
        lo, hi = _range(u, pad=0.04)
        ticks = [v for v in ax.get_yticks() if lo <= v <= hi]
        ax.set_ylim(lo, hi + 0.95 * (hi - lo))  # headroom: the inset sits above the data
        ax.set_yticks(ticks)  # ticks on the data only, none beside the inset
        zoomed = _range(u[plots._window(tr.t, window)], pad=0.12)
        inset = plots.zoom_inset(ax, [0.1, 0.64, 0.86, 0.32], window, zoomed, connect=False)
        plots.plot_control(inset, tr, unit=unit, window=window, decimate=decimate)
        inset.set_xlabel("")
        inset.set_ylabel("")
    return fig


#: Most legend entries per row of the spectrum figure.
SPECTRUM_LEGEND_COLUMNS = 4


def spectrum_figure(trajs, plant, controllers, *, metrics=None, dpi=DPI):
    """The PSD of each controller's input on one log-log axis, the cut-off marked.

    The density is :func:`ffntsm_cli.model.chattering.input_spectrum` of the applied input
    (:func:`~ffntsm_cli.model.chattering.applied_input`) on the samples of TV and effort
    (``metrics.sample_step``, ``metrics.window``): the spectrum whose share above
    ``metrics.chatter_cutoff_hz`` is the ``hf_share`` column of metrics.csv.

    Parameters
    ----------
    trajs : list of Trajectory
        Successful runs.
    plant : Plant
        For the input's unit.
    controllers : dict
        Label -> display name.
    metrics : MetricsConfig, optional
        The cut-off, sample step and window (default: the cut-off
        :data:`~ffntsm_cli.model.chattering.DEFAULT_CUTOFF_HZ`, every sample).
    dpi : float
        Resolution.

    Returns
    -------
    matplotlib.figure.Figure
    """
    cutoff = chattering.DEFAULT_CUTOFF_HZ if metrics is None else metrics.cutoff_hz
    step = None if metrics is None else metrics.sample_step
    window = None if metrics is None else metrics.window
    entries = len(trajs) + 1
    rows = math.ceil(entries / SPECTRUM_LEGEND_COLUMNS)
    ncol = math.ceil(entries / rows)  # rows as full as they can be
    fig = new_figure((6.5, 3.6 + LEGEND_ROW * (rows - 1)), dpi)
    ax = fig.subplots()
    fixed_margins(fig, 1, 1, {**MARGINS, "top": 0.15 + LEGEND_ROW * rows})
    unit = plant.units[2]
    applied = any(getattr(tr, "u_applied", None) is not None for tr in trajs)
    handles = []
    for i, tr in enumerate(trajs):
        f, psd = chattering.input_spectrum(tr.t, chattering.applied_input(tr), tr.dt, cutoff,
                                           step, window)
        handles += plots.plot_spectrum(ax, f, psd, label=controllers.get(tr.label, tr.label),
                                       unit=unit, style=i, applied=applied)
    handles.append(ax.axvline(cutoff, color=REFERENCE_COLOR, lw=0.8, ls=":",
                              label=f"cut-off {cutoff:g} Hz"))
    legend_above(fig, handles, ncol, by_rows=True)
    return fig


def build(kind: str, trajs, plant, controllers: dict[str, str], *, dpi: float = DPI,
          decimate: bool = True, pool: FigurePool | None = None, metrics=None):
    """The Figure of a given kind.

    Parameters
    ----------
    kind : {"tracking_error", "states", "phase", "control", "spectrum"}
        Which figure.
    trajs : list of Trajectory
        Successful runs.
    plant : Plant
        For state names and units.
    controllers : dict
        Label -> display name.
    dpi : float
        The resolution the figure will be saved at (decimation draws to its pixel columns).
    decimate : bool
        Min/max-decimate long lines (:mod:`ffntsm_cli.report.decimate`).
    pool : FigurePool, optional
        Where the panel figures come from (a figure given back to it after saving is reused
        by the next one of the same grid); default: a new figure.
    metrics : MetricsConfig, optional
        The ``metrics:`` section (the spectrum's cut-off, sample step and window).

    Returns
    -------
    matplotlib.figure.Figure
    """
    def title(i, tr):
        return _title(i, tr, controllers)

    if kind == "tracking_error":
        return tracking_error_figure(trajs, plant, controllers, dpi=dpi, decimate=decimate)
    if kind == "spectrum":
        return spectrum_figure(trajs, plant, controllers, metrics=metrics, dpi=dpi)
    if kind == "control":
        return control_figure(trajs, plant, title, dpi=dpi, decimate=decimate, pool=pool)
    if kind == "states":
        fig, _, handles = _panels(trajs, title, lambda ax, tr: plots.plot_states(
            ax, tr, names=plant.state_names, units=plant.units[:2], decimate=decimate), dpi=dpi,
            pool=pool)
    elif kind == "phase":
        fig, _, handles = _panels(trajs, title, lambda ax, tr: plots.plot_phase(
            ax, tr, units=plant.units[:2]), dpi=dpi, pool=pool)
    else:
        raise ValueError(f"unknown figure kind {kind!r}")
    _legend_above(fig, handles)
    return fig


#: Metadata left out so that the same figure gives the same bytes (no date, no version).
_METADATA = {"pdf": {"Creator": None, "Producer": None, "CreationDate": None},
             "svg": {"Creator": None, "Date": None}}
#: zlib level of PNG files: Pillow's default (6) takes 1.4x as long for files 8% smaller
#: (Figures 3-6 of sip_compare as RGB: 147 ms and 686 KB at 6, 106 ms and 745 KB at 3).
PNG_COMPRESS_LEVEL = 3


def save(fig, path: Path, dpi: float | None = None) -> None:
    """Save a figure in the format of its file name, without a timestamp or software version.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : Path
        ``*.png``, ``*.pdf`` or ``*.svg`` (:data:`FORMATS`).
    dpi : float, optional
        Resolution of a PNG (and of any raster part of a PDF or SVG, and the columns at which
        long lines are decimated: :mod:`ffntsm_cli.report.decimate`); default: the figure's.
    """
    dpi = fig.dpi if dpi is None else dpi
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ValueError(f"{path}: a figure is written as one of {', '.join(FORMATS)}")
    import matplotlib as mpl

    # The style applies to the draw too (the figure may be saved outside its builder's style);
    # a fixed salt makes the SVG's element ids the same on every run.
    with figure_style(), mpl.rc_context({"svg.hashsalt": "ffntsm"}):
        if fmt == "png":
            save_png(fig, path, dpi)
        else:
            fig.savefig(path, dpi=dpi, format=fmt, metadata=_METADATA[fmt])


def save_png(fig, path: Path, dpi: float) -> None:
    """Draw ``fig`` on the Agg canvas at ``dpi`` and write it as a PNG (no text chunks).

    The pixels are those of ``fig.savefig(path, dpi=dpi)``, stored in the smallest PNG colour
    type that holds them exactly (:func:`png_image`), at zlib level :data:`PNG_COMPRESS_LEVEL`.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    old = fig.dpi
    try:
        fig.set_dpi(dpi)
        # A figure drawn before keeps its canvas: the renderer (and its caches of text
        # metrics and parsed mathtext) is reused when the size is the same.
        canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
        # Every figure's renderer parses mathtext with one parser, so that a label parsed for
        # one figure is not parsed again for the next (its cache is keyed by the text, dpi and
        # font, not by the figure).
        canvas.get_renderer().mathtext_parser = _mathtext_parser()
        canvas.draw()
        image = png_image(np.asarray(canvas.buffer_rgba()))
        image.save(path, format="png", dpi=(dpi, dpi), compress_level=PNG_COMPRESS_LEVEL)
    finally:
        fig.set_dpi(old)


@functools.cache
def _mathtext_parser():
    """The mathtext parser of the Agg renderer (its "path" output), shared by the renderers
    of :func:`save_png`."""
    from matplotlib.mathtext import MathTextParser

    return MathTextParser("path")


def png_image(rgba):
    """A Pillow image of an RGBA buffer in the smallest colour type that keeps every pixel.

    Greyscale (``L``) when every pixel is opaque with equal red, green and blue (Figures 5 and
    6: black curves on white), RGB when every pixel is opaque (the report's figures have a
    white background), else RGBA. Each step down is a third or a quarter less data for zlib
    and for Pillow's per-row filter choice, which is most of the encoding time.
    """
    from PIL import Image

    r, g, b, a = (rgba[..., i] for i in range(4))
    if a.min() < 255:
        return Image.fromarray(np.ascontiguousarray(rgba))
    if np.array_equal(r, g) and np.array_equal(g, b):
        return Image.fromarray(np.ascontiguousarray(r))
    return Image.fromarray(np.ascontiguousarray(rgba[..., :3]))


def file_names(fname: str, fmt: str | None) -> list[str]:
    """``fname``, and the same stem in format ``fmt`` when that is another format."""
    if fmt and Path(fname).suffix.lower() != f".{fmt}":
        return [fname, f"{Path(fname).stem}.{fmt}"]
    return [fname]


def figure_files(output) -> list[tuple[str, str]]:
    """``(kind, file name)`` of every figure file of ``output``, extra format included."""
    return [(kind, name) for kind, fname in output.figures.items()
            for name in file_names(fname, output.format)]


def save_for(fig, directory: Path, fname: str, output) -> list[str]:
    """Save ``fig`` as ``directory / fname`` at ``output.dpi``, and once more in
    ``output.format``; the names written."""
    names = file_names(fname, output.format)
    for name in names:
        save(fig, directory / name, dpi=output.dpi)
    return names


def write_figures(directory: Path, output, trajs, plant, names, *, decimate: bool = True,
                  metrics=None):
    """Write the figures of ``output`` (``figures``, ``dpi``, ``format``) into ``directory``
    (``metrics``: the ``metrics:`` section, for the spectrum).

    Each figure is built once and saved in every format asked for; figures with the same grid
    of panels are drawn into the same figure, one after the other
    (:class:`~ffntsm_cli.report.template.FigurePool`).
    """
    pool = FigurePool()
    with figure_style():
        for kind, fname in output.figures.items():
            fig = build(kind, trajs, plant, names, dpi=output.dpi, decimate=decimate, pool=pool,
                        metrics=metrics)
            save_for(fig, directory, fname, output)
            pool.release(fig)


class FiguresReport(Report):
    """The figures named in ``output.figures`` (the layouts of the paper's Figures 3-6)."""

    writes = ("figures/<output.figures>: tracking error, states, phase, control, spectrum "
              "(.png at output.dpi, .pdf or .svg; output.format: one more format)")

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
        write_figures(run.directory / "figures", run.experiment.output, ok, run.plant, names,
                      metrics=run.experiment.metrics)
