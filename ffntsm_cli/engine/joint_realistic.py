"""The realistic closed loop of an n-joint plant, on numpy (issue 13, "the robustness study").

The n-joint counterpart of the one-joint realistic loop (:mod:`ffntsm_cli.engine.loop`,
:mod:`ffntsm_cli.engine.realistic`; docs/robustness.md), with the same semantics per joint:

* **model** (``model:``): the law gets the nominal model's ``F^, B^`` (``u`` from
  ``B^ u = v``, a singular ``B^`` the controller's fault); the plant integrates with its own
  ``F, B``, and the valid region and every check are the true plant's;
* **sampling and delay** (``control:``): the law runs at the samples ``t_m = m p dt`` only
  (``p = options.control_steps``), and the command ``u_m`` (a vector of n inputs) enters a
  delay line of ``options.control_delay`` samples (:func:`ffntsm_cli.engine.realistic.command`:
  the command applied at sample ``m`` is ``u_{m - delay}``, 0 before the first arrives);
* **actuator** (``actuator:``, one per input): dead zone, lag, limit, rate limit of
  :func:`ffntsm_cli.model.actuator.actuator_update` once per period, with input ``i``'s
  parameters in column ``i`` of the ``(4, n)`` array ``act``; the result, the **applied
  input**, is held over the period. Between samples the loop holds ``u, s, dz`` and the
  applied input and evaluates only the plant's ``F, B``;
* **sensors** (``sensor:``, :class:`JointSensor`): at each sample the law sees
  ``quantize(x + std w, q)`` per measured state, the noise ``w`` of joint ``j`` the
  counter-based draw ``(seed, trajectory, m, channel)`` of :mod:`ffntsm_cli.model.noise` with
  channel ``2j`` for ``q_j`` and ``2j + 1`` for ``q'_j`` (for one joint the channels 0 and 1
  of the one-joint loop). The law's ``F^, B^`` are evaluated at the measured state, the
  plant's at the true one. Without measured rates, an estimator (Levant's differentiator by
  default) gives each joint's rate from its measured position (:func:`estimate_joints`).

``u`` stays the command (the metrics are computed on it, as for one joint); the applied input
is ``JointTrajectory.u_applied`` and the measured state ``JointTrajectory.measured``. The
order of operations per joint is the one-joint loop's, so a decoupled plant gives, joint by
joint, the one-joint realistic run bit for bit (tests/test_joint_robustness.py; with a
sensor the one-joint loop evaluates the plant's ``f, b`` of the sample's first RK4 stage at
the measured state, this loop at the true one). Sampled control only (``control_update:
sampled``), RK4 or Euler.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np

from ffntsm_cli.engine.multi_joint import (
    JointTrajectory,
    _accel,
    _references,
    _zero,
    checked_call,
    fault_handlers,
    held_step,
    simulate_joints,
    singular_check,
)
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.realistic import UNIFORM, command, delay_line, draw
from ffntsm_cli.engine.steps import GAIN_VANISHED
from ffntsm_cli.model.actuator import actuator_start, actuator_vector
from ffntsm_cli.model.controllers.vector import VectorLaw, control_with_states
from ffntsm_cli.model.errors import FfntsmError
from ffntsm_cli.model.noise import lowpass_coefficient, lowpass_update, quantize

__all__ = ["JointSensor", "actuator_columns", "channel", "estimate_joints", "measure_joints",
           "simulate_joints_realistic"]


@dataclass(frozen=True)
class JointSensor:
    """The sensor of an n-joint loop: ``kind`` (``"gaussian"`` or ``"uniform"``, unit
    variance either way), ``std`` and ``quantization`` of shape ``(n, 2)`` (row ``j``:
    ``q_j`` then ``q'_j``; 0: exact) and the noise ``seed`` (``>= 0``; or one per
    trajectory, shape ``(N,)``, when a study draws it). ``estimator``: ``(start, update,
    x2_index, p)`` of an estimator plugin
    (:mod:`ffntsm_cli.model.estimators.base`) that gives every joint's rate from its
    measured position (:func:`estimate_joints`), or None: the rates are measured. ``tau``,
    shape ``(n, 2)`` as ``std``, or None (white noise): the time constants (s) of the
    band-limited noise, 0 for a white channel (:func:`measure_joints`)."""

    std: np.ndarray
    quantization: np.ndarray
    kind: str = "gaussian"
    seed: int = 0
    estimator: tuple | None = None
    tau: np.ndarray | None = None

    def poles(self, h: float) -> np.ndarray | None:
        """The band-limited noise's poles ``a = exp(-h/tau)`` per joint and state at the
        control period ``h`` (0: white; :func:`~ffntsm_cli.model.noise.lowpass_coefficient`),
        or None when every channel is white."""
        if self.tau is None or not np.any(np.asarray(self.tau) > 0):
            return None
        return lowpass_coefficient(h, np.asarray(self.tau, dtype=float))


def channel(j: int, rate: bool) -> int:
    """The noise channel of joint ``j``'s position (``2j``) or rate (``2j + 1``)."""
    return 2 * j + int(rate)


