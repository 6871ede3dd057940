"""Fixed-step integration of the closed loop, vectorised over a batch of initial states.

The closed loop is ``x1' = x2, x2' = f(x) + b(x) u + d(t, x)`` with ``u`` from a controller.
With ``control_update = "sampled"`` (sampled-data, the default) ``u`` is computed at each
sample instant ``t_k = k dt`` and held over ``[t_k, t_k + dt)``; with ``"continuous"`` it is
re-evaluated at every RK4 stage. Every step is checked: a non-finite state or input, a state
outside the plant's valid region, or a vanishing input gain stops the run with a
:class:`~ffntsm_cli.errors.SimulationError` naming the controller, the time and the state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ffntsm_cli.controllers.base import ControlInput
from ffntsm_cli.errors import SimulationError

#: ``|b|`` below this is treated as a loss of control authority.
B_MIN = 1e-9
#: States beyond this magnitude are reported as a blow-up.
BLOWUP = 1e12

RECORDED = ("t", "x1", "x2", "e1", "e2", "s", "u")


@dataclass
class Trajectory:
    """Recorded closed-loop response (arrays of shape ``(n_samples, N)``; ``t`` is 1-D).

    Attributes
    ----------
    label : str
        Controller label.
    t, x1, x2, e1, e2, s, u : ndarray
        Time, states, tracking errors, sliding variable and control input at each recorded
        sample (``u[k]`` is the input applied from ``t[k]`` on).
    x1d : ndarray
        Reference at the recorded times (1-D).
    dt : float
        Spacing of the recorded samples.
    """

    label: str
    t: np.ndarray
    x1: np.ndarray
    x2: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    s: np.ndarray
    u: np.ndarray
    x1d: np.ndarray
    dt: float
    info: dict = field(default_factory=dict)

    def column(self, name: str, i: int = 0) -> np.ndarray:
        """One recorded signal of trajectory ``i`` (1-D)."""
        v = getattr(self, name)
        return v if v.ndim == 1 else v[:, i]


def _check(label, plant, t, x1, x2, u=None):
    """Raise SimulationError at the first faulty trajectory of the batch."""
    finite = np.isfinite(x1) & np.isfinite(x2)
    if u is not None:
        finite &= np.isfinite(u)
    big = (np.abs(x1) > BLOWUP) | (np.abs(x2) > BLOWUP)
    inside = plant.valid(x1, x2)
    bad = ~finite | big | ~inside
    if not bad.any():
        return
    i = int(np.argmax(bad))
    if not finite[i]:
        what = "non-finite control input (NaN/Inf)" if u is not None and np.isfinite(
            x1[i]) and np.isfinite(x2[i]) else "state became NaN/Inf"
    elif big[i]:
        what = f"state blew up (|x| > {BLOWUP:g})"
    else:
        what = f"state left the valid region {plant.valid_region}"
    raise SimulationError(label, t, (x1[i], x2[i]), what + (f" (trajectory {i})" if x1.size > 1
                                                             else ""))


def simulate(plant, controller, reference, disturbance, x0, *, dt: float, t_final: float,
             integrator: str = "rk4", control_update: str = "sampled",
             record_every: int = 1, progress=None) -> Trajectory:
    """Integrate the closed loop from a batch of initial states.

    Parameters
    ----------
    plant : Plant
        Provides ``fb(x1, x2)`` and ``valid(x1, x2)``; a plant with ``first_order = True``
        provides ``rate(t, x1)`` instead and is integrated by :func:`_simulate_first_order`.
    controller : Controller
        Provides ``control(ControlInput) -> (u, s)``.
    reference : Reference
        ``x1d(t)`` with exact derivatives.
    disturbance : callable
        ``d(t, x1, x2)``, vectorised.
    x0 : array_like, shape (2,) or (N, 2)
        Initial states.
    dt : float
        Step, s.
    t_final : float
        Horizon, s (rounded to a whole number of steps).
    integrator : {"rk4", "euler"}
        Fixed-step scheme.
    control_update : {"sampled", "continuous"}
        Hold ``u`` over each step, or re-evaluate it inside the RK4 stages.
    record_every : int
        Decimation of the recorded samples.
    progress : callable, optional
        Called as ``progress(fraction)`` now and then.

    Returns
    -------
    Trajectory

    Raises
    ------
    SimulationError
        On NaN/Inf, blow-up, leaving the valid region or ``|b| < B_MIN``.
    """
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.shape[1] != 2:
        raise ValueError(f"x0 must have shape (N, 2), got {x0.shape}")
    if getattr(plant, "first_order", False):
        return _simulate_first_order(plant, controller, reference, disturbance, x0, dt=dt,
                                     t_final=t_final, integrator=integrator,
                                     control_update=control_update,
                                     record_every=record_every, progress=progress)
    label = controller.label
    n = int(round(t_final / dt))
    x1, x2 = x0[:, 0].copy(), x0[:, 1].copy()
    _check(label, plant, 0.0, x1, x2)

    # the reference and its derivatives on every time the loop will need
    k_all = np.arange(n + 1)
    r, dr, ddr = reference(k_all * dt)
    if control_update == "continuous":
        rh, drh, ddrh = reference((k_all + 0.5) * dt)

    n_rec = n // record_every + 1
    rec = {name: np.empty((n_rec, x1.size)) for name in RECORDED[1:]}
    t_rec = np.empty(n_rec)

    def law(t, y1, y2, ref):
        f, b = plant.fb(y1, y2)
        if np.any(np.abs(b) < B_MIN):
            i = int(np.argmax(np.abs(b) < B_MIN))
            raise SimulationError(label, t, (y1[i], y2[i]),
                                  f"input gain b = {b[i]:.3g} vanished (|b| < {B_MIN:g})")
        c = ControlInput(t, y1, y2, y1 - ref[0], y2 - ref[1], ref[0], ref[1], ref[2], f, b)
        u, s = controller.control(c)
        return u, s, f, b, c

    def accel(t, y1, y2, u):
        f, b = plant.fb(y1, y2)
        return f + b * u + disturbance(t, y1, y2)

    every = max(1, n // 100)
    for k in range(n + 1):
        t = k * dt
        u, s, f, b, c = law(t, x1, x2, (r[k], dr[k], ddr[k]))
        _check(label, plant, t, x1, x2, u)
        if k % record_every == 0:
            j = k // record_every
            t_rec[j] = t
            rec["x1"][j], rec["x2"][j] = x1, x2
            rec["e1"][j], rec["e2"][j] = c.e1, c.e2
            rec["s"][j], rec["u"][j] = s, u
        if k == n:
            break
        if integrator == "euler":
            a1 = f + b * u + disturbance(t, x1, x2)
            x1, x2 = x1 + dt * x2, x2 + dt * a1
        elif control_update == "sampled":
            h = 0.5 * dt
            th = t + h
            a1 = f + b * u + disturbance(t, x1, x2)
            p1, q1 = x1 + h * x2, x2 + h * a1
            a2 = accel(th, p1, q1, u)
            p2, q2 = x1 + h * q1, x2 + h * a2
            a3 = accel(th, p2, q2, u)
            p3, q3 = x1 + dt * q2, x2 + dt * a3
            a4 = accel(t + dt, p3, q3, u)
            x1, x2 = (x1 + dt / 6 * (x2 + 2 * q1 + 2 * q2 + q3),
                      x2 + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4))
        else:  # continuous: u re-evaluated at every stage
            h = 0.5 * dt
            th = t + h
            refh = (rh[k], drh[k], ddrh[k])
            ref1 = (r[k + 1], dr[k + 1], ddr[k + 1])
            a1 = f + b * u + disturbance(t, x1, x2)
            p1, q1 = x1 + h * x2, x2 + h * a1
            a2 = accel(th, p1, q1, law(th, p1, q1, refh)[0])
            p2, q2 = x1 + h * q1, x2 + h * a2
            a3 = accel(th, p2, q2, law(th, p2, q2, refh)[0])
            p3, q3 = x1 + dt * q2, x2 + dt * a3
            a4 = accel(t + dt, p3, q3, law(t + dt, p3, q3, ref1)[0])
            x1, x2 = (x1 + dt / 6 * (x2 + 2 * q1 + 2 * q2 + q3),
                      x2 + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4))
        _check(label, plant, t + dt, x1, x2)
        if progress is not None and k % every == 0:
            progress(k / n)
    if progress is not None:
        progress(1.0)
    return Trajectory(label=label, t=t_rec, x1d=r[::record_every][:n_rec], dt=dt * record_every,
                      **rec)


def _simulate_first_order(plant, controller, reference, disturbance, x0, *, dt, t_final,
                          integrator, control_update, record_every, progress) -> Trajectory:
    """The engine for a first-order plant ``x1' = f(t, x1) + b(t, x1) u + d``.

    Same schemes, checks and outputs as :func:`simulate`, with ``(f, b) = plant.rate(t, x1)``;
    ``x0[:, 1]`` is ignored. The controller sees ``x2 = f`` (the rate without input and
    disturbance, known before ``u`` is), and so does ``d(t, x1, x2)``; the recorded ``x2`` is
    the actual rate ``x1' = f + b u + d`` at the sample instant, and ``e2 = x2 - x1d'``.
    """
    label = controller.label
    n = int(round(t_final / dt))
    x1 = x0[:, 0].copy()

    def free(t, y):
        f, b = plant.rate(t, y)
        if np.any(np.abs(b) < B_MIN):
            i = int(np.argmax(np.abs(b) < B_MIN))
            raise SimulationError(label, t, (y[i], f[i]),
                                  f"input gain b = {b[i]:.3g} vanished (|b| < {B_MIN:g})")
        return f, b

    def law(t, y, ref):
        f, b = free(t, y)
        c = ControlInput(t, y, f, y - ref[0], f - ref[1], ref[0], ref[1], ref[2], f, b)
        u, s = controller.control(c)
        return u, s, f, b, c

    def rate(t, y, u):
        f, b = free(t, y)
        return f + b * u + disturbance(t, y, f)

    f0, _ = free(0.0, x1)
    _check(label, plant, 0.0, x1, f0)
    k_all = np.arange(n + 1)
    r, dr, ddr = reference(k_all * dt)
    if control_update == "continuous":
        rh, drh, ddrh = reference((k_all + 0.5) * dt)
    n_rec = n // record_every + 1
    rec = {name: np.empty((n_rec, x1.size)) for name in RECORDED[1:]}
    t_rec = np.empty(n_rec)
    every = max(1, n // 100)
    for k in range(n + 1):
        t = k * dt
        u, s, f, b, c = law(t, x1, (r[k], dr[k], ddr[k]))
        k1 = f + b * u + disturbance(t, x1, f)
        _check(label, plant, t, x1, k1, u)
        if k % record_every == 0:
            j = k // record_every
            t_rec[j] = t
            rec["x1"][j], rec["x2"][j] = x1, k1
            rec["e1"][j], rec["e2"][j] = c.e1, k1 - dr[k]
            rec["s"][j], rec["u"][j] = s, u
        if k == n:
            break
        h = 0.5 * dt
        if integrator == "euler":
            x1 = x1 + dt * k1
        elif control_update == "sampled":
            k2 = rate(t + h, x1 + h * k1, u)
            k3 = rate(t + h, x1 + h * k2, u)
            k4 = rate(t + dt, x1 + dt * k3, u)
            x1 = x1 + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        else:  # continuous: u re-evaluated at every stage
            refh = (rh[k], drh[k], ddrh[k])
            ref1 = (r[k + 1], dr[k + 1], ddr[k + 1])
            p1 = x1 + h * k1
            k2 = rate(t + h, p1, law(t + h, p1, refh)[0])
            p2 = x1 + h * k2
            k3 = rate(t + h, p2, law(t + h, p2, refh)[0])
            p3 = x1 + dt * k3
            k4 = rate(t + dt, p3, law(t + dt, p3, ref1)[0])
            x1 = x1 + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        _check(label, plant, t + dt, x1, np.zeros_like(x1))
        if progress is not None and k % every == 0:
            progress(k / n)
    if progress is not None:
        progress(1.0)
    return Trajectory(label=label, t=t_rec, x1d=r[::record_every][:n_rec], dt=dt * record_every,
                      **rec)
