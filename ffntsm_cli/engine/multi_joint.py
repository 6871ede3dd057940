"""The fixed-step closed loop of an n-joint plant, on numpy (issue 13, a first slice).

The plant is ``q'' = F(q, q') + B(q) u + d`` (:class:`ffntsm_cli.model.plants.joints.JointPlant`)
and the controller a built-in law per joint (:mod:`ffntsm_cli.model.controllers.vector`,
eq. (33) in vector form, a dense solve of ``B u = v`` per step). :func:`simulate_joints` runs
RK4 with sampled control (``u`` computed at ``t_k = k dt`` and held over ``[t_k, t_k + dt)``),
RK4 with continuous control (``u`` computed at every RK4 stage, the references at the stage
times, as the one-joint ``RK4_CONTINUOUS``: :func:`ffntsm_cli.engine.steps.advance_continuous`)
or explicit Euler, on a batch of initial states, and records ``t, q, q', q_d, e, s, u`` per
joint at every step. It is written beside the single-joint engine
(:mod:`ffntsm_cli.engine.loop`, :mod:`ffntsm_cli.engine.steps`) with the same operations in
the same order (the states ``y1 = q``, ``y2 = q'``, the RK4 stages, ``e1 = q - q_d``,
``e2 = q' - q_d'``, ``F + B u + d`` with ``B u`` summed in joint order), so that a decoupled
plant reproduces the n = 1 engine joint by joint (tests/test_multi_joint.py).

Each step is checked as in the n = 1 engine, in its order: a singular ``B`` (smallest pivot of
the solve below ``B_MIN`` times ``max(1, max |B_ij|)``; for n = 1 that is today's
``|b| < B_MIN``), then a NaN/Inf state, a non-finite input, a blow-up, a state outside the
valid region. The first fault raises a :class:`JointSimulationError` naming the controller,
the time and the state of every joint (of the first trajectory that failed).

A controller with states (super-twisting's ``v``: ``VectorLaw.state_names``) carries them per
trajectory and joint, ``z`` of shape ``(N, n, nz)`` from ``VectorLaw.z0``, each joint's law
called with its own ``z`` and returning its ``dz`` (the same scalar law as for n = 1). As in
the one-joint engine (:mod:`ffntsm_cli.engine.loop`): with ``control_update: sampled`` the
controller is a discrete-time system on the sample clock, ``dz`` evaluated with ``u`` at
``t_k`` and held over the step, ``z_{k+1} = z_k + dt dz_k`` (RK4 and Euler alike); with
``continuous`` (RK4) ``z`` is one more part of the RK4 state, its stages going into the law
with the plant's, ``z_{k+1} = z_k + dt/6 (dz_a + 2 dz_b + 2 dz_c + dz_d)``. A singular ``B`` at
an inner stage is a fault at that stage's time and state. The record
holds ``z_k`` at every sample (``JointTrajectory.state[name]``, shape ``(K, N, n)``).

A nominal model (``model``, a plant of the same type with other parameters) gives the law its
``F^, B^`` while the plant integrates with its own ``F, B``. The sampled, delayed loop with an
actuator and sensors is :mod:`ffntsm_cli.engine.joint_realistic`; the adaptive integrator on n
joints is :mod:`ffntsm_cli.engine.adaptive.joints`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ffntsm_cli.engine import steps
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.steps import (
    B_MIN,
    BLOWUP,
    EULER,
    GAIN_VANISHED,
    OK,
    RK4_CONTINUOUS,
    fault_reason,
    scheme_code,
)
from ffntsm_cli.model.controllers.vector import VectorLaw, control_with_states
from ffntsm_cli.model.errors import FfntsmError, SimulationError


class JointSimulationError(SimulationError):
    """A fault of an n-joint run: the controller, the time, the state of every joint.

    Parameters
    ----------
    controller : str
        Label of the controller.
    t : float
        When the fault was found, s.
    state : dict of str to float
        ``{q1: ..., dq1: ...}``: every joint's position and rate.
    reason : str
        What went wrong.
    """

    def __init__(self, controller: str, t: float, state: dict, reason: str):
        self.controller = controller
        self.t = float(t)
        self.joint_state = {k: float(v) for k, v in state.items()}
        self.state = tuple(self.joint_state.values())
        self.reason = reason
        text = ", ".join(f"{k} = {v:.8g}" for k, v in self.joint_state.items())
        FfntsmError.__init__(
            self, f"controller '{controller}': {reason} at t = {self.t:.6g} s ({text})")


@dataclass
class JointTrajectory:
    """The record of an n-joint run: arrays of shape ``(K, N, n)`` (sample, trajectory, joint),
    ``t`` of shape ``(K,)`` and ``qd`` (the references) of shape ``(K, n)``; ``state``: the
    controller's states by name (``{"v": ...}`` for super-twisting, empty for a stateless
    law), each ``(K, N, n)``, the value at each sample before the step. The realistic loop
    (:mod:`ffntsm_cli.engine.joint_realistic`) also records the applied input ``u_applied``
    (``u`` stays the command) and, with a sensor, ``measured`` (``{"q": .., "dq": ..}``, what
    the controller saw), each ``(K, N, n)``; None and empty otherwise."""

    label: str
    joints: tuple
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qd: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    s: np.ndarray
    u: np.ndarray
    state: dict = field(default_factory=dict)
    u_applied: np.ndarray | None = None
    measured: dict = field(default_factory=dict)

    def every(self, k: int) -> JointTrajectory:
        """The record at every ``k``-th sample from the first (``simulation.record_every``:
        the samples ``0, k, 2k, ...``, as the compiled engine records them), copied; itself
        for ``k = 1``."""
        if k == 1:
            return self

        def cut(a):
            return np.ascontiguousarray(a[::k])

        return JointTrajectory(
            self.label, self.joints, cut(self.t), cut(self.q), cut(self.dq), cut(self.qd),
            cut(self.e1), cut(self.e2), cut(self.s), cut(self.u),
            {n: cut(v) for n, v in self.state.items()},
            None if self.u_applied is None else cut(self.u_applied),
            {n: cut(v) for n, v in self.measured.items()})


def _references(references, n_steps, dt, offset=0.0):
    """Each joint's ``(q_d, q_d', q_d'')`` at ``(k + offset) dt``, ``k = 0..n_steps``: arrays
    (n, K)."""
    times = (np.arange(n_steps + 1) + offset) * dt
    grids = [[np.array(np.broadcast_to(v, (n_steps + 1,)), dtype=float) for v in ref(times)]
             for ref in references]
    return tuple(np.array([g[c] for g in grids]) for c in range(3))


def _times(B, x):
    """``B x`` on a batch: ``(B x)_i = B_i1 x_1 + B_i2 x_2 + ...`` (joint order)."""
    out = B[:, :, 0] * x[:, :1]
    for j in range(1, x.shape[1]):
        out = out + B[:, :, j] * x[:, j:j + 1]
    return out


def disturbance_at(dist, B, t, q, dq):
    """The acceleration the disturbance ``dist`` gives at ``(t, q, q')``: ``d``, or ``B d``
    with ``B`` the plant's there when ``d`` enters with the input (``dist.enters``,
    :class:`~ffntsm_cli.model.joint_signals.JointDisturbance`), as the compiled engine's
    ``dist_into`` writes it."""
    d = dist(t, q, dq)
    return _times(B, d) if getattr(dist, "enters", "acceleration") == "input" else d


def _accel(F, B, u, dist, t, q, dq):
    """``q'' = F + B u + d`` at ``(t, q, q')`` (``d`` of :func:`disturbance_at`)."""
    return F + _times(B, u) + disturbance_at(dist, B, t, q, dq)


def _rate(plant, dist, t, q, dq, u):
    """``(q', q'')`` at ``(t, q, q')`` with ``u`` held."""
    F, B = plant.drift_gain(q, dq)
    return dq, _accel(F, B, u, dist, t, q, dq)


def _zero(t, q, dq):
    return np.zeros_like(q)


def checked_call(plant, vlaw: VectorLaw, references, x0, options: SimulationOptions):
    """``(n, x0, scheme)`` of an n-joint run: the number of joints, the initial states as an
    ``(N, 2n)`` array and the scheme's code, after checking that the controller, the
    references and ``x0`` have ``n`` joints and that the options are ones the n-joint engines
    (numpy and compiled) take.

    Raises
    ------
    FfntsmError
        Naming the mismatch.
    """
    n = plant.dof
    if vlaw.dof != n or len(references) != n:
        raise FfntsmError(f"{n} joints ({', '.join(plant.joints)}): the controller has "
                          f"{vlaw.dof} and the reference {len(references)}")
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.shape[1] != 2 * n:
        raise FfntsmError(f"x0 must have shape (N, {2 * n}), got {x0.shape}")
    if options.method not in ("rk4", "euler") or options.control_update not in (
            "sampled", "continuous"):
        raise FfntsmError("the n-joint engine runs rk4 or euler with control_update: sampled "
                          "or continuous")
    scheme = scheme_code(options.method, options.control_update)
    return n, x0, scheme


def simulate_joints(plant, vlaw: VectorLaw, references, x0, options: SimulationOptions,
                    disturbance=None, model=None, faults: dict | None = None) -> JointTrajectory:
    """Integrate the n-joint closed loop from a batch of initial states.

    Parameters
    ----------
    plant : JointPlant
        ``F``, ``B`` and the valid region (:meth:`~JointPlant.drift_gain`,
        :meth:`~JointPlant.inside`).
    vlaw : VectorLaw
        The controller, one scalar law per joint (:func:`~ffntsm_cli.model.controllers.vector.
        joint_controllers`).
    references : sequence of Reference
        One per joint, ``q_di(t)`` with exact derivatives.
    x0 : array_like, shape (2n,) or (N, 2n)
        Initial states ``(q_1..q_n, q'_1..q'_n)``.
    options : SimulationOptions
        ``dt``, ``t_final``, ``method`` (``rk4`` or ``euler``) and ``control_update``
        (``sampled`` or ``continuous``); the record at every ``record_every``-th step.
    disturbance : callable, optional
        ``d(t, q, q') -> (N, n)`` array, an acceleration on each joint; default none.
    model : JointPlant, optional
        The controller's nominal model (``model:``, a plant of the same type): the law gets
        its ``F^, B^`` (``u`` from ``B^ u = v``, a singular ``B^`` the controller's fault),
        the plant integrates with its own ``F, B``; default the plant itself.
    faults : dict, optional
        Given, a fault does not stop the run: ``faults[i]`` gets trajectory ``i``'s first
        fault (the error a run of it alone raises) and the others run on
        (:func:`fault_handlers`).

    Returns
    -------
    JointTrajectory

    Raises
    ------
    JointSimulationError
        At the first fault (module docstring), without ``faults``.
    FfntsmError
        Options or shapes this engine does not take.
    """
    n, x0, scheme = checked_call(plant, vlaw, references, x0, options)
    dist = _zero if disturbance is None else disturbance
    dt, steps = options.dt, options.steps
    r, dr, ddr = _references(references, steps, dt)
    if scheme == RK4_CONTINUOUS:
        rh, drh, ddrh = _references(references, steps, dt, 0.5)
    N = x0.shape[0]
    y1, y2 = x0[:, :n].copy(), x0[:, n:].copy()
    K = steps + 1
    rec = {k: np.full((K, N, n), np.nan) for k in ("q", "dq", "e1", "e2", "s", "u")}
    nz, nzd = vlaw.nz, vlaw.nzd
    z = np.broadcast_to(vlaw.z0, (N, n, nz)).copy() if nz else None
    zd = np.broadcast_to(vlaw.zd0, (N, n, nzd)).copy() if nzd else None
    zn = zd  # the discrete state of the next sample: every step is a sample here
    rec_z = np.full((K, N, n, nz + nzd), np.nan)
    fail, check = fault_handlers(plant, vlaw.label, N, faults)
    control = law_at(plant, vlaw, model, fail, N, dt)

    check(0.0, y1, y2, np.zeros_like(y1))
    with np.errstate(all="ignore"):
        for k in range(steps + 1):
            t = k * dt
            rk, drk, ddrk = r[:, k], dr[:, k], ddr[:, k]
            zd = zn  # the update of the previous sample takes effect
            F, B, u, s, dz, zn = control(t, y1, y2, rk, drk, ddrk, z, zd)
            g1, g2 = y2, _accel(F, B, u, dist, t, y1, y2)
            check(t, y1, g1, u)
            rec["q"][k], rec["dq"][k] = y1, g1
            rec["e1"][k], rec["e2"][k] = y1 - rk, g1 - drk
            rec["s"][k], rec["u"][k] = s, u
            if nz:
                rec_z[k, ..., :nz] = z
            if nzd:
                rec_z[k, ..., nz:] = zd
            if k == steps:
                break
            h = 0.5 * dt
            th = t + h
            if scheme != RK4_CONTINUOUS:
                y1, y2 = held_step(plant, dist, scheme, t, dt, y1, y2, g1, g2, u)
                if nz:
                    z = z + dt * dz  # dz held with u (module docstring)
            else:  # u and dz at every stage, z one more RK4 state (steps.advance_continuous)
                half = rh[:, k], drh[:, k], ddrh[:, k]
                s1, s2 = y1 + h * g1, y2 + h * g2
                zs = z + h * dz if nz else None
                F, B, ub, _, dzb, _ = control(th, s1, s2, *half, zs, zd)
                b1, b2 = s2, _accel(F, B, ub, dist, th, s1, s2)
                s1, s2 = y1 + h * b1, y2 + h * b2
                zs = z + h * dzb if nz else None
                F, B, uc, _, dzc, _ = control(th, s1, s2, *half, zs, zd)
                c1, c2 = s2, _accel(F, B, uc, dist, th, s1, s2)
                s1, s2 = y1 + dt * c1, y2 + dt * c2
                zs = z + dt * dzc if nz else None
                F, B, ud, _, dzd, _ = control(t + dt, s1, s2, r[:, k + 1], dr[:, k + 1],
                                              ddr[:, k + 1], zs, zd)
                d1, d2 = s2, _accel(F, B, ud, dist, t + dt, s1, s2)
                y1, y2 = (y1 + dt / 6 * (g1 + 2 * b1 + 2 * c1 + d1),
                          y2 + dt / 6 * (g2 + 2 * b2 + 2 * c2 + d2))
                if nz:
                    z = z + dt / 6 * (dz + 2 * dzb + 2 * dzc + dzd)
            check(t + dt, y1, y2, np.zeros_like(y1))
    state = {name: rec_z[..., c]
             for c, name in enumerate((*vlaw.state_names, *vlaw.discrete_names))}
    return JointTrajectory(vlaw.label, tuple(plant.joints), np.arange(K) * dt, rec["q"],
                           rec["dq"], r.T.copy(), rec["e1"], rec["e2"], rec["s"], rec["u"],
                           state).every(options.record_every)


def law_at(plant, vlaw: VectorLaw, model, fail, N: int, ts: float):
    """``control(t, q, q', r, r', r'', z, zd) -> (F, B, u, s, dz, zn)``: the plant's ``F, B``
    and the law on the terms it knows (``model``'s, or the plant's) at one point, ``dz`` the
    continuous states' derivatives (None without), ``zn`` the discrete states of the next
    sample (None without; ``ts`` the control period); a singular ``B`` the law knows is a
    fault (``fail``)."""
    def control(t, a, b, rk, drk, ddrk, zs, zds):
        F, B = plant.drift_gain(a, b)
        Fl, Bl = (F, B) if model is None else model.drift_gain(a, b)
        u, s, pivot, det, dz, zn = control_with_states(vlaw, t, a, b, rk, drk, ddrk, Fl, Bl,
                                                       zs, zds, ts)
        singular_check(Bl, pivot, det, lambda mask, why: fail(
            np.full(N, GAIN_VANISHED), t, a, b, mask, why), model is not None)
        return F, B, u, s, dz, zn

    return control


def held_step(plant, dist, scheme, t, dt, y1, y2, g1, g2, u):
    """One step of ``dt`` from ``(y1, y2)`` with the input ``u`` held, ``(g1, g2)`` the rate at
    ``t``: explicit Euler (``scheme == EULER``) or RK4; the state after it."""
    if scheme == EULER:
        return y1 + dt * g1, y2 + dt * g2
    h = 0.5 * dt
    th = t + h
    b1, b2 = _rate(plant, dist, th, y1 + h * g1, y2 + h * g2, u)
    c1, c2 = _rate(plant, dist, th, y1 + h * b1, y2 + h * b2, u)
    d1, d2 = _rate(plant, dist, t + dt, y1 + dt * c1, y2 + dt * c2, u)
    return (y1 + dt / 6 * (g1 + 2 * b1 + 2 * c1 + d1),
            y2 + dt / 6 * (g2 + 2 * b2 + 2 * c2 + d2))


def fault_handlers(plant, label: str, N: int, faults: dict | None = None):
    """``(fail, check)`` of an n-joint run of ``N`` trajectories: ``fail(code, t, q, dq, mask,
    extra="")`` raises the :class:`JointSimulationError` of the first trajectory of ``mask``
    (its reason ``extra``, else that of its fault ``code``); ``check(t, q, dq, u)`` finds the
    faults of :func:`_first_code` and fails at the first.

    With a dict ``faults`` nothing is raised: each trajectory's first fault is stored there
    (``faults[i]``, the error a run of trajectory ``i`` alone raises) and its later ones are
    ignored; the loop runs on, the failed trajectories' records being of no use (every
    operation is per trajectory, so they do not touch the others)."""
    names = (*plant.joints, *(f"d{j}" for j in plant.joints))
    dead = np.zeros(N, dtype=bool)

    def error(code, t, a, b, i, extra, who=""):
        reason = extra or fault_reason(code[i], plant.valid_region)
        return JointSimulationError(label, t, dict(zip(names, (*a[i], *b[i]), strict=True)),
                                    reason + who)

    def fail(code, t, a, b, mask, extra=""):
        if faults is None:
            i = int(np.argmax(mask))
            raise error(code, t, a, b, i, extra, f" (trajectory {i} of {N})" if N > 1 else "")
        new = np.asarray(mask, dtype=bool) & ~dead
        for i in np.flatnonzero(new):
            faults[int(i)] = error(code, t, a, b, i, extra)
        dead[new] = True

    def check(t, a, b, u):
        with np.errstate(all="ignore"):
            code = _first_code(a, b, u, plant.inside(a, b))
        bad = (code != OK) & ~dead
        if np.any(bad):
            fail(code, t, a, b, bad)

    return fail, check


def singular_check(B, pivot, det, fail, nominal=False) -> None:
    """Call ``fail(mask, reason)`` when the solve of ``B u = v`` met a pivot below ``B_MIN``
    times ``max(1, max |B_ij|)`` (``nominal``: ``B`` is the controller's model ``B^``)."""
    scale = np.maximum(1.0, np.max(np.abs(B).reshape(B.shape[0], -1), axis=1))
    singular = ~(pivot >= B_MIN * scale)
    if singular.any():
        i = int(np.argmax(singular))
        what = "the model's input gain B^(q)" if nominal else "input gain B(q)"
        fail(singular, f"{what} singular (det B = {det[i]:.3g}, smallest pivot "
                       f"{pivot[i]:.3g} < {B_MIN:g} max(1, max|B_ij|))")


def _first_code(q, dq, u, inside):
    """:func:`ffntsm_cli.engine.steps.fault_code` over all joints of each trajectory: NaN/Inf
    state, non-finite input, blow-up, outside the valid region (per trajectory, ``(N,)``)."""
    finite_x = np.isfinite(q).all(axis=1) & np.isfinite(dq).all(axis=1)
    finite_u = np.isfinite(u).all(axis=1)
    big = (np.abs(q) > BLOWUP).any(axis=1) | (np.abs(dq) > BLOWUP).any(axis=1)
    return np.where(~finite_x, float(steps.NAN_STATE),
                    np.where(~finite_u, float(steps.NAN_INPUT),
                             np.where(big, float(steps.BLOWN_UP),
                                      np.where(inside, float(OK), float(steps.LEFT_REGION)))))