def measure_joints(sensor: JointSensor, tid, m, q, dq, poles=None, prev=None):
    """The measured state at sample ``m``: ``quantize(x + std n, step)`` per joint and state,
    ``n`` the unit-variance draw ``w = (seed, tid, m, channel)`` (:func:`channel`), or on a
    band-limited channel (pole ``a > 0``) ``n_m = a n_{m-1} + sqrt(1 - a^2) w_m``, started
    stationary at ``n_0 = w_0`` (:func:`~ffntsm_cli.model.noise.lowpass_update`, the
    one-joint :func:`ffntsm_cli.engine.realistic.measure` per channel).

    Parameters
    ----------
    sensor : JointSensor
    tid : ndarray of int, shape (N,)
        The trajectories' indices in the run.
    m : int
        The sample's number.
    q, dq : ndarray, shape (N, n)
        The true state.
    poles : ndarray, shape (n, 2), optional
        :meth:`JointSensor.poles` (None: white noise).
    prev : ndarray, shape (2, N, n), optional
        The noise ``n`` of sample ``m - 1`` (the last item this function returned).

    Returns
    -------
    (qm, dqm, noise) : tuple
        The measured state ``(N, n)`` each, and this sample's noise ``(2, N, n)``.
    """
    kind = UNIFORM if sensor.kind == "uniform" else 1.0
    out, noise = [], np.empty((2, *q.shape))
    for c, x in enumerate((q, dq)):
        y = np.empty_like(x)
        for j in range(x.shape[1]):
            w = draw(kind, sensor.seed, tid, m, channel(j, bool(c)))
            if poles is not None and m > 0 and poles[j, c] > 0.0:
                w = lowpass_update(prev[c, :, j], w, poles[j, c])
            noise[c, :, j] = w
            y[:, j] = quantize(x[:, j] + sensor.std[j, c] * w, sensor.quantization[j, c])
        out.append(y)
    return out[0], out[1], noise


def estimate_joints(estimator, m, qm, d, h):
    """Sample ``m`` of the estimator on each joint's measured position ``qm[:, j]``: ``m = 0``
    starts joint ``j``'s state ``d[j] = start(qm_j, p)``, later samples take one step
    ``d[j] = update(d[j], qm_j, h, p)`` (the one-joint :func:`ffntsm_cli.engine.realistic.
    estimate`, per joint, the same parameters on every joint).

    Returns
    -------
    (d, dqm) : tuple
        The estimators' states (one per joint) and the estimated rates ``(N, n)``.
    """
    start, update, x2, p = estimator
    d = list(d) if d is not None else [None] * qm.shape[1]
    dqm = np.empty_like(qm)
    for j in range(qm.shape[1]):
        d[j] = start(qm[:, j], p) if m == 0 else update(d[j], qm[:, j], h, p)
        dqm[:, j] = d[j][x2]
    return d, dqm


