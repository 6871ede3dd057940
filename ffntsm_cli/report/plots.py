"""Plotting functions: each takes an ``ax``, draws one thing and returns the artists it drew.

None of them creates figures or calls ``plt.show()`` (python-control's model);
:mod:`ffntsm_cli.report.figures` composes them into the saved files, and a notebook user can
compose them too::

    fig, ax = plt.subplots()
    plot_tracking_error(ax, traj, unit="rad")

Labels are mathtext (``$e_1$ (rad)``). Long solid time series are
:class:`~ffntsm_cli.report.decimate.MinMaxLine`: min/max-decimated when drawn, at the pixel
columns of the file they are drawn into (visually lossless: the drawn envelope is kept, every
sample stays in the line's data); ``decimate=False`` draws every sample.
"""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator

from ffntsm_cli.report.decimate import plot_decimated
from ffntsm_cli.report.style import REFERENCE_COLOR, line_style

#: Axis label of time.
TIME_LABEL = "$t$ (s)"


def _unit(u: str) -> str:
    return f" ({u})" if u else ""


def _window(t, window):
    """Index slice of the samples of ``t`` inside ``window`` (all of them for None)."""
    if window is None:
        return slice(None)
    lo, hi = np.searchsorted(t, window[0], "left"), np.searchsorted(t, window[1], "right")
    return slice(int(lo), int(hi))


def plot_series(ax, t, y, *, decimate: bool = True, **kw):
    """One time series ``y(t)``, min/max-decimated when drawn (at the pixel columns drawn into).

    Only solid lines are decimated: a dash pattern is laid along the path's length, which
    decimation shortens, so a decimated dashed line would shift its dashes (the pixel
    difference would be the dashes' phase, not the envelope). The long chattering inputs are
    solid; the dashed curves are smooth and few.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    t, y : array_like
        Time (non-decreasing) and values.
    decimate : bool
        Draw only the first, last, smallest and largest sample of each pixel column
        (:class:`~ffntsm_cli.report.decimate.MinMaxLine`; solid lines only).
    **kw
        Passed to :meth:`~matplotlib.axes.Axes.plot`.

    Returns
    -------
    matplotlib.lines.Line2D
    """
    if decimate and kw.get("ls", kw.get("linestyle", "-")) in ("-", "solid"):
        return plot_decimated(ax, t, y, **kw)
    (line,) = ax.plot(t, y, **kw)
    return line


def plot_tracking_error(ax, traj, *, label=None, unit: str = "", style=0, window=None,
                        decimate: bool = True):
    """``e1(t)`` of one trajectory.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    traj : Trajectory
        The run.
    label : str, optional
        Legend entry (default: the trajectory's label).
    unit : str
        Unit of ``x1``.
    style : int
        Index into :data:`~ffntsm_cli.report.style.LINE_STYLES` (the curve's colour and dashes).
    window : (float, float), optional
        Draw only the samples with ``t`` in this interval (a zoom).
    decimate : bool
        See :func:`plot_series`.

    Returns
    -------
    list of matplotlib.lines.Line2D
    """
    w = _window(traj.t, window)
    line = plot_series(ax, traj.t[w], traj.column("e1")[w], decimate=decimate,
                       label=label or traj.label, lw=1.2, **line_style(style))
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(f"$e_1${_unit(unit)}")
    return [line]


def plot_states(ax, traj, *, names=("x1", "x2"), units=("", ""), decimate: bool = True):
    """``x1(t)``, ``x2(t)`` against the reference ``x1d(t)``.

    ``ax``, ``traj`` and ``decimate`` are those of :func:`plot_tracking_error`.

    Parameters
    ----------
    names, units : (str, str)
        Names and units of the two states (legend entries and the axis label).

    Returns
    -------
    list of matplotlib.lines.Line2D
        Reference, ``x1``, ``x2``.
    """
    ref = plot_series(ax, traj.t, traj.x1d, decimate=decimate, color=REFERENCE_COLOR,
                      ls=(0, (4.0, 2.0)), lw=1.0, label="$x_{1d}$ (reference)")
    def named(symbol, name, plain):
        return symbol if name == plain else f"{symbol}: {name}"

    x1 = plot_series(ax, traj.t, traj.column("x1"), decimate=decimate, lw=1.2,
                     label=named("$x_1$", names[0], "x1"), **line_style(0))
    x2 = plot_series(ax, traj.t, traj.column("x2"), decimate=decimate, lw=1.0,
                     label=named("$x_2$", names[1], "x2"), **line_style(2))
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(f"$x_1${_unit(units[0])}, $x_2${_unit(units[1])}")
    return [ref, x1, x2]


