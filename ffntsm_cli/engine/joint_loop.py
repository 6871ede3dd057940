"""The compiled n-joint closed loop, one trajectory at a time (issue 13): the source of the
engine functions every generated n-joint kernel module holds.

These functions are never called here. :mod:`ffntsm_cli.engine.joint_kernels` copies their
source (:data:`FUNCTIONS`, each decorated with numba's ``njit``) into a module generated per
(law, plant terms, valid region, disturbance), which defines the names they use as globals:

* ``NJ``, ``NP``, ``NQ``, ``NZ``: the number of joints, the lengths of the law's and the
  plant's parameter vectors and the number of controller states per joint (0 for a stateless
  law; constants, so that numba unrolls the loops over the joints);
* ``law_rows(LP)``: the law's parameter rows (one per joint) as a tuple of tuples, and
  ``laws_into(lp, t, q, dq, r, dr, ddr, k, F, v, s, z, dz)``: on each joint ``j``, ``v_j, s_j
  = law(lp[j], t, q_j, q'_j, e1_j, e2_j, q_dj, q_dj', q_dj'', F_j, 1)``, ``law`` the built-in
  scalar law ``(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b) -> (u, s)``, the very function
  the numpy path (:mod:`ffntsm_cli.model.controllers.vector`) calls (written out joint by
  joint: values, not array views, reach the law); a stateful law (``NZ > 0``) is called with
  the tuple ``(z[j, 0], ...)`` and its ``dz`` written into ``dz[j]``;
* ``terms_into(p, t, q, dq, F, B)``: the plant's ``joint_terms`` (the same function as
  :meth:`~ffntsm_cli.model.plants.joints.JointPlant.drift_gain`'s) unpacked into ``F`` (n,)
  and ``B`` (n, n); ``valid_at(p, q, dq)``: its ``joint_valid``;
* ``dist_into(t, q, dq, B, d)``: the printed disturbance of each joint, or zeros; with
  ``disturbance_enters: input``, ``B d`` (``B`` at the same point, as ``terms_into`` left it);
* ``summary_start_all()`` and ``summary_update_all(accs, k, t, e, u, threshold, sel,
  first)``: the running summaries (:func:`ffntsm_cli.engine.steps.summary_start`,
  :func:`~ffntsm_cli.engine.steps.summary_update`), a tuple of ``NJ + 1`` (one per joint on
  ``(e1_i, u_i)``, the last on the Euclidean norm of ``e1`` with ``u = 0``), written out
  joint by joint so that they stay in registers (the same summaries read from and written to
  an array cost five times as much).

The operations, and their order, are those of :func:`ffntsm_cli.engine.multi_joint.
simulate_joints` on one row of its batch: the states ``y1 = q``, ``y2 = q'``, the law per
joint with ``f = F_i``, ``b = 1``, the solve of ``B u = v`` (:func:`joint_solve`, the
elimination of :func:`ffntsm_cli.model.controllers.vector.solve` on one system), ``F + B u +
d`` with ``B u`` summed in joint order, RK4 with ``u`` held (or Euler), a controller state
``z_{k+1} = z_k + dt dz_k`` (``dz`` held with ``u``, the sampled controller of
:mod:`ffntsm_cli.engine.loop`), or for ``RK4_CONTINUOUS`` the law, the solve and ``dz`` at
every RK4 stage (:func:`joint_stage`, the references at ``(k + 1/2) dt`` in ``rh, drh,
ddrh``) with ``z`` one more RK4 state, and the checks of
each step in the numpy engine's order (the *phase* of a fault: 0 the state after a step, 1
a singular ``B`` at a sample, 2 the sample's state and input). A fault stops its trajectory
only and is written into its row of ``faults``: ``[code, t, phase, pivot, det B, q..., q'...]``.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.engine.steps import (
    ABORTED,
    B_MIN,
    BLOWN_UP,
    BLOWUP,
    EULER,
    GAIN_VANISHED,
    LEFT_REGION,
    NAN_INPUT,
    NAN_STATE,
    OK,
    RK4_CONTINUOUS,
)

#: Entries of a fault row before the state: code, time, phase, smallest pivot, det B.
FAULT_HEAD = ("status", "fault_t", "phase", "pivot", "det")
#: Fields of a running summary (:data:`ffntsm_cli.engine.steps.SUMMARY_STATE`).
NSUM = 20
#: The kernel counts its steps done and reads the abort flag every this many steps.
TICK = 4096
#: The functions a generated module holds, in this order (the last is its cached entry).
FUNCTIONS = ("joint_solve", "joint_accel", "joint_stage", "joint_code", "joint_stop",
             "joint_run", "drive")

# The names the generated module defines (module docstring); unused placeholders here.
NJ = NP = NQ = NZ = 0
terms_into = valid_at = dist_into = law_rows = laws_into = to_fixed_tuple = None
summary_start_all = summary_update_all = None


def joint_solve(B, v, A, x, u):
    """``u`` with ``B u = v`` by Gaussian elimination with partial pivoting, in the order of
    :func:`ffntsm_cli.model.controllers.vector.solve` (``A``, ``x``: work arrays); returns
    ``(smallest |pivot|, det B)``, the pivot NaN when a diagonal entry is not finite."""
    for i in range(NJ):
        x[i] = v[i]
        for j in range(NJ):
            A[i, j] = B[i, j]
    sign = 1.0
    for k in range(NJ - 1):
        p, best = k, np.abs(A[k, k])
        for i in range(k + 1, NJ):  # numpy's argmax: the first maximum, a NaN before all
            a = np.abs(A[i, k])
            if a > best or (np.isnan(a) and not np.isnan(best)):
                p, best = i, a
        if p != k:
            sign = -sign
            for j in range(NJ):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            x[k], x[p] = x[p], x[k]
        for i in range(k + 1, NJ):
            m = A[i, k] / A[k, k]
            for j in range(k, NJ):
                A[i, j] = A[i, j] - m * A[k, j]
            x[i] = x[i] - m * x[k]
    for k in range(NJ - 1, -1, -1):
        acc = x[k]
        for j in range(k + 1, NJ):
            acc = acc - A[k, j] * u[j]
        u[k] = acc / A[k, k]
    finite, pivot, det = True, np.inf, sign
    for k in range(NJ):
        a = np.abs(A[k, k])
        finite = finite and np.isfinite(a)
        pivot = min(pivot, a)
        det = det * A[k, k]
    return (pivot if finite else np.nan), det


def joint_accel(p, t, q, dq, u, F, B, d, out):
    """``out = F(q, q') + B(q) u + d(t, q, q')``, ``(B u)_i`` summed in joint order."""
    terms_into(p, t, q, dq, F, B)
    dist_into(t, q, dq, B, d)
    for i in range(NJ):
        bu = B[i, 0] * u[0]
        for j in range(1, NJ):
            bu = bu + B[i, j] * u[j]
        out[i] = F[i] + bu + d[i]


def joint_stage(p, lp, t, q, dq, r, dr, ddr, k, z, F, B, v, s, A, xw, u, dz, d, out):
    """The controller and ``out = q''`` at an inner RK4 stage ``(t, q, q', z)`` of
    ``control_update: continuous`` (reference column ``k`` of ``r, dr, ddr``): the law per
    joint, the solve of ``B u = v``, ``F + B u + d``, each joint's ``dz``. Returns ``(bad,
    pivot, det)``, ``bad`` a singular ``B`` (the check of a sample)."""
    terms_into(p, t, q, dq, F, B)
    laws_into(lp, t, q, dq, r, dr, ddr, k, F, v, s, z, dz)
    pivot, det = joint_solve(B, v, A, xw, u)
    scale, nan_b = 1.0, False
    for a in range(NJ):
        for b in range(NJ):
            nan_b = nan_b or np.isnan(B[a, b])
            scale = max(scale, np.abs(B[a, b]))
    dist_into(t, q, dq, B, d)
    for a in range(NJ):
        bu = B[a, 0] * u[0]
        for b in range(1, NJ):
            bu = bu + B[a, b] * u[b]
        out[a] = F[a] + bu + d[a]
    return nan_b or not pivot >= B_MIN * scale, pivot, det


def joint_code(p, q, dq, u):
    """The first fault that applies over all joints (NaN/Inf state, non-finite input,
    blow-up, outside the valid region), or ``OK``: :func:`ffntsm_cli.engine.steps.fault_code`
    for n joints."""
    finite_x, finite_u, big = True, True, False
    for j in range(NJ):
        finite_x = finite_x and np.isfinite(q[j]) and np.isfinite(dq[j])
        finite_u = finite_u and np.isfinite(u[j])
        big = big or np.abs(q[j]) > BLOWUP or np.abs(dq[j]) > BLOWUP
    if not finite_x:
        return NAN_STATE
    if not finite_u:
        return NAN_INPUT
    if big:
        return BLOWN_UP
    if valid_at(p, q, dq):
        return OK
    return LEFT_REGION


def joint_stop(fault, code, t, phase, pivot, det, q, dq):
    """Write a fault row (module docstring)."""
    fault[0], fault[1], fault[2], fault[3], fault[4] = code, t, phase, pivot, det
    for j in range(NJ):
        fault[5 + j] = q[j]
        fault[5 + NJ + j] = dq[j]


def joint_run(LP, p, Z0, i, x0, r, dr, ddr, rh, drh, ddrh, dt, n, scheme, every, record, rec,
              threshold, j_lo, j_hi, stride, acc, final, fault, abort, done):
    """Trajectory ``i`` of the batch ``x0`` over ``n`` steps of ``dt``, recorded at every
    ``every``-th step (``simulation.record_every``): its record
    ``rec[i]`` (``(6 + NZ, NJ, n // every + 1)``: ``q, q', e1, e2, s, u`` and the controller
    states,
    ``Z0`` (NJ, NZ) at the start; ``rh, drh, ddrh``: the references at ``(k + 1/2) dt`` for
    ``RK4_CONTINUOUS``) or its running summaries
    ``acc[i]`` (``(NJ + 1, NSUM)``, module docstring; samples ``j_lo..j_hi`` by ``stride``
    count for TV and effort, indices of recorded samples), its last recorded ``(q, q')`` in
    ``final[i]`` and its fault in
    ``fault[i]``. ``LP``: the law's parameters, a row per joint; ``p``: the plant's."""
    y1, y2, g2 = np.empty(NJ), np.empty(NJ), np.empty(NJ)
    F, B, d, v, u, s, e = (np.empty(NJ), np.empty((NJ, NJ)), np.empty(NJ), np.empty(NJ),
                           np.empty(NJ), np.empty(NJ), np.empty(NJ))
    A, xw, zero = np.empty((NJ, NJ)), np.empty(NJ), np.zeros(NJ)
    z, dz = np.empty((NJ, NZ)), np.zeros((NJ, NZ))
    zs, dzb, dzc, dzd = (np.zeros((NJ, NZ)), np.zeros((NJ, NZ)), np.zeros((NJ, NZ)),
                         np.zeros((NJ, NZ)))
    us = np.empty(NJ)
    for j in range(NJ):
        for c in range(NZ):
            z[j, c] = Z0[j, c]
    s1, s2, b2, c1, c2, d2 = (np.empty(NJ), np.empty(NJ), np.empty(NJ), np.empty(NJ),
                              np.empty(NJ), np.empty(NJ))
    for j in range(NJ):
        y1[j], y2[j] = x0[i, j], x0[i, NJ + j]
    fi, lp = fault[i], law_rows(LP)
    fi[0] = OK
    accs = summary_start_all()
    code = ABORTED if abort[0] != 0 else joint_code(p, y1, y2, zero)
    if code != OK:
        joint_stop(fi, code, 0.0, 0, np.nan, np.nan, y1, y2)
        n = -1  # no step
    nsel, next_sel, h = 0, j_lo, 0.5 * dt
    next_rec, jr = 0, 0
    last1, last2 = np.full(NJ, np.nan), np.full(NJ, np.nan)
    for k in range(n + 1):
        t = k * dt
        if (k & (TICK - 1)) == 0 and k > 0:
            done[0] += TICK
            if abort[0] != 0:
                joint_stop(fi, ABORTED, t, 0, np.nan, np.nan, y1, y2)
                break
        terms_into(p, t, y1, y2, F, B)
        laws_into(lp, t, y1, y2, r, dr, ddr, k, F, v, s, z, dz)
        pivot, det = joint_solve(B, v, A, xw, u)
        scale, nan_b = 1.0, False
        for a in range(NJ):
            for b in range(NJ):
                nan_b = nan_b or np.isnan(B[a, b])
                scale = max(scale, np.abs(B[a, b]))
        if nan_b or not pivot >= B_MIN * scale:
            joint_stop(fi, GAIN_VANISHED, t, 1, pivot, det, y1, y2)
            break
        dist_into(t, y1, y2, B, d)
        for a in range(NJ):
            bu = B[a, 0] * u[0]
            for b in range(1, NJ):
                bu = bu + B[a, b] * u[b]
            g2[a] = F[a] + bu + d[a]
        code = joint_code(p, y1, y2, u)
        if code != OK:
            joint_stop(fi, code, t, 2, pivot, det, y1, y2)
            break
        for j in range(NJ):
            e[j] = y1[j] - r[j, k]
        if k == next_rec:
            next_rec += every
            if record:
                for j in range(NJ):
                    rec[i, 0, j, jr] = y1[j]
                    rec[i, 1, j, jr] = y2[j]
                    rec[i, 2, j, jr] = e[j]
                    rec[i, 3, j, jr] = y2[j] - dr[j, k]
                    rec[i, 4, j, jr] = s[j]
                    rec[i, 5, j, jr] = u[j]
                    for c in range(NZ):
                        rec[i, 6 + c, j, jr] = z[j, c]
            else:
                sel = jr == next_sel and jr <= j_hi
                if sel:
                    next_sel += stride
                accs = summary_update_all(accs, jr, t, e, u, threshold, sel, nsel == 0)
                if sel:
                    nsel += 1
            for j in range(NJ):
                last1[j], last2[j] = y1[j], y2[j]
            jr += 1
        if k == n:
            break
        if scheme == EULER:
            for j in range(NJ):
                y1[j], y2[j] = y1[j] + dt * y2[j], y2[j] + dt * g2[j]
        elif scheme != RK4_CONTINUOUS:  # RK4, u held: the stages of simulate_joints
            th = t + h
            for j in range(NJ):
                s1[j], s2[j] = y1[j] + h * y2[j], y2[j] + h * g2[j]
            joint_accel(p, th, s1, s2, u, F, B, d, b2)  # stage b: (s2, b2)
            for j in range(NJ):
                c1[j] = s2[j]
                s1[j], s2[j] = y1[j] + h * c1[j], y2[j] + h * b2[j]
            joint_accel(p, th, s1, s2, u, F, B, d, c2)  # stage c: (s2, c2)
            for j in range(NJ):
                c1[j] = s2[j]
                s1[j], s2[j] = y1[j] + dt * s2[j], y2[j] + dt * c2[j]
            joint_accel(p, t + dt, s1, s2, u, F, B, d, d2)  # stage d: (s2, d2)
            for j in range(NJ):
                b1 = y2[j] + h * g2[j]
                y1[j], y2[j] = (y1[j] + dt / 6 * (y2[j] + 2 * b1 + 2 * c1[j] + s2[j]),
                                y2[j] + dt / 6 * (g2[j] + 2 * b2[j] + 2 * c2[j] + d2[j]))
        else:  # RK4, u and dz at every stage, z one more RK4 state (steps.advance_continuous)
            th = t + h
            for j in range(NJ):
                s1[j], s2[j] = y1[j] + h * y2[j], y2[j] + h * g2[j]
                for c in range(NZ):
                    zs[j, c] = z[j, c] + h * dz[j, c]
            bad, pivot, det = joint_stage(p, lp, th, s1, s2, rh, drh, ddrh, k, zs, F, B, v, s,
                                          A, xw, us, dzb, d, b2)  # stage b: (s2, b2)
            if bad:
                joint_stop(fi, GAIN_VANISHED, th, 1, pivot, det, s1, s2)
                break
            for j in range(NJ):
                c1[j] = s2[j]
                s1[j], s2[j] = y1[j] + h * c1[j], y2[j] + h * b2[j]
                for c in range(NZ):
                    zs[j, c] = z[j, c] + h * dzb[j, c]
            bad, pivot, det = joint_stage(p, lp, th, s1, s2, rh, drh, ddrh, k, zs, F, B, v, s,
                                          A, xw, us, dzc, d, c2)  # stage c: (s2, c2)
            if bad:
                joint_stop(fi, GAIN_VANISHED, th, 1, pivot, det, s1, s2)
                break
            for j in range(NJ):
                c1[j] = s2[j]
                s1[j], s2[j] = y1[j] + dt * s2[j], y2[j] + dt * c2[j]
                for c in range(NZ):
                    zs[j, c] = z[j, c] + dt * dzc[j, c]
            bad, pivot, det = joint_stage(p, lp, t + dt, s1, s2, r, dr, ddr, k + 1, zs, F, B, v,
                                          s, A, xw, us, dzd, d, d2)  # stage d: (s2, d2)
            if bad:
                joint_stop(fi, GAIN_VANISHED, t + dt, 1, pivot, det, s1, s2)
                break
            for j in range(NJ):
                b1 = y2[j] + h * g2[j]
                y1[j], y2[j] = (y1[j] + dt / 6 * (y2[j] + 2 * b1 + 2 * c1[j] + s2[j]),
                                y2[j] + dt / 6 * (g2[j] + 2 * b2[j] + 2 * c2[j] + d2[j]))
                for c in range(NZ):
                    z[j, c] = z[j, c] + dt / 6 * (dz[j, c] + 2 * dzb[j, c] + 2 * dzc[j, c]
                                                  + dzd[j, c])
        if scheme != RK4_CONTINUOUS:
            for j in range(NJ):
                for c in range(NZ):
                    z[j, c] = z[j, c] + dt * dz[j, c]  # dz held with u
        code = joint_code(p, y1, y2, zero)
        if code != OK:
            joint_stop(fi, code, t + dt, 0, np.nan, np.nan, y1, y2)
            break
    for c in range(NJ + 1):
        for m in range(NSUM):
            acc[i, c, m] = accs[c][m]
    if fi[0] == OK:
        for j in range(NJ):
            final[i, j], final[i, NJ + j] = last1[j], last2[j]


def drive(LP, P, Z0, x0, i0, i1, r, dr, ddr, rh, drh, ddrh, dt, n, scheme, every, record, rec,
          threshold, j_lo, j_hi, stride, acc, final, fault, abort, done):
    """Trajectories ``i0 <= i < i1`` of the batch ``x0``, one :func:`joint_run` each, with
    the plant's parameters ``P`` as a tuple of ``NQ`` floats, ``Z0`` the controller's initial
    states (NJ, NZ); ``done[0]`` counts the steps
    taken, ``abort[0] != 0`` stops (read before each trajectory and every :data:`TICK`
    steps). Compiled only (``cache=True, nogil=True``)."""
    p = to_fixed_tuple(P, NQ)
    for i in range(i0, i1):
        before = done[0]
        joint_run(LP, p, Z0, i, x0, r, dr, ddr, rh, drh, ddrh, dt, n, scheme, every, record,
                  rec, threshold, j_lo, j_hi, stride, acc, final, fault, abort, done)
        done[0] = before + n + 1