def actuator_columns(per_input, n: int) -> np.ndarray:
    """The ``(4, n)`` actuator array of :func:`simulate_joints_realistic`: column ``i`` the
    vector ``[limit, rate_limit, lag, dead_zone]`` of input ``i``
    (:func:`~ffntsm_cli.model.actuator.actuator_vector`).

    Parameters
    ----------
    per_input : sequence of dict, or dict
        Input ``i``'s ``{limit, rate_limit, lag, dead_zone}`` (None or absent: off), or one
        dict for every input.
    n : int
    """
    if isinstance(per_input, dict):
        per_input = [per_input] * n
    if len(per_input) != n:
        raise FfntsmError(f"actuator: {len(per_input)} inputs given for {n}")
    return np.array([actuator_vector(**p) for p in per_input], dtype=float).T.copy()


def simulate_joints_realistic(plant, vlaw: VectorLaw, references, x0,
                              options: SimulationOptions, disturbance=None, *, model=None,
                              actuator=None, sensor: JointSensor | None = None,
                              trajectories=None, faults: dict | None = None) -> JointTrajectory:
    """Integrate the realistic n-joint closed loop (module docstring) from a batch of states.

    Parameters
    ----------
    plant, vlaw, references, x0, disturbance
        As :func:`~ffntsm_cli.engine.multi_joint.simulate_joints`.
    options : SimulationOptions
        ``dt``, ``t_final``, ``method`` (rk4 or euler), ``control_steps`` (the period in
        steps) and ``control_delay`` (samples); its ``actuator`` and ``sensor`` (one-joint
        vectors) must be None: the n-joint ones are the arguments below.
    model : JointPlant, optional
        The controller's nominal model; default the plant.
    actuator : ndarray, shape (4, n), optional
        :func:`actuator_columns`; default none (the command is applied as it is).
    sensor : JointSensor, optional
        Default none (the law sees the true state).
    trajectories : array_like of int, optional
        The trajectories' indices in the run (the noise's counter); default ``0..N-1``.
    faults : dict, optional
        Given, a fault does not stop the run: ``faults[i]`` gets trajectory ``i``'s first
        fault and the others run on (:func:`~ffntsm_cli.engine.multi_joint.fault_handlers`).

    Returns
    -------
    JointTrajectory
        With ``u_applied`` and, with a sensor, ``measured``.

    Raises
    ------
    JointSimulationError
        At the first fault (the checks of :func:`simulate_joints`), without ``faults``.
    FfntsmError
        Options or shapes this loop does not take.
    """
    if options.actuator is not None or options.sensor is not None:
        raise FfntsmError("the n-joint loop takes its actuator and sensor as arguments")
    realistic = (options.control_steps != 1 or options.control_delay != 0
                 or actuator is not None or sensor is not None)
    if not realistic:
        return simulate_joints(plant, vlaw, references, x0, options, disturbance, model,
                               faults)
    if options.control_update != "sampled":
        raise FfntsmError("control, actuator and sensor need control_update: sampled")
    n, x0, scheme = checked_call(plant, vlaw, references, x0, options)
    act = np.repeat(np.array(actuator_vector())[:, None], n, axis=1) if actuator is None \
        else np.asarray(actuator, dtype=float)
    if act.shape != (4, n):
        raise FfntsmError(f"actuator must have shape (4, {n}), got {act.shape}")
    nominal = plant if model is None else model
    dist = _zero if disturbance is None else disturbance
    dt, steps = options.dt, options.steps
    period, delay = options.control_steps, options.control_delay
    h = period * dt
    r, dr, ddr = _references(references, steps, dt)
    N = x0.shape[0]
    tid = np.arange(N) if trajectories is None else np.asarray(trajectories, np.int64)
    y1, y2 = x0[:, :n].copy(), x0[:, n:].copy()
    K = steps + 1
    keys = ("q", "dq", "e1", "e2", "s", "u", "ua") + (("qm", "dqm") if sensor else ())
    rec = {k: np.full((K, N, n), np.nan) for k in keys}
    nz, nzd = vlaw.nz, vlaw.nzd
    z = np.broadcast_to(vlaw.z0, (N, n, nz)).copy() if nz else None
    zd = np.broadcast_to(vlaw.zd0, (N, n, nzd)).copy() if nzd else None
    zn = zd  # the discrete state of the next sample
    rec_z = np.full((K, N, n, nz + nzd), np.nan)
    fail, check = fault_handlers(plant, vlaw.label, N, faults)

    def fail_at(t, a, b, mask, why):
        fail(np.full(N, GAIN_VANISHED), t, a, b, mask, why)

    zeros = np.zeros((N, n))
    u, s, ua, dz = zeros, zeros, zeros, None
    ym1, ym2 = y1, y2
    astate = actuator_start(zeros)
    line = delay_line(delay, N * n).reshape(delay + 1, N, n)
    m, next_ctl, est, noise = 0, 0, None, None
    poles = None if sensor is None else sensor.poles(h)
    check(0.0, y1, y2, zeros)
    with np.errstate(all="ignore"):
        for k in range(steps + 1):
            t = k * dt
            if k != next_ctl:
                F, B = plant.drift_gain(y1, y2)  # between samples: u, s, dz, ua held
            else:
                if sensor is None:
                    ym1, ym2 = y1, y2
                else:
                    ym1, ym2, noise = measure_joints(sensor, tid, m, y1, y2, poles, noise)
                if sensor is not None and sensor.estimator is not None:
                    est, ym2 = estimate_joints(sensor.estimator, m, ym1, est, h)
                F, B = plant.drift_gain(y1, y2)
                Fl, Bl = (F, B) if model is None and sensor is None else \
                    nominal.drift_gain(ym1, ym2)
                zd = zn  # the update of the previous sample takes effect; T = h
                u, s, pivot, det, dz, zn = control_with_states(
                    vlaw, t, ym1, ym2, r[:, k], dr[:, k], ddr[:, k], Fl, Bl, z, zd, h)
                singular_check(Bl, pivot, det, partial(fail_at, t, y1, y2), model is not None)
                next_ctl += period
                ua, astate = command(line, m, delay, u, astate, h, act)
                m += 1
            g1, g2 = y2, _accel(F, B, ua, dist, t, y1, y2)
            check(t, y1, g1, ua)
            rec["q"][k], rec["dq"][k] = y1, g1
            rec["e1"][k], rec["e2"][k] = y1 - r[:, k], g1 - dr[:, k]
            rec["s"][k], rec["u"][k], rec["ua"][k] = s, u, ua
            if sensor is not None:
                rec["qm"][k], rec["dqm"][k] = ym1, ym2
            if nz:
                rec_z[k, ..., :nz] = z
            if nzd:
                rec_z[k, ..., nz:] = zd
            if k == steps:
                break
            y1, y2 = held_step(plant, dist, scheme, t, dt, y1, y2, g1, g2, ua)
            if nz:
                z = z + dt * dz  # dz held with u, as in the one-joint loop
            check(t + dt, y1, y2, zeros)
    state = {name: rec_z[..., c]
             for c, name in enumerate((*vlaw.state_names, *vlaw.discrete_names))}
    measured = {} if sensor is None else {"q": rec["qm"], "dq": rec["dqm"]}
    return JointTrajectory(vlaw.label, tuple(plant.joints), np.arange(K) * dt, rec["q"],
                           rec["dq"], r.T.copy(), rec["e1"], rec["e2"], rec["s"], rec["u"],
                           state, rec["ua"], measured).every(options.record_every)
