"""The sliding motion of the adaptive integrator, joint by joint (n-joint plants).

Each joint ``i`` of a trajectory has its own mode (the working array ``joint``, shape
``(n, N)``): ``FREE`` (the closed loop's own rate), ``SLIDING`` on its surface ``s_i = 0``, or
``RESTING`` at ``e_i = 0`` where its sliding motion ends. The rules are the one-joint ones
(:mod:`ffntsm_cli.engine.adaptive.stepper`, "Sliding motion") applied per joint: a free joint
whose ``s_i`` changed sign on about three recent accepted steps, and where the law points
towards ``s_i = 0`` from both sides (the rate evaluated at ``q_i' +- delta``), is projected
onto its surface and follows ``e1_i' = e2_i``, ``e2_i' = -(ds_i/de1_i / ds_i/de2_i) e2_i``; it
leaves as soon as the check fails, and rests at ``e_i = 0`` once ``e1_i`` crosses zero.

Why per joint is Filippov's solution here: the law knows the plant (``u = B^-1 v``, eq. (33)
in vector form, exact model), so ``q'' = F + B u + d = q''_d - bracket + d`` joint by joint:
joint ``i``'s switching enters only joint ``i``'s acceleration. The two sides of ``s_i = 0``
differ in that component only, and the convex combination that keeps ``s_i' = 0`` changes
only it; the other joints keep the closed loop's rate (their own modes). The recorded input of
a trajectory with a sliding joint is the equivalent control ``B^-1 (q''_sliding - F - d)``
(:func:`sliding_input`).
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.engine.adaptive.schemes import _FD
from ffntsm_cli.engine.adaptive.stepper import CHATTER, CHATTER_DECAY, _delta, _Field
from ffntsm_cli.engine.multi_joint import disturbance_at
from ffntsm_cli.model.controllers.vector import solve

FREE, SLIDING, RESTING = 0, 1, 2


def _gradient(surface, e1, e2):
    """Central-difference ``(ds/de1, ds/de2)`` (the one-joint loop's)."""
    d1 = _FD * np.maximum(np.abs(e1), _FD)
    d2 = _FD * np.maximum(np.abs(e2), _FD)
    return ((surface(e1 + d1, e2) - surface(e1 - d1, e2)) / (2 * d1),
            (surface(e1, e2 + d2) - surface(e1, e2 - d2)) / (2 * d2))


def mixed_rate(loop, t, y, out, modes):
    """The rate with every joint in its mode (``modes`` of shape ``(n, N)``)."""
    loop.rate(t, y, out)
    n = loop.n
    r, dr, ddr = loop._refs(t)
    for i in range(n):
        sl, st = modes[i] == SLIDING, modes[i] == RESTING
        if sl.any():
            e2 = y[n + i] - dr[i]
            g1, g2 = _gradient(loop.surface_of(i), y[i] - r[i], e2)
            out[n + i] = np.where(sl, ddr[i] - np.where(e2 == 0.0, 0.0, g1 / g2 * e2),
                                  out[n + i])
        if st.any():
            out[i] = np.where(st, dr[i], out[i])
            out[n + i] = np.where(st, ddr[i], out[n + i])


def groups(loop, w, dp5, ros3):
    """The kernel groups of a step attempt: all joints free (DOPRI5 or ROS3 by the stiffness
    switch), or some joint not free (DOPRI5 on :func:`mixed_rate`)."""
    busy = (w.joint != FREE).any(axis=0)
    sel = np.flatnonzero(busy)
    modes = w.joint[:, sel]
    field = _Field(lambda t, y, out, u=None: mixed_rate(loop, t, y, out, modes))
    return ((~busy & ~w.stiff, dp5, loop), (~busy & w.stiff, ros3, loop), (busy, dp5, field))


def _project(loop, i, t, y):
    """``y`` with joint ``i``'s rate moved onto ``s_i = 0`` (three Newton steps)."""
    n, surface = loop.n, loop.surface_of(i)
    r, dr, _ = loop._refs(t)
    e1, e2 = y[i] - r[i], y[n + i] - dr[i]
    for _ in range(3):
        e2 = e2 - surface(e1, e2) / _gradient(surface, e1, e2)[1]
    out = y.copy()
    out[n + i] = e2 + dr[i]
    return out


def _attracts(loop, i, t, y, delta):
    """Filippov's condition for joint ``i`` at states on its surface, both sides checked."""
    n = loop.n
    r, dr, ddr = loop._refs(t)
    g1, g2 = _gradient(loop.surface_of(i), y[i] - r[i], y[n + i] - dr[i])
    ok = np.isfinite(g1) & np.isfinite(g2) & (g2 > 0)
    for side in (1.0, -1.0):
        ys = y.copy()
        ys[n + i] = y[n + i] + side * delta
        fs = np.empty_like(ys)
        loop.rate(t, ys, fs)
        ok &= side * (g1 * (ys[n + i] - dr[i]) + g2 * (fs[n + i] - ddr[i])) < 0
    return ok


def sliding_modes(loop, w, acc, after_reject, t_new, y_new, f_new, rtol, atol):
    """Enter, keep, leave or end each joint's sliding motion at the accepted steps
    (``y_new``, ``f_new`` updated; module docstring). A free joint is a candidate when its
    chattering count is reached, or when the step was retried (``after_reject``) and ``s_i``
    lies within a few local error tolerances of zero, as for one joint."""
    n = loop.n
    sel = np.flatnonzero(acc)
    before = w.joint[:, sel].copy()
    t, y = t_new[sel], y_new[:, sel]
    r, dr, _ = loop._refs(t)
    e1_old = w.y[:n, sel] - loop._refs(w.t[sel])[0]
    delta = _delta(y, rtol, atol)
    for i in range(n):
        mode = w.joint[i, sel]
        crossed = (mode == SLIDING) & (e1_old[i] * (y[i] - r[i]) <= 0.0)
        mode[crossed] = RESTING
        free = np.flatnonzero(mode == FREE)
        if free.size:
            s = loop.surface_of(i)(y[i, free] - r[i, free], y[n + i, free] - dr[i, free])
            sgn = np.sign(s)
            cols = sel[free]
            flip = (sgn * w.sign[i, cols]) < 0
            w.score[i, cols] = CHATTER_DECAY * w.score[i, cols] + flip
            w.sign[i, cols] = np.where(sgn != 0, sgn, w.sign[i, cols])
            chat = w.score[i, cols] >= CHATTER
            near = ~chat & after_reject[cols]
            if near.any():  # a retried step within a few tolerances of s_i = 0
                e1n, e2n = y[i, free] - r[i, free], y[n + i, free] - dr[i, free]
                g2 = _gradient(loop.surface_of(i), e1n[near], e2n[near])[1]
                near[near] = np.abs(s[near]) <= np.abs(g2) * delta[free][near]
            cand = free[chat | near]
            if cand.size:
                yp = _project(loop, i, t[cand], y[:, cand])
                go = _attracts(loop, i, t[cand], yp, delta[cand]) & np.isfinite(yp).all(axis=0)
                y[:, cand[go]] = yp[:, go]
                mode[cand[go]] = SLIDING
                w.score[i, sel[cand]] = 0.0
        on = np.flatnonzero((mode == SLIDING) & (before[i] == SLIDING))
        if on.size:
            yp = _project(loop, i, t[on], y[:, on])
            stay = np.isfinite(yp).all(axis=0) & _attracts(loop, i, t[on], yp, delta[on])
            y[:, on[stay]] = yp[:, stay]
            mode[on[~stay]] = FREE
        still = mode == RESTING
        y[i, still], y[n + i, still] = r[i, still], dr[i, still]
        w.joint[i, sel] = mode
    changed = (w.joint[:, sel] != FREE).any(axis=0) | (w.joint[:, sel] != before).any(axis=0)
    y_new[:, sel] = y
    if changed.any():
        cols = sel[changed]
        out = np.empty((2 * n, cols.size))
        mixed_rate(loop, t_new[cols], y_new[:, cols], out, w.joint[:, cols])
        f_new[:, cols] = out
    busy = (w.joint != FREE).any(axis=0)
    w.slide = busy
    w.stiff = np.where(busy, False, w.stiff)


def sliding_input(loop, t, y, modes, u):
    """The recorded input, ``(N, n)``: the equivalent control ``B^-1 (q''_mixed - F - d)``
    where a joint is not free, else the law's ``u``."""
    busy = (modes != FREE).any(axis=0)
    if not busy.any():
        return u
    cols = np.flatnonzero(busy)
    out = np.empty((2 * loop.n, cols.size))
    mixed_rate(loop, t[cols], y[:, cols], out, modes[:, cols])
    q, dq = loop._split(y[:, cols])
    F, B = loop.plant.drift_gain(q, dq)
    u = np.array(u, dtype=float)
    u[cols] = solve(B, out[loop.n:].T - F
                    - disturbance_at(loop.disturbance, B, t[cols], q, dq))[0]
    return u
