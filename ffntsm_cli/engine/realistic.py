"""The realistic loop's input path: sampling, delay and actuator (issue 12; docs/robustness.md).

With :attr:`~ffntsm_cli.engine.options.SimulationOptions.realistic` on, the fixed-step loop
(:func:`ffntsm_cli.engine.loop.run`) evaluates the controller at the sample instants only,
every ``period`` steps (``t_m = m period dt``), and between them holds what it computed
(zero-order hold). At sample ``m`` the command ``u_m`` goes through

1. a **delay line** of ``delay`` samples (:func:`command`): the command applied at sample
   ``m`` is ``u_{m - delay}``, copied (0 before the first one arrives, ``m < delay``);
2. the **actuator** (:func:`ffntsm_cli.model.actuator.actuator_update`, once per control
   period with ``dt = period dt``): dead zone, lag, limit, rate limit,

and the plant integrates with the result, the **applied input**, held over the period. The
loop records it after the controller's state (:data:`ffntsm_cli.engine.results.APPLIED`);
``u`` stays the command (the metrics are computed on it, with or without the realistic loop).

The **sensors** (issue 12, "Sensors"; :func:`measure`): at each sample the controller sees
the measured state ``y = quantize(x + std w, q)`` per state, the plant integrating the true
``x``. The noise ``w`` of state ``c`` (channel ``c``: 0 for ``x1``, 1 for ``x2``) at sample
``m`` of trajectory ``tid`` is the counter-based draw ``(seed, tid, m, c)`` of
:mod:`ffntsm_cli.model.noise`: standard normal, or uniform on ``[-sqrt(3), sqrt(3)]`` (unit
variance), so a trajectory's noise is the same whatever batch or chunk it runs in. The
sensor is off when its vector's kind is 0 (a run-time test, in the realistic branch only).
When only ``x1`` is measured, ``x2`` comes from an estimator run on the measured ``x1`` at the
samples (:func:`estimate`): a plugin of :mod:`ffntsm_cli.model.estimators.base` (Levant's
differentiator by default), whose parameters travel in the sensor vector and whose functions
the kernel binds as globals (:func:`estimator_functions`).

Without it (``realistic`` false: a constant of the kernel module, where numba prunes the
branch; the numpy loop skips the same branch) the loop is the ideal one, operation for
operation. Like :mod:`ffntsm_cli.engine.steps` the functions are in ufunc style
(:mod:`ffntsm_cli.model.jit`): the delay line is ``(delay + 1,)`` in the kernel (one
trajectory) and ``(delay + 1, N)`` in the numpy loop.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.model.actuator import actuator_start, actuator_update, actuator_vector
from ffntsm_cli.model.estimators.base import MAX_PARAMS, MAX_STATES
from ffntsm_cli.model.estimators.levant import Levant
from ffntsm_cli.model.jit import jitable
from ffntsm_cli.model.noise import (
    lowpass_coefficient,
    lowpass_update,
    normal,
    quantize,
    uniform,
)

__all__ = ["NOISE_KINDS", "actuator_start", "command", "control_args", "delay_line",
           "estimate", "estimator_functions", "line_reset", "measure", "sensor_args",
           "sensor_vector"]

#: The sensor's noise kinds, by their code in :func:`sensor_vector` (0: no sensor model).
NOISE_KINDS = {"gaussian": 1, "uniform": 2}
#: The code of uniform noise in the vector (a float, as the vector holds it).
UNIFORM = float(NOISE_KINDS["uniform"])
#: ``sqrt(3)``: uniform noise on ``[-sqrt(3) std, sqrt(3) std]`` has the standard deviation
#: ``std``.
SQRT3 = 1.7320508075688772


def delay_line(delay: int, n: int | None = None) -> np.ndarray:
    """A delay line of ``delay`` samples at rest: ``(delay + 1,)`` zeros, or ``(delay + 1, n)``
    for a batch of ``n`` (the numpy loop)."""
    return np.zeros(delay + 1 if n is None else (delay + 1, n))


@jitable
def line_reset(line):
    """Zero the delay line (before a trajectory: the commands before ``t = 0`` are 0)."""
    line[:] = 0.0


@jitable
def command(line, m, delay, u, state, h, act):
    """Sample ``m``: ``u`` into the delay line, the command of sample ``m - delay`` out and
    through the actuator over the period ``h`` (s).

    Parameters
    ----------
    line : ndarray
        The delay line, ``delay + 1`` slots (:func:`delay_line`); slot ``m mod (delay + 1)``
        receives ``u``, and slot ``(m + 1) mod (delay + 1)`` holds ``u_{m - delay}``.
    m, delay : int
        The sample's number and the delay in samples.
    u : float or ndarray
        The controller's command at sample ``m``.
    state : tuple
        The actuator's state (:func:`ffntsm_cli.model.actuator.actuator_start`).
    h : float
        The control period, s.
    act : ndarray
        ``[limit, rate_limit, lag, dead_zone]``
        (:func:`ffntsm_cli.model.actuator.actuator_vector`).

    Returns
    -------
    (u_applied, state) : tuple
        The input applied over ``[t_m, t_m + h)`` and the actuator's next state.
    """
    slots = delay + 1
    line[m % slots] = u
    state, ua = actuator_update(state, line[(m + 1) % slots], h, act)
    return ua, state


def sensor_vector(noise: str = "gaussian", std=(0.0, 0.0), quantization=(0.0, 0.0),
                  levant=None, tau=(0.0, 0.0), estimator=None) -> np.ndarray:
    """The sensor's parameter vector of :func:`measure` and :func:`estimate`:
    ``[kind, std_x1, std_x2, q_x1, q_x2, tau_x1, tau_x2, est, x2_index, p_0 .. p_7]``
    (``kind``: :data:`NOISE_KINDS`; ``tau`` the time constants of the band-limited noise, 0:
    white; ``est`` 1 when ``x2`` is estimated, ``x2_index`` the component of the estimator's
    state that is ``x2`` and ``p`` its parameter vector, padded with zeros to
    :data:`~ffntsm_cli.model.estimators.base.MAX_PARAMS`).

    Parameters
    ----------
    noise : {"gaussian", "uniform"}
        The noise's distribution.
    std : (float, float)
        Standard deviation of the noise on ``x1`` and ``x2`` (``>= 0``).
    quantization : (float, float)
        Quantization steps of ``x1`` and ``x2`` (``>= 0``; 0: none).
    levant : (float, float, float) or None
        ``(L, lambda1, lambda0)``: shorthand for ``estimator=(1, (L, lambda1, lambda0))``,
        Levant's differentiator (:class:`~ffntsm_cli.model.differentiator.LevantParams`).
    tau : (float, float)
        Time constants (s) of the noise on ``x1`` and ``x2``: the white draws go through the
        variance-keeping first-order low-pass filter
        :func:`~ffntsm_cli.model.noise.lowpass_update` (corner frequency ``1/(2 pi tau)``);
        0: white noise, the draws themselves.
    estimator : (int, sequence of float) or None
        ``(x2_index, p)`` of the estimator that gives ``x2``
        (:class:`~ffntsm_cli.model.estimators.base.Estimator`), or None (and no ``levant``):
        ``x2`` measured.
    """
    if levant is not None:
        estimator = (Levant.x2_index, levant)
    est = [0.0] * (2 + MAX_PARAMS)
    if estimator is not None:
        index, p = int(estimator[0]), [float(v) for v in estimator[1]]
        if not 0 <= index < MAX_STATES or len(p) > MAX_PARAMS:
            raise ValueError(f"estimator: x2_index in [0, {MAX_STATES}) and at most "
                             f"{MAX_PARAMS} parameters expected, got {index} and {len(p)}")
        est = [1.0, float(index), *p, *[0.0] * (MAX_PARAMS - len(p))]
    return np.array([float(NOISE_KINDS[noise]), *map(float, std), *map(float, quantization),
                     *map(float, tau), *est])


#: Positions in :func:`sensor_vector`: the noise's time constants, the estimator's flag, the
#: index of its ``x2`` and its first parameter.
TAU1, TAU2, EST, EST_X2, EST_P = 5, 6, 7, 8, 9
#: Length of :func:`sensor_vector`.
NSENSOR = EST_P + MAX_PARAMS
#: The sensor vector of no sensor model (kind 0): the controller sees the true state.
SENSOR_OFF = np.zeros(NSENSOR)
#: The estimator functions of a loop without a named one (never called then: ``est`` is 0).
DEFAULT_ESTIMATOR = Levant.functions()


def estimator_functions(options) -> tuple:
    """``(start, update)`` of the estimator named by ``options.estimator`` (an entry point of
    ``ffntsm.estimators``), :data:`DEFAULT_ESTIMATOR` when none is."""
    name = getattr(options, "estimator", None)
    if name is None:
        return DEFAULT_ESTIMATOR
    from ffntsm_cli.model import registry

    return registry.plugins(registry.ESTIMATORS)[name].functions()


@jitable
def draw(kind, seed, tid, m, channel):
    """The unit-variance noise draw ``(seed, tid, m, channel)``: standard normal
    (``kind`` 1) or uniform on ``[-sqrt(3), sqrt(3)]`` (``kind`` 2)."""
    if kind == UNIFORM:
        return SQRT3 * (2.0 * uniform(seed, tid, m, channel) - 1.0)
    return normal(seed, tid, m, channel)


@jitable
def measure(sen, seed, tid, m, y1, y2, n1, n2, a1, a2):
    """The measured state at sample ``m``: ``quantize(x + std n, q)`` per state, where ``n``
    is the white draw ``w`` of the sample, or with ``tau > 0`` the band-limited noise
    ``n_m = a n_{m-1} + sqrt(1 - a^2) w_m`` (:func:`~ffntsm_cli.model.noise.lowpass_update`,
    started stationary at ``n_0 = w_0``; ``a = exp(-h/tau)`` for the control period ``h``,
    :func:`noise_poles`).

    Parameters
    ----------
    sen : ndarray
        :func:`sensor_vector`, ``[kind, std_x1, std_x2, q_x1, q_x2]``.
    seed : int
        The noise seed, ``>= 0``.
    tid : int or ndarray of int
        The trajectory's index in the run (an array of them on the numpy path).
    m : int
        The sample's number.
    y1, y2 : float or ndarray
        The true state.
    n1, n2 : float or ndarray
        The unit-variance noise of the previous sample (any value at ``m = 0``).
    a1, a2 : float
        The filters' poles (:func:`noise_poles`; 0: white).

    Returns
    -------
    (ym1, ym2, n1, n2) : tuple
        The measured state and this sample's unit-variance noise.
    """
    kind = sen[0]
    w1, w2 = draw(kind, seed, tid, m, 0), draw(kind, seed, tid, m, 1)
    if m > 0 and a1 > 0.0:
        w1 = lowpass_update(n1, w1, a1)
    if m > 0 and a2 > 0.0:
        w2 = lowpass_update(n2, w2, a2)
    ym1 = quantize(y1 + sen[1] * w1, sen[3])
    ym2 = quantize(y2 + sen[2] * w2, sen[4])
    return ym1, ym2, w1, w2


@jitable
def noise_poles(sen, h):
    """The poles ``a = exp(-h/tau)`` of the band-limited noise of the sensor vector ``sen``
    sampled every ``h`` seconds (0 for white noise; :func:`ffntsm_cli.model.noise.
    lowpass_coefficient`)."""
    return lowpass_coefficient(h, sen[TAU1]), lowpass_coefficient(h, sen[TAU2])


@jitable
def estimate_start(est_start, sen, y1):
    """The estimator's state before the first sample (its type: numba's, of the loop's
    variable), ``est_start(y1, p)``; sample 0 of :func:`estimate` starts it again."""
    return est_start(y1, sen[EST_P:])


@jitable
def estimate(est_start, est_update, sen, m, ym1, d, h):
    """Sample ``m`` of the estimator on the measured ``x1`` (``sen[EST] != 0``).

    ``m = 0`` starts it, ``d = est_start(ym1, p)``; later samples take one step
    ``d = est_update(d, ym1, h, p)`` (Levant's differentiator:
    :func:`ffntsm_cli.model.estimators.levant.levant_estimator_update`, one explicit Euler
    step with the sample of this instant held), so the estimate at sample ``m`` has seen the
    measurement of sample ``m``. ``p``: the estimator's block of the sensor vector.

    Returns
    -------
    (d, x2) : tuple
        The estimator's state and its component ``sen[EST_X2]``, the estimate of ``x2`` the
        controller gets.
    """
    p = sen[EST_P:]
    if m == 0:
        d = est_start(ym1, p)
    else:
        d = est_update(d, ym1, h, p)
    return d, d[int(sen[EST_X2])]


def control_args(options) -> tuple:
    """``(period, delay, act)`` of the realistic loop for
    :class:`~ffntsm_cli.engine.options.SimulationOptions` ``options``: the control period in
    steps, the delay in samples, the actuator's vector."""
    act = actuator_vector() if options.actuator is None else np.array(options.actuator, float)
    return options.control_steps, options.control_delay, act


def sensor_args(options, tid) -> tuple:
    """``(sen, seed, tid)`` of the realistic loop (:func:`measure`) for ``options`` and the
    trajectories' indices ``tid`` in the run (:data:`SENSOR_OFF` without a sensor)."""
    sen = SENSOR_OFF if options.sensor is None else np.array(options.sensor, float)
    return sen, options.sensor_seed, tid
