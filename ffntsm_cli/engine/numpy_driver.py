"""The numpy driver of the fixed-step loop: :func:`ffntsm_cli.engine.loop.run` on arrays, the
whole batch (or each group of trajectories sharing their parameters) one step at a time.

:func:`ffntsm_cli.engine.simulate.simulate` runs it for plugins without a pure form, without
numba, and for runs too small to pay for loading a kernel; it gives the compiled kernel's
numbers to rounding (``tests/test_kernels.py``).
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.engine import steps
from ffntsm_cli.engine.loop import NFAULT, NOUT, run
from ffntsm_cli.engine.parameters import numpy_functions, numpy_terms
from ffntsm_cli.engine.realistic import DEFAULT_ESTIMATOR, SENSOR_OFF, delay_line
from ffntsm_cli.engine.steps import B_MIN, GAIN_VANISHED, OK, fault_reason
from ffntsm_cli.model.errors import SimulationError

__all__ = ["reason", "run_numpy"]


def reason(code, plant, b, i, batch) -> str:
    """The words of fault ``code`` (:func:`ffntsm_cli.engine.steps.fault_reason`), naming
    trajectory ``i`` in a batch of more than one."""
    what = fault_reason(code, plant.valid_region, b)
    return what + (f" (trajectory {i})" if batch > 1 else "")


def run_numpy(plant, controller, disturbance, x0, parameters, z0, ref, ref_half, dt, n,
               scheme, every, record, rec, threshold, selection, progress, model=None,
               control=(False, 1, 0, None), sensor=(SENSOR_OFF, 0, None, DEFAULT_ESTIMATOR),
               zd0=None):
    """The numpy driver: :func:`ffntsm_cli.engine.loop.run` on arrays, one call per group of
    trajectories sharing their parameters (:meth:`ParameterBlock.groups`; one group unless
    the block varies).

    Fills ``rec`` (record mode) and returns the same per-trajectory matrix as the kernel
    (:data:`ffntsm_cli.engine.loop.OUT_FIELDS`). With a record, the first fault raises (the
    earliest of the groups'); without, failed trajectories go on as NaN until the end (their
    summaries are discarded). ``control``: ``(realistic, period, delay, act)``, ``sensor``:
    ``(sen, seed, tid, (est_start, est_update))`` (:mod:`ffntsm_cli.engine.realistic`;
    ``seed`` one for all or one per trajectory; the estimator's functions). ``zd0``: the
    initial discrete state, shape ``(N, nd)`` (default none, ``(N, 0)``). The disturbance is
    called as ``disturbance(t, x1, x2, *w)`` with the
    group's named constants ``w`` (none without them).
    """
    groups = parameters.groups()
    zd0 = np.zeros((x0.shape[0], 0)) if zd0 is None else zd0

    def row(i):
        return (*parameters.row(i), parameters.constant_row(i))

    if len(groups) == 1:
        return _run_group(plant, controller, disturbance, x0, row(0), z0, ref,
                          ref_half, dt, n, scheme, every, record, rec, threshold, selection,
                          progress, np.arange(x0.shape[0]), x0.shape[0],
                          (model, parameters.model_row(0)), control, sensor, zd0)
    out = np.empty((x0.shape[0], NOUT))
    errors = []
    for g, idx in enumerate(groups):
        part = None if progress is None else (
            lambda f, g=g: progress((g + f) / len(groups)))
        sub = np.empty((idx.size, *rec.shape[1:])) if record else rec
        try:
            out[idx] = _run_group(plant, controller, disturbance, x0[idx], row(idx[0]),
                                  z0[idx], ref, ref_half, dt, n, scheme, every, record, sub,
                                  threshold, selection, part, idx, x0.shape[0],
                                  (model, parameters.model_row(idx[0])), control, sensor,
                                  zd0[idx])
        except SimulationError as exc:
            errors.append(exc)
            continue
        if record:
            rec[idx] = sub
    if errors:
        raise min(errors, key=lambda e: e.t)
    return out


def _run_group(plant, controller, disturbance, x0, row, z0, ref, ref_half, dt, n, scheme,
               every, record, rec, threshold, selection, progress, index, batch,
               nominal=(None, ()), control=(False, 1, 0, None),
               sensor=(SENSOR_OFF, 0, None, DEFAULT_ESTIMATOR), zd0=None):
    """:func:`run_numpy` on the trajectories ``index`` of the batch of ``batch``, which share
    the parameters ``row = (p, q, w)`` (``w``: the named constants) and
    ``nominal = (model, q^)`` (no model: None; ``index`` numbers them in the messages);
    ``zd0``: their initial discrete states, shape ``(len(index), nd)``."""
    label = controller.label
    first_order = plant.first_order
    n_traj = x0.shape[0]
    out = np.full((n_traj, NOUT), np.nan)
    fault = np.full((NFAULT, n_traj), np.nan)  # rows: FAULT_FIELDS
    fault[0] = OK
    law, terms, valid = numpy_functions(controller, plant)
    model, qm = nominal
    mismatch = model is not None
    mterms = numpy_terms(model) if mismatch else terms

    def flag(code, t, y1, y2, b=np.nan):
        """Record the faults ``code != 0`` (raise the first one in record mode)."""
        new = (np.asarray(code) != OK) & (fault[0] == OK)
        if not new.any():
            return
        y1, y2, b = (np.broadcast_to(np.asarray(v, dtype=float), (n_traj,)) for v in (y1, y2, b))
        code = np.broadcast_to(np.asarray(code, dtype=float), (n_traj,))
        if record:
            i = int(np.argmax(new))
            raise SimulationError(label, t, (y1[i], y2[i]),
                                  reason(code[i], plant, b[i], int(index[i]), batch))
        for r, v in enumerate((code, t, y1, y2, b)):
            fault[r, new] = v[new] if np.ndim(v) else v

    def point_at(law, terms, mterms, p, q, qm, z, first_order, stateful, mismatch, t, y1, y2,
                 r, dr, ddr, fault, zd, discrete, ts):
        res = steps.point(law, terms, mterms, p, q, qm, z, first_order, stateful, mismatch, t,
                          y1, y2, r, dr, ddr, zd, discrete, ts)
        b = res[3]
        flag(np.where(np.abs(b) < B_MIN, GAIN_VANISHED, OK), t, y1, res[4], b)
        return res

    def check(fault, code, t, y1, y2):
        flag(code, t, y1, y2)
        return False  # the batch goes on: a failed trajectory does not stop the others

    def tick(fault, abort, done, k, t, y1, y2):
        if progress is not None and k > 0:
            progress(k / n)
        return False

    # progress about every hundredth of the run (a power of two of steps)
    mask = (1 << (max(1, n // 100).bit_length() - 1)) - 1
    p, q, w = row
    realistic, period, delay, act = control
    sen, seed, tid, (est_start, est_update) = sensor
    tid = index if tid is None else tid[index]
    seed = seed[index] if np.ndim(seed) else seed

    def dist(t, x1, x2, w):
        return disturbance(t, x1, x2, *w)

    z = tuple(z0.T)  # the controller state, one array per state (none for a stateless law)
    zd = () if zd0 is None else tuple(zd0.T)  # the discrete state (none without one)
    # faults are found by the checks, not by numpy's warnings
    with np.errstate(all="ignore"):
        run(law, terms, mterms, valid, dist, point_at, check, tick, first_order,
            len(z) > 0, len(zd) > 0, mismatch, realistic, p, q, qm, z, zd, w, slice(None),
            x0[:, 0].copy(), x0[:, 1].copy(), *ref, *ref_half, dt, n, scheme, every, record, rec,
            threshold, *selection, out, fault, None, None, mask, act, period, delay,
            delay_line(delay, n_traj), sen, seed, tid, est_start, est_update)
    return out
