"""The closed loop, one step at a time: the pieces every engine is built from.

Every function here is pure and in ufunc style (:mod:`ffntsm_cli.model.jit`): the fixed-step
loop (:func:`ffntsm_cli.engine.loop.run`) calls them on arrays (one element per trajectory) in
the numpy engine and on floats in the compiled kernel (:mod:`ffntsm_cli.engine.kernels`); the
adaptive integrator's right-hand side
(:class:`~ffntsm_cli.engine.adaptive.closed_loop.ClosedLoop`) and the bench's reference loops
call them too. The plant, the controller and the disturbance
come in as callables with fixed signatures (numpy: adapters around the plugin's methods;
kernel: the compiled pure functions):

* ``law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b) -> (u, s)``,
* ``terms(q, t, y1, y2) -> (f, b)`` (the true plant's; ``mterms``, of the same signature,
  the controller's nominal model's, :func:`point`),
* ``dist(t, x1, x2, w) -> d``, ``w`` the tuple of the experiment's named constants
  (``parameters:``; the empty tuple without them), one value per name.

One engine serves both kinds of plant. The state is ``(y1, y2)``: ``(x1, x2)`` for a
second-order plant, ``y1' = y2, y2' = f + b u + d``; ``(x1, 0)`` for a first-order one,
``y1' = f + b u + d, y2' = 0``. What the controller and the disturbance see as ``x2`` (``v``)
is ``y2``, or ``f`` for a first-order plant (its rate without input and disturbance, known
before ``u`` is). The recorded ``x2`` is ``y1'`` at the sample instant: ``x2`` itself, or the
first-order plant's actual rate ``f + b u + d``.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.model.elementary import select
from ffntsm_cli.model.jit import jitable

#: ``|b|`` below this is treated as a loss of control authority.
B_MIN = 1e-9
#: States beyond this magnitude are reported as a blow-up.
BLOWUP = 1e12

#: Integration schemes (``integrator`` and ``control_update`` of a config, as one number).
EULER, RK4, RK4_CONTINUOUS = 0, 1, 2

#: Fault codes, in the order they are checked at one instant.
OK, NAN_STATE, NAN_INPUT, BLOWN_UP, LEFT_REGION, GAIN_VANISHED, ABORTED = range(7)


def scheme_code(integrator: str, control_update: str) -> int:
    """The scheme number of an ``integrator`` / ``control_update`` pair."""
    if integrator == "euler":
        return EULER
    if integrator != "rk4":
        raise ValueError(f"unknown integrator {integrator!r}; use 'rk4' or 'euler'")
    if control_update == "sampled":
        return RK4
    if control_update == "continuous":
        return RK4_CONTINUOUS
    raise ValueError(f"unknown control_update {control_update!r}; use 'sampled' or 'continuous'")


def fault_reason(code: int, valid_region: str, b: float = float("nan")) -> str:
    """The message of a fault code (the wording of
    :class:`~ffntsm_cli.model.errors.SimulationError`).
    """
    return {
        NAN_STATE: "state became NaN/Inf",
        NAN_INPUT: "non-finite control input (NaN/Inf)",
        BLOWN_UP: f"state blew up (|x| > {BLOWUP:g})",
        LEFT_REGION: f"state left the valid region {valid_region}",
        GAIN_VANISHED: f"input gain b = {b:.3g} vanished (|b| < {B_MIN:g})",
        ABORTED: "interrupted",
    }.get(int(code), "ok")


@jitable
def point(law, terms, mterms, p, q, qm, z, first_order, stateful, mismatch, t, y1, y2, r, dr,
          ddr, zd=(), discrete=False, ts=0.0):
    """The controller at one point: ``(u, s, f, b, v, dz)``, ``v`` the ``x2`` it sees (and
    ``zn``, seventh, for a ``discrete`` law).

    ``p`` and ``q`` are the trajectory's rows of the parameter block, ``z`` its controller
    state (a tuple of one value per state, empty for a stateless law:
    :mod:`ffntsm_cli.engine.parameters`). A stateless law is called as
    ``law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b) -> (u, s)`` and ``dz`` is ``z`` (the
    empty tuple); a ``stateful`` one as ``law(..., f, b, z) -> (u, s, dz)``, ``dz`` the
    state's derivative. ``stateful`` is constant over a run (a module constant of the
    kernel, where numba prunes the other branch).

    ``discrete`` (constant over a run too): the controller has discrete states ``zd`` (a
    tuple, :attr:`~ffntsm_cli.model.controllers.base.Controller.discrete_state_names`). Its
    law is called as ``law(..., f, b, z, zd, ts) -> (u, s, dz, zn)``, ``ts`` the control
    period and ``zn`` the discrete state of the next sample, returned seventh
    (:mod:`ffntsm_cli.engine.loop` holds it until then). Without discrete states the
    arguments ``zd``, ``ts`` are unused and the result has six entries, as before.

    ``mismatch`` (constant over a run too): the controller's nominal model differs from the
    plant (the ``model:`` section of an experiment). The law then gets the model's
    ``(f^, b^) = mterms(qm, t, y1, y2)`` (``qm``: the model's row of the block) in place of
    the plant's, and a first-order plant's ``x2`` it sees is ``f^``; the returned ``f, b``
    (and ``v``, the state of a fault record) are always the true plant's, for its
    derivative. Without a mismatch ``mterms`` is never called: the operations are those of a
    run without a model.
    """
    f, b = terms(q, t, y1, y2)
    v = y2
    if first_order:
        v = f
    fl, bl, vl = f, b, v
    if mismatch:
        fl, bl = mterms(qm, t, y1, y2)
        if first_order:
            vl = fl
    if discrete:
        u, s, dz, zn = law(p, t, y1, vl, y1 - r, vl - dr, r, dr, ddr, fl, bl, z, zd, ts)
        return u, s, f, b, v, dz, zn
    if stateful:
        u, s, dz = law(p, t, y1, vl, y1 - r, vl - dr, r, dr, ddr, fl, bl, z)
    else:
        u, s = law(p, t, y1, vl, y1 - r, vl - dr, r, dr, ddr, fl, bl)
        dz = z
    return u, s, f, b, v, dz


def tuple_setitem(values, c, value):
    """``values`` with entry ``c`` replaced by ``value`` (a new tuple). The kernel module uses
    numba's ``numba.cpython.unsafe.tuple.tuple_setitem`` in its place."""
    return values[:c] + (value,) + values[c + 1:]


def zaxpy(z, h, dz):
    """The controller state ``z + h dz``, entry by entry (tuples of floats, or of arrays).
    Compiled in the kernel module only (:data:`ffntsm_cli.engine.kernels.SPECIALIZED`)."""
    out = z
    for c in range(len(z)):
        out = tuple_setitem(out, c, z[c] + h * dz[c])
    return out


def zrk4(z, dt, a, b, c, d):
    """The RK4 update ``z + dt/6 (a + 2 b + 2 c + d)`` of the controller state from its stage
    derivatives, entry by entry, with the plant's weights (:func:`advance_held`)."""
    out = z
    for k in range(len(z)):
        out = tuple_setitem(out, k, z[k] + dt / 6 * (a[k] + 2 * b[k] + 2 * c[k] + d[k]))
    return out


@jitable
def derivative(dist, w, first_order, t, y1, y2, f, b, u):
    """``(y1', y2')`` from the plant terms ``f, b`` at ``(t, y1, y2)`` and the input ``u``
    (the disturbance with the constants ``w``)."""
    v = y2
    if first_order:
        v = f
    a = f + b * u + dist(t, y1, v, w)
    if first_order:
        return a, 0.0
    return y2, a


@jitable
def accel(terms, dist, w, q, first_order, t, y1, y2, u):
    """``(y1', y2')`` at ``(t, y1, y2)`` with the input ``u`` held."""
    f, b = terms(q, t, y1, y2)
    return derivative(dist, w, first_order, t, y1, y2, f, b, u)


@jitable
def advance_held(terms, dist, w, q, first_order, scheme, t, dt, y1, y2, g1, g2, u):
    """One ``EULER`` or ``RK4`` step from ``(y1, y2)`` at ``t``, whose derivative is
    ``(g1, g2)``, with ``u`` held over the step (sampled-data control)."""
    if scheme == EULER:
        return y1 + dt * g1, y2 + dt * g2
    h = 0.5 * dt
    th = t + h
    b1, b2 = accel(terms, dist, w, q, first_order, th, y1 + h * g1, y2 + h * g2, u)
    c1, c2 = accel(terms, dist, w, q, first_order, th, y1 + h * b1, y2 + h * b2, u)
    d1, d2 = accel(terms, dist, w, q, first_order, t + dt, y1 + dt * c1, y2 + dt * c2, u)
    return (y1 + dt / 6 * (g1 + 2 * b1 + 2 * c1 + d1),
            y2 + dt / 6 * (g2 + 2 * b2 + 2 * c2 + d2))


@jitable
def advance_continuous(point_at, law, terms, mterms, dist, w, p, q, qm, z, first_order,
                       stateful, mismatch, t, dt, y1, y2, g1, g2, dz, rh, drh, ddrh, r1, dr1,
                       ddr1, fault, zd, discrete, ts):
    """One ``RK4_CONTINUOUS`` step: as :func:`advance_held`, with ``u`` re-evaluated at the
    inner stages through ``point_at``, the reference at ``t + dt/2`` (``rh, drh, ddrh``) and at
    ``t + dt`` (``r1, dr1, ddr1``). ``point_at`` is :func:`point` plus the engine's check of
    ``b`` (it raises, or writes into ``fault``). A stateful controller's state ``z`` (its
    derivative at ``t``: ``dz``) is one more part of the RK4 state: its stages
    ``z + dt/2 dz...`` go into the law with the plant's, and it is advanced with the same
    weights (:func:`zrk4`). Discrete states ``zd`` (``discrete``) are held over the step:
    the law sees them at every stage, and the next sample's value it returns there is
    dropped (:func:`point`; ``ts`` the control period). Returns ``(y1, y2, z)`` at
    ``t + dt``."""
    h = 0.5 * dt
    th = t + h
    s1, s2, zs = y1 + h * g1, y2 + h * g2, z
    if stateful:
        zs = zaxpy(z, h, dz)
    ub, _, f, b, _, dzb = point_at(law, terms, mterms, p, q, qm, zs, first_order, stateful,
                                   mismatch, th, s1, s2, rh, drh, ddrh, fault, zd,
                                   discrete, ts)[:6]
    b1, b2 = derivative(dist, w, first_order, th, s1, s2, f, b, ub)
    s1, s2 = y1 + h * b1, y2 + h * b2
    if stateful:
        zs = zaxpy(z, h, dzb)
    uc, _, f, b, _, dzc = point_at(law, terms, mterms, p, q, qm, zs, first_order, stateful,
                                   mismatch, th, s1, s2, rh, drh, ddrh, fault, zd,
                                   discrete, ts)[:6]
    c1, c2 = derivative(dist, w, first_order, th, s1, s2, f, b, uc)
    s1, s2 = y1 + dt * c1, y2 + dt * c2
    if stateful:
        zs = zaxpy(z, dt, dzc)
    ud, _, f, b, _, dzd = point_at(law, terms, mterms, p, q, qm, zs, first_order, stateful,
                                   mismatch, t + dt, s1, s2, r1, dr1, ddr1, fault,
                                   zd, discrete, ts)[:6]
    d1, d2 = derivative(dist, w, first_order, t + dt, s1, s2, f, b, ud)
    if stateful:
        z = zrk4(z, dt, dz, dzb, dzc, dzd)
    return (y1 + dt / 6 * (g1 + 2 * b1 + 2 * c1 + d1),
            y2 + dt / 6 * (g2 + 2 * b2 + 2 * c2 + d2), z)


@jitable
def fault_code(x1, x2, u, inside):
    """The first fault that applies (as a float): NaN/Inf state, non-finite input, blow-up,
    outside the valid region (``inside`` false); 0 when none does."""
    finite_x = np.isfinite(x1) & np.isfinite(x2)
    big = (np.abs(x1) > BLOWUP) | (np.abs(x2) > BLOWUP)
    return select(finite_x,
                  select(np.isfinite(u),
                         select(big, 1.0 * BLOWN_UP, select(inside, 1.0 * OK, 1.0 * LEFT_REGION)),
                         1.0 * NAN_INPUT),
                  1.0 * NAN_STATE)


@jitable
def crossing(t0, a0, t1, a1, threshold):
    """Where ``|e1|`` crosses ``threshold`` between ``(t0, a0)`` and ``(t1, a1)``, by linear
    interpolation (``t1`` when ``a0 == a1``), as
    :func:`ffntsm_cli.model.metrics.convergence_time`."""
    den = a0 - a1
    same = den == 0.0
    frac = select(same, 1.0, (a0 - threshold) / (den + same))
    return t0 + frac * (t1 - t0)


#: Fields of the running summary (:func:`summary_start`, :func:`summary_update`): the previous
#: sample, the convergence times, TV and effort, the integral errors, and for each mode of the
#: convergence time the sum of squares, count and max of ``|e1|`` after it.
SUMMARY_STATE = ("t_prev", "a_prev", "first_entry", "last_exit", "out_now", "out_ever",
                 "u_prev", "tv", "sq", "sq_before", "max_abs_u", "iae", "ise", "itae",
                 "fe_sq", "fe_n", "fe_max", "le_sq", "le_n", "le_max")


@jitable
def summary_start(like):
    """The running summary before the first sample (``like``: a float or an array of the
    batch's shape). ``first_entry < 0`` and ``last_exit < 0`` mean "not yet"."""
    z = like * 0.0
    return (z, z, z - 1.0, z - 1.0, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z)


@jitable
def gather(sq, n, mx, a, take):
    """``(sq + a^2, n + 1, max(mx, a))`` where ``take``, else ``(sq, n, mx)``."""
    return (select(take, sq + a * a, sq), select(take, n + 1.0, n),
            select(take, np.maximum(mx, a), mx))


@jitable
def summary_update(acc, j, t, e1, u, threshold, selected, first_selected):
    """Add recorded sample ``j`` (time ``t``) to the running summary ``acc``.

    ``selected`` says whether the sample counts for TV and effort (inside the window, on the
    sample step), ``first_selected`` whether it is the first such sample. The convergence
    times follow :func:`ffntsm_cli.model.metrics.convergence_time`: the first entry into
    ``|e1| <= threshold``, and the last re-entry after being outside. IAE, ISE and ITAE add
    the trapezoid between consecutive samples (:func:`ffntsm_cli.model.metrics.integral_errors`).
    The steady state (:func:`ffntsm_cli.model.metrics.steady_state`) gathers the samples with
    ``t >= t_conv``, for both modes: from the first entry on, and since the latest re-entry
    (restarted at each one, so at the end they are the samples after the last exit; all of
    them when ``|e1|`` never was outside). The sample of an entry always counts (the
    interpolated crossing is at most its time); the one before counts only if the crossing
    rounds onto its time.
    """
    (t_prev, a_prev, fe, le, out_now, out_ever, u_prev, tv, sq, sq_before, umax, iae, ise,
     itae, fe_sq, fe_n, fe_max, le_sq, le_n, le_max) = acc
    a = np.abs(e1)
    inside = a <= threshold
    if j == 0:
        fe = select(inside, t, -1.0)
    else:
        cross = crossing(t_prev, a_prev, t, a, threshold)
        entry = (fe < 0.0) * inside
        reentry = out_now * inside
        fe = select(entry, cross, fe)
        le = select(reentry, cross, le)
        h = 0.5 * (t - t_prev)
        iae = iae + h * (a + a_prev)
        ise = ise + h * (a * a + a_prev * a_prev)
        itae = itae + h * (t * a + t_prev * a_prev)
        fe_sq, fe_n, fe_max = gather(fe_sq, fe_n, fe_max, a_prev, entry * (t_prev >= cross))
        le_sq, le_n, le_max = (select(reentry, 0.0, le_sq), select(reentry, 0.0, le_n),
                               select(reentry, 0.0, le_max))
        le_sq, le_n, le_max = gather(le_sq, le_n, le_max, a_prev, reentry * (t_prev >= cross))
    fe_sq, fe_n, fe_max = gather(fe_sq, fe_n, fe_max, a, (fe >= 0.0) * (t >= fe))
    le_sq, le_n, le_max = gather(le_sq, le_n, le_max, a, t >= le)
    out_now = 1.0 - inside
    out_ever = np.maximum(out_ever, out_now)
    umax = np.maximum(umax, np.abs(u))
    if selected:
        if not first_selected:
            tv = tv + np.abs(u - u_prev)  # eq. (41)
        sq_before = sq
        sq = sq + u * u
        u_prev = u
    return (t, a, fe, le, out_now, out_ever, u_prev, tv, sq, sq_before, umax, iae, ise, itae,
            fe_sq, fe_n, fe_max, le_sq, le_n, le_max)
