"""The compiled kernel's side of the fixed-step loop: :func:`drive` and the callables it gives
:func:`ffntsm_cli.engine.loop.run` (``point_at``, ``check``, ``tick``).

These functions run compiled only, inside the module :mod:`ffntsm_cli.engine.kernels` generates
for each (law, plant, disturbance); there the plugin's functions and the engine's callables
are globals, and ``NP``, ``NQ``, ``NZ``, ``NM``, ``NE``, ``ND`` (the lengths of the law's and the
plant's parameter vectors, of the controller state, of the nominal model's vector and of the
named constants of the disturbance, of the discrete state) and numba's
``to_fixed_tuple`` are defined.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.engine.loop import NFAULT, run
from ffntsm_cli.engine.steps import ABORTED, B_MIN, GAIN_VANISHED, OK, point
from ffntsm_cli.model.jit import jitable

#: The kernel counts its steps done and reads the abort flag every this many steps (a power
#: of two).
TICK = 4096


@jitable
def kernel_point(law, terms, mterms, p, q, qm, z, first_order, stateful, mismatch, t, y1, y2, r,
                 dr, ddr, fault, zd, discrete, ts):
    """:func:`ffntsm_cli.engine.steps.point` with the check of ``b``: a vanishing gain is
    written into ``fault`` (``[code, t, x1, x2, b]``) unless a fault is there already.
    Returns what ``point`` does (``zn`` seventh for a ``discrete`` law)."""
    res = point(law, terms, mterms, p, q, qm, z, first_order, stateful, mismatch, t, y1, y2, r,
                dr, ddr, zd, discrete, ts)
    b = res[3]
    if np.abs(b) < B_MIN and fault[0] == OK:
        fault[0] = GAIN_VANISHED
        fault[1] = t
        fault[2] = y1
        fault[3] = res[4]
        fault[4] = b
    return res


@jitable
def _stop(fault, code, t, y1, y2):
    fault[0] = code
    fault[1] = t
    fault[2] = y1
    fault[3] = y2


@jitable
def kernel_check(fault, code, t, y1, y2):
    """The kernel's ``check`` (:mod:`ffntsm_cli.engine.loop`): stop at the first fault, the one
    already in ``fault`` or ``code`` (written into ``fault``)."""
    if fault[0] != OK:
        return True
    if code != OK:
        _stop(fault, code, t, y1, y2)
        return True
    return False


@jitable
def kernel_tick(fault, abort, done, k, t, y1, y2):
    """The kernel's ``tick``: count :data:`TICK` steps done (after the first call) and stop
    when ``abort[0]`` is set."""
    if k > 0:
        done[0] += TICK
    if abort[0] != 0:
        _stop(fault, ABORTED, t, y1, y2)
        return True
    return False


@jitable
def drive(law, terms, mterms, valid, dist, point_at, check, tick, first_order, stateful,
          discrete, mismatch, realistic, P, Q, M, E, index, Z, x0, ZD, i0, i1, r, dr, ddr, rh,
          drh, ddrh, dt, n, scheme, every, record, rec, threshold, j_lo, j_hi, stride, out, abort,
          done, act, period, delay, sen, seed, tid, est_start, est_update):
    """Trajectories ``i0 <= i < i1`` of the batch ``x0``, one :func:`ffntsm_cli.engine.loop.run`
    each (``rec``, ``out``: as there), with row ``index[i]`` of the parameter block ``P, Q``
    and row ``i`` of the controller state ``Z`` as tuples of ``NP``, ``NQ`` and ``NZ`` floats
    (values, not arrays: no reference counting in the inner calls; the generated module fixes
    the three lengths), and row ``index[i]`` of the nominal model's block ``M`` as ``NM``
    floats (``NM = 0`` without a mismatch), and row ``index[i]`` of ``E``, the named constants
    of the disturbance, as ``NE`` floats ``w`` (``NE = 0`` without them), and row ``i`` of
    ``ZD``, the initial discrete state, as ``ND`` floats ``zd`` (``discrete``: ``ND > 0``).
    ``abort[0] != 0`` stops the loop (checked before each trajectory and every :data:`TICK` steps);
    ``done[0]`` counts the steps taken.
    ``realistic``, ``act``, ``period``, ``delay``: the sampling, delay and actuator
    (:mod:`ffntsm_cli.engine.realistic`; one delay line, reset per trajectory); ``sen``,
    ``seed``, ``tid``: the sensor, each trajectory's noise seed and its index in the run
    (``seed[i]``, ``tid[i]``); ``est_start``, ``est_update``: the estimator's functions.
    Compiled only.
    """
    fault = np.zeros(NFAULT)
    line = np.zeros(delay + 1)
    for i in range(i0, i1):
        for c in range(NFAULT):
            fault[c] = 0.0
        before = done[0]
        # names of the generated module (_HEADER)
        g = index[i]
        p, q, z = to_fixed_tuple(P[g], NP), to_fixed_tuple(Q[g], NQ), to_fixed_tuple(Z[i], NZ)  # noqa: F821
        qm = to_fixed_tuple(M[g], NM)  # noqa: F821
        w = to_fixed_tuple(E[g], NE)  # noqa: F821
        zd = to_fixed_tuple(ZD[i], ND)  # noqa: F821
        run(law, terms, mterms, valid, dist, point_at, check, tick, first_order, stateful,
            discrete, mismatch, realistic, p, q, qm, z, zd, w, i, x0[i, 0], x0[i, 1], r, dr, ddr,
            rh, drh, ddrh, dt, n, scheme, every, record, rec, threshold, j_lo, j_hi, stride, out,
            fault, abort, done, TICK - 1, act, period, delay, line, sen, seed[i], tid[i], est_start,
            est_update)
        done[0] = before + n + 1
