"""Chattering measures on inputs whose answer is known by hand: sums of sines (energy share
A_i^2/2 above a cut-off, TV of a sine), a saturated sine (time at the limit)."""

import math

import numpy as np
import pytest
from scipy import signal

from ffntsm_cli.model.chattering import (
    HANN_LEAKAGE_4_BINS,
    default_nperseg,
    energy_share_above,
    mean_abs_rate,
    time_at_limit,
    tv_per_second,
)
from ffntsm_cli.model.elementary import sat

DT = 1e-3
T = np.arange(20_000) * DT  # 20 s at 1 kHz


def _tones(tones, offset=0.0):
    return offset + sum(a * np.sin(2 * np.pi * f * T + ph) for f, a, ph in tones)


def _share_by_hand(tones, cutoff):
    return sum(a * a / 2 for f, a, _ in tones if f > cutoff) / sum(a * a / 2 for _, a, _ in tones)


def test_hann_leakage_constant_is_what_the_window_leaks():
    n = 1024
    spectrum = np.abs(np.fft.fft(signal.get_window("hann", n), 2**22)) ** 2
    bins = np.abs(np.fft.fftfreq(2**22) * n)
    far = spectrum[bins > 4].sum() / spectrum.sum()  # both sides of the tone
    assert far / 2 <= HANN_LEAKAGE_4_BINS < far


def _spread_tones(cutoff, bin_hz, rng):
    """Tones off the bin centres, 4.3 bins or more from 0, the cut-off and the Nyquist
    frequency and 8 bins apart, below and above the cut-off, random amplitudes and phases."""
    k_cut, k_nyq = cutoff / bin_hz, 0.5 / DT / bin_hz
    below = np.arange(4.3, k_cut - 4.0, 8.0)
    above = np.arange(k_cut + 4.3, k_nyq - 4.0, 8.0)[:6]
    ks = np.concatenate([below, above])
    return [(k * bin_hz, a, ph) for k, a, ph in zip(ks, rng.uniform(0.05, 2.0, ks.size),
                                                      rng.uniform(0, 2 * np.pi, ks.size),
                                                      strict=True)]


@pytest.mark.parametrize(("cutoff", "nperseg"), [(20.0, 2048), (20.0, None), (100.0, None),
                                                 (3.0, None)])
def test_energy_share_of_a_sum_of_sines_equals_the_hand_computation(cutoff, nperseg):
    """Tones at least 4 bins from the cut-off and from 0 and 8 bins apart: within the stated
    tolerance (leakage per tone), whatever the offset, amplitudes and phases."""
    n = default_nperseg(T.size, DT, cutoff) if nperseg is None else nperseg
    tones = _spread_tones(cutoff, 1 / (n * DT), np.random.default_rng(int(cutoff)))
    assert any(f < cutoff for f, _, _ in tones) and any(f > cutoff for f, _, _ in tones)
    got = energy_share_above(_tones(tones, offset=3.0), DT, cutoff, nperseg)
    want = _share_by_hand(tones, cutoff)
    assert abs(got - want) <= len(tones) * HANN_LEAKAGE_4_BINS, (got, want)


def test_a_tone_at_the_cut_off_is_split_and_the_tolerance_does_not_hold():
    """The tolerance needs the 4-bin margin: a tone half a bin from the cut-off puts a sizeable
    part of its energy on the other side (the check is able to fail)."""
    n = default_nperseg(T.size, DT, 20.0)
    bin_hz = 1 / (n * DT)
    tones = [(5.0, 1.0, 0.0), (20.0 + 0.5 * bin_hz, 1.0, 0.0)]
    got = energy_share_above(_tones(tones), DT, 20.0)
    assert abs(got - _share_by_hand(tones, 20.0)) > 0.01


def test_energy_share_limits():
    assert energy_share_above(np.full(1000, 4.0), DT, 10.0) == 0.0  # no fluctuation
    assert energy_share_above(_tones([(50.0, 1.0, 0.0)]), DT, 500.0) == 0.0  # Nyquist
    assert math.isnan(energy_share_above([1.0], DT, 10.0))
    # white noise: a flat spectrum, so the share of the bins above the cut-off (the one-sided
    # estimate counts the bins at 0 and at the Nyquist frequency once, the others twice),
    # within the estimate's scatter (about 0.2% here)
    w = np.random.default_rng(0).normal(size=200_000)
    f = np.fft.rfftfreq(default_nperseg(w.size, DT, 100.0), DT)
    weight = np.where((f == 0) | (f == f[-1]), 0.5, 1.0)
    flat = weight[f > 100.0].sum() / weight.sum()
    assert abs(energy_share_above(w, DT, 100.0) - flat) < 0.005
    with pytest.raises(ValueError, match="positive"):
        energy_share_above(w, DT, 0.0)


def test_default_segment_gives_eight_bins_below_the_cut_off():
    for cutoff in (0.7, 5.0, 20.0, 123.0):
        n = default_nperseg(10**7, DT, cutoff)
        assert n & (n - 1) == 0  # a power of two
        assert cutoff / (1 / (n * DT)) >= 8 > cutoff / (2 / (n * DT))
    assert default_nperseg(100, DT, 0.7) == 100


def test_tv_per_second_of_a_sine_and_the_mean_rate():
    """``A sin(2 pi f t)`` over whole periods, sampled on its extrema: TV = 4 A per period,
    so TV per second = 4 A f; on evenly spaced samples the mean |du/dt| is the same."""
    a, f = 1.5, 5.0  # 200 samples per period: the peaks are samples
    u = a * np.sin(2 * np.pi * f * T[:4001])
    tv = tv_per_second(u, T[:4001])
    assert tv == pytest.approx(4 * a * f, rel=1e-12)
    assert mean_abs_rate(u, T[:4001]) == pytest.approx(tv, rel=1e-12)
    # unevenly spaced: the mean of the rates, not TV over the duration
    t = np.array([0.0, 1.0, 3.0])
    u = np.array([0.0, 1.0, 2.0])
    assert tv_per_second(u, t) == pytest.approx(2 / 3)
    assert mean_abs_rate(u, t) == pytest.approx((1.0 + 0.5) / 2)
    assert math.isnan(tv_per_second([1.0], [0.0]))


def test_time_at_limit_of_a_saturated_sine():
    """``sat(A sin(2 pi f t), L)``: over whole periods the share of time at the limit is
    ``1 - (2/pi) arcsin(L/A)``; sampled, within one sample per crossing of the limit."""
    a, lim, f = 2.0, 1.2, 3.0
    t = T[:10_001]
    u = sat(a * np.sin(2 * np.pi * f * t), lim)
    share = time_at_limit(u, t, lim)
    want = 1 - 2 / math.pi * math.asin(lim / a)
    crossings = 4 * f * (t[-1] - t[0])
    assert abs(share - want) <= crossings * DT / (t[-1] - t[0])
    assert time_at_limit(u, t, math.inf) == 0.0
    assert time_at_limit(u, t, 2 * a) == 0.0
    assert time_at_limit(np.full(5, -lim), np.arange(5.0), lim) == 1.0


def test_a_run_without_chattering_metrics_does_not_import_scipy_signal():
    """scipy.signal (about 2 s to import) is imported by the Welch estimate itself, not by
    the modules every run loads (the runner, its metric rows, this module)."""
    import subprocess
    import sys

    code = ("import sys, ffntsm_cli.app.runner, ffntsm_cli.model.chattering;"
            "print('scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"