def plot_phase(ax, traj, *, units=("", "")):
    """Phase portrait ``e2`` against ``e1``, with the start marked.

    ``ax`` and ``traj`` are those of :func:`plot_tracking_error`.

    Parameters
    ----------
    units : (str, str)
        Units of ``x1`` and ``x2``.

    Returns
    -------
    list of matplotlib.lines.Line2D
        The trajectory and the start marker.
    """
    e1, e2 = traj.column("e1"), traj.column("e2")
    (path,) = ax.plot(e1, e2, lw=1.0, label="trajectory", **line_style(0))
    (start,) = ax.plot(e1[:1], e2[:1], "o", ms=4, mfc="white", mec="black",
                       label="start $(e_1(0), e_2(0))$")
    ax.set_xlabel(f"$e_1${_unit(units[0])}")
    ax.set_ylabel(f"$e_2${_unit(units[1])}")
    return [path, start]


def control_signal(traj) -> tuple[str, str]:
    """The input a control figure shows: ``("u_applied", label)`` when the run recorded the
    input the plant received (a control period, a delay or an actuator), else ``("u", ...)``
    (the controller's command is then what the plant received)."""
    if getattr(traj, "u_applied", None) is not None:  # a joint's view has none
        return "u_applied", "applied $u$"
    return "u", "$u$"


def plot_control(ax, traj, *, unit: str = "", window=None, decimate: bool = True):
    """Control input ``u(t)``: the applied input when the run recorded one
    (:func:`control_signal`).

    The parameters are those of :func:`plot_tracking_error` (``unit``: of the input).

    Returns
    -------
    list of matplotlib.lines.Line2D
    """
    w = _window(traj.t, window)
    name, label = control_signal(traj)
    line = plot_series(ax, traj.t[w], traj.column(name)[w], decimate=decimate, lw=0.8,
                       label=label, **line_style(0))
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(f"{label}{_unit(unit)}")
    return [line]


#: Axis label of frequency.
FREQUENCY_LABEL = "$f$ (Hz)"


def spectrum_label(unit: str = "", applied: bool = False) -> str:
    """The y label of a PSD of the input: ``PSD of $u$ (N$^2$/Hz)`` (``1/Hz`` without a
    unit), ``$u_\\mathrm{applied}$`` when it is the applied input of a realistic loop."""
    name = "$u_\\mathrm{applied}$" if applied else "$u$"
    return f"PSD of {name} ({unit}$^2$/Hz)" if unit else f"PSD of {name} (1/Hz)"


def plot_spectrum(ax, f, psd, *, label=None, unit: str = "", style=0, applied: bool = False):
    """A power spectral density on log-log axes (the bins at ``f > 0`` with ``psd > 0``).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    f, psd : array_like
        Frequencies (Hz) and density (units of u^2/Hz),
        :func:`ffntsm_cli.model.chattering.input_spectrum`.
    label : str, optional
        Legend entry.
    unit : str
        Unit of the input.
    style : int
        Index into :func:`~ffntsm_cli.report.style.line_style`.
    applied : bool
        The density is the applied input's (the y label says so).

    Returns
    -------
    list of matplotlib.lines.Line2D
    """
    f, psd = np.asarray(f, dtype=float), np.asarray(psd, dtype=float)
    keep = (f > 0) & (psd > 0) & np.isfinite(psd)
    (line,) = ax.plot(f[keep], psd[keep], lw=0.9, label=label, **line_style(style))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(FREQUENCY_LABEL)
    ax.set_ylabel(spectrum_label(unit, applied))
    return [line]


def zoom_inset(ax, bounds, xlim, ylim, *, connect: bool = True):
    """An inset axes of ``ax`` showing ``xlim`` x ``ylim``, its region marked on ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The parent axes.
    bounds : (float, float, float, float)
        ``x0, y0, width, height`` of the inset in ``ax``'s axes coordinates.
    xlim, ylim : (float, float)
        The zoomed region in data coordinates.
    connect : bool
        Draw the lines joining the marked region to the inset (else only the region's frame).

    Returns
    -------
    matplotlib.axes.Axes
        The inset (draw into it with the plot functions above, ``decimate`` off or on).
    """
    inset = ax.inset_axes(bounds, xlim=xlim, ylim=ylim)
    inset.tick_params(labelsize=6.5, length=2.0, pad=1.5)
    inset.xaxis.set_major_locator(MaxNLocator(5))
    inset.yaxis.set_major_locator(MaxNLocator(4))
    inset.set_xlim(*xlim)
    inset.set_ylim(*ylim)
    style = {"edgecolor": REFERENCE_COLOR, "alpha": 0.9, "lw": 0.6}
    if connect:
        ax.indicate_inset_zoom(inset, **style)
    else:
        ax.indicate_inset((xlim[0], ylim[0], xlim[1] - xlim[0], ylim[1] - ylim[0]), **style)
    return inset
