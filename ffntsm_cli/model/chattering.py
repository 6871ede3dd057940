"""Chattering of a sampled input ``u(t_i)``, measured: pure functions of the record.

* :func:`tv_per_second`: the total variation (eq. (41), ``sum |u_{i+1} - u_i|``) divided by
  the record's duration ``t_end - t_0``; comparable across horizons.
* :func:`mean_abs_rate`: the mean over the intervals of ``|u_{i+1} - u_i|/(t_{i+1} - t_i)``.
  On a uniform record this is the same number as :func:`tv_per_second` (both are
  ``TV/((n - 1) dt)``); they differ only when the samples are unevenly spaced.
* :func:`energy_share_above`: the share of the input's energy above a cut-off frequency,
  from Welch's power spectral density (``scipy.signal.welch``; P. Welch, "The use of fast
  Fourier transform for the estimation of power spectra", IEEE Trans. Audio Electroacoust.
  15(2), 1967).
* :func:`time_at_limit`: the share of time the input sits at the actuator's limit.

Each returns ``nan`` for a record of fewer than two samples. :func:`chatter_metrics` gives
the four columns of metrics.csv (:data:`CHATTER_METRICS`, ``metrics.chattering``) on the
samples that TV and effort use, and :func:`power_spectrum` the PSD behind the share (the
``spectrum`` figure). Overview: docs/robustness.md#chattering-measures and
docs/robustness.md#chattering-measured.
"""

from __future__ import annotations

import math

import numpy as np

from ffntsm_cli.model.metrics import Metric, sample_indices

#: The chattering columns of metrics.csv (after the response metrics, with
#: ``metrics.chattering``), computed on the applied input (docs/robustness.md).
CHATTER_METRICS: tuple[Metric, ...] = (
    Metric("tv_per_s", "[u] s^-1", "total variation (41) of the applied input per second"),
    Metric("mean_abs_dudt", "[u] s^-1", "mean |du/dt| of the applied input over the intervals"),
    Metric("hf_share", "", "share of the applied input's energy above metrics.chatter_cutoff_hz "
                           "(Welch PSD)"),
    Metric("at_limit_share", "", "share of time the applied input is at actuator.limit "
                                 "(empty without a limit)"),
)
#: The names of :data:`CHATTER_METRICS`, in order.
CHATTER_NAMES: tuple[str, ...] = tuple(m.name for m in CHATTER_METRICS)
#: Cut-off frequency of :func:`energy_share_above` when ``metrics.chatter_cutoff_hz`` is not
#: set, Hz: ten times the 1 Hz scale of a closed loop that converges in about a second, and
#: far below the 500 Hz Nyquist frequency of a 1 ms record.
DEFAULT_CUTOFF_HZ = 10.0

#: Frequency bins of Welch's estimate per cut-off frequency at least (the default segment).
BINS_PER_CUTOFF = 8
#: Fraction of a tone's energy that the Hann window leaks more than 4 bins away from it, at
#: most (tests/test_chattering.py computes it from the window's spectrum).
HANN_LEAKAGE_4_BINS = 7e-6


def _record(u, t):
    u = np.asarray(u, dtype=float)
    t = np.asarray(t, dtype=float)
    if u.shape != t.shape or u.ndim != 1:
        raise ValueError(f"u and t must be 1-D arrays of one length (got {u.shape}, {t.shape})")
    return u, t


def tv_per_second(u, t) -> float:
    """Total variation per second, ``sum |u_{i+1} - u_i| / (t_end - t_0)``, in units of u/s.

    Parameters
    ----------
    u : array_like
        The input at the sample times.
    t : array_like
        Sample times, increasing, s.

    Returns
    -------
    float
    """
    u, t = _record(u, t)
    if u.size < 2:
        return math.nan
    return float(np.sum(np.abs(np.diff(u))) / (t[-1] - t[0]))


def mean_abs_rate(u, t) -> float:
    """Mean of ``|du/dt|`` over the intervals, ``mean_i |u_{i+1} - u_i| / (t_{i+1} - t_i)``
    (units of u/s; equal to :func:`tv_per_second` when the samples are evenly spaced)."""
    u, t = _record(u, t)
    if u.size < 2:
        return math.nan
    return float(np.mean(np.abs(np.diff(u)) / np.diff(t)))


def default_nperseg(n: int, dt: float, cutoff_hz: float) -> int:
    """Welch's segment length: the smallest power of two that gives at least
    :data:`BINS_PER_CUTOFF` bins below the cut-off (bin width ``1/(nperseg dt)`` at most
    ``cutoff_hz / 8``), and at most the record's ``n`` samples."""
    want = BINS_PER_CUTOFF / (cutoff_hz * dt)
    return int(min(n, 2 ** math.ceil(math.log2(max(want, 2.0)))))


def energy_share_above(u, dt: float, cutoff_hz: float, nperseg: int | None = None) -> float:
    """The share of the input's energy above ``cutoff_hz``.

    Definition: with ``P_k`` Welch's one-sided power spectral density of ``u - mean(u)``
    (the mean over the whole record) at the bin frequencies ``f_k = k/(nperseg dt)`` (Hann
    window, segments overlapping by half, no further detrending),
    ``share = sum_{f_k > cutoff} P_k / sum_k P_k``: the fraction of the variance of ``u``
    carried by frequencies above the cut-off. (Removing each segment's own mean instead, as
    ``scipy.signal.welch`` does by default, would also remove part of every tone within a few
    bins of 0.) A constant input has no energy anywhere: its share is 0. A cut-off at or above
    the Nyquist frequency ``1/(2 dt)`` gives 0.

    Accuracy: for a sum of sines, ``sum_i A_i^2/2`` over the tones above the cut-off divided
    by the sum over all tones, to within :data:`HANN_LEAKAGE_4_BINS` per tone of the total
    when every tone lies at least 4 bins from the cut-off, from 0 and from the Nyquist
    frequency, and the tones at least 8 bins from each other (the Hann window's leakage).
    Closer than that, a tone's energy spreads over its neighbouring bins (2 bins: 2.6e-4 of
    it beyond; 1 bin: 4%).

    Parameters
    ----------
    u : array_like
        The input, sampled every ``dt`` seconds.
    dt : float
        Sample period, s.
    cutoff_hz : float
        Cut-off frequency, Hz, ``> 0``.
    nperseg : int, optional
        Welch's segment length (default :func:`default_nperseg`).

    Returns
    -------
    float
        In ``[0, 1]``.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim != 1:
        raise ValueError(f"u must be a 1-D array (got shape {u.shape})")
    if not (dt > 0 and cutoff_hz > 0):
        raise ValueError(f"dt and cutoff_hz must be positive (got {dt!r}, {cutoff_hz!r})")
    if u.size < 2:
        return math.nan
    if cutoff_hz >= 0.5 / dt:
        return 0.0
    f, p = power_spectrum(u, dt, cutoff_hz, nperseg)
    total = float(np.sum(p))
    if total == 0.0:
        return 0.0
    return float(np.sum(p[f > cutoff_hz]) / total)


def power_spectrum(u, dt: float, cutoff_hz: float, nperseg: int | None = None):
    """Welch's one-sided power spectral density of ``u - mean(u)``, as
    :func:`energy_share_above` computes it.

    Parameters
    ----------
    u : array_like
        The input, sampled every ``dt`` seconds (at least two samples).
    dt : float
        Sample period, s.
    cutoff_hz : float
        The cut-off that sizes the segment (:func:`default_nperseg`), Hz.
    nperseg : int, optional
        Welch's segment length.

    Returns
    -------
    (f, psd) : tuple of ndarray
        Frequencies ``k/(nperseg dt)`` in Hz and the density in units of u^2/Hz (Hann window,
        half-overlapping segments, no detrending of the segments); ``sum(psd) * df`` is the
        variance of ``u`` (the one-sided estimate's bins at 0 and Nyquist counted once).
    """
    u = np.asarray(u, dtype=float)
    n = default_nperseg(u.size, dt, cutoff_hz) if nperseg is None else int(nperseg)
    from scipy import signal  # here: importing scipy.signal costs a run about 2 s

    return signal.welch(u - np.mean(u), fs=1.0 / dt, nperseg=n, detrend=False)


def time_at_limit(u, t, limit: float, rtol: float = 1e-9) -> float:
    """The share of time the input is at the actuator's limit.

    Each sample is held until the next (zero-order hold): the share is
    ``sum_i (t_{i+1} - t_i) [|u_i| >= limit (1 - rtol)] / (t_end - t_0)`` over the intervals.
    ``rtol`` absorbs the rounding of a value computed at the limit. An infinite limit (no
    saturation) gives 0.

    Parameters
    ----------
    u, t : array_like
        The applied input and the sample times.
    limit : float
        The actuator's limit ``|u| <= limit``, ``> 0``.
    rtol : float
        Relative tolerance.

    Returns
    -------
    float
        In ``[0, 1]``.
    """
    u, t = _record(u, t)
    if u.size < 2:
        return math.nan
    at = np.abs(u[:-1]) >= limit * (1.0 - rtol)
    return float(np.sum(np.diff(t) * at) / (t[-1] - t[0]))


def applied_input(tr) -> np.ndarray:
    """The input the plant received in a record: ``u_applied`` when the loop recorded it
    (sampling, delay, actuator, sensor), else ``u`` (the ideal loop, where the two are one).

    ``tr`` is a :class:`~ffntsm_cli.engine.results.Trajectory` or anything with its
    ``column(name)`` and ``u_applied``.
    """
    return tr.column("u_applied") if getattr(tr, "u_applied", None) is not None \
        else tr.column("u")


def chatter_samples(t, u, dt: float, sample_step: float | None = None,
                    window: tuple[float, float] | None = None):
    """The samples the chattering measures use: those of TV and effort, ``sample_step``
    apart inside ``window`` (:func:`~ffntsm_cli.model.metrics.sample_indices`).

    Returns
    -------
    (t, u, step) : tuple
        Their times and values, and their spacing, s.
    """
    t = np.asarray(t, dtype=float)
    idx = sample_indices(t, dt, sample_step, window)
    step = dt if sample_step is None else sample_step
    return t[idx], np.asarray(u, dtype=float)[idx], step


def input_spectrum(t, u, dt: float, cutoff_hz: float, sample_step: float | None = None,
                   window: tuple[float, float] | None = None):
    """:func:`power_spectrum` of the samples of :func:`chatter_samples` (the ``spectrum``
    figure): the PSD whose share above ``cutoff_hz`` is ``hf_share``.

    Returns
    -------
    (f, psd) : tuple of ndarray
        Hz and units of u^2/Hz; empty for fewer than two samples.
    """
    _, us, step = chatter_samples(t, u, dt, sample_step, window)
    if us.size < 2:
        return np.empty(0), np.empty(0)
    return power_spectrum(us, step, cutoff_hz)


def chatter_metrics(t, u, dt: float, *, cutoff_hz: float, limit: float | None = None,
                    sample_step: float | None = None,
                    window: tuple[float, float] | None = None) -> dict[str, float | None]:
    """The chattering columns of one trajectory (:data:`CHATTER_METRICS`).

    Every measure uses the samples of TV and effort (:func:`chatter_samples`), so that
    ``tv_per_s`` is the ``tv`` of those samples divided by their duration when ``u`` is the
    signal ``tv`` measures.

    Parameters
    ----------
    t, u : ndarray
        Recorded time and input (:func:`applied_input`).
    dt : float
        Spacing of the record.
    cutoff_hz : float
        Cut-off of :func:`energy_share_above`, Hz.
    limit : float, optional
        ``actuator.limit``; without it ``at_limit_share`` is None (an empty cell).
    sample_step, window : optional
        As for :func:`~ffntsm_cli.model.metrics.compute_metrics`.

    Returns
    -------
    dict
        ``tv_per_s`` and ``mean_abs_dudt`` (units of u per second), ``hf_share`` and
        ``at_limit_share`` (in ``[0, 1]``).
    """
    ts, us, step = chatter_samples(t, u, dt, sample_step, window)
    share = energy_share_above(us, step, cutoff_hz) if us.size >= 2 else math.nan
    return {"tv_per_s": tv_per_second(us, ts), "mean_abs_dudt": mean_abs_rate(us, ts),
            "hf_share": share,
            "at_limit_share": None if limit is None else time_at_limit(us, ts, limit)}
