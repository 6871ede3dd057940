"""Running a compiled kernel over a batch: :func:`execute`, on a thread pool.

:func:`execute` splits the batch into chunks and runs them on a thread pool (the kernel
releases the GIL); the calling thread polls for progress and Ctrl-C (a flag the kernel reads
before each trajectory and every 4096 steps), so a long run stays interruptible. A single
short trajectory (:data:`INLINE_STEPS`) runs in the calling thread. The kernels themselves
are built and loaded by :mod:`ffntsm_cli.engine.kernels`.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.engine import realistic as realistic_module
from ffntsm_cli.engine.loop import NOUT, STATUS
from ffntsm_cli.engine.steps import OK
from ffntsm_cli.engine.workers import run_chunks, threads
from ffntsm_cli.model import actuator

__all__ = ["INLINE_STEPS", "execute"]

#: A single trajectory of at most this many steps runs in the calling thread.
INLINE_STEPS = 400_000


def execute(module, P, Q, index, Z, x0, ref, ref_half, dt, n, scheme, every, record, rec, threshold,
            selection, *, n_threads=None, progress=None, i_range=None, model_rows=None,
            expression_rows=None, control=None, sensor=None, discrete_state=None):
    """Run a kernel over the batch ``x0`` on a thread pool; returns ``out`` (:data:`OUT_FIELDS`).

    Parameters
    ----------
    module : module
        From :func:`load`.
    P, Q, index : ndarray, shape (G, len(p)), (G, len(q)), (N,)
        The parameter block: rows of the law's and the plant's parameters, and each
        trajectory's row (:class:`~ffntsm_cli.engine.parameters.ParameterBlock`).
    Z : ndarray, shape (N, len(z))
        The controller state.
    x0 : ndarray, shape (N, 2)
        Initial states.
    ref, ref_half : tuple of 3 ndarray
        ``(x1d, x1d', x1d'')`` at ``k dt`` (``n + 1`` values) and at ``(k + 1/2) dt`` (used by
        the continuous scheme only).
    dt, n, scheme, every : float, int, int, int
        Step, steps, :mod:`ffntsm_cli.engine.steps` scheme, recording decimation.
    record : bool
        Fill ``rec`` (shape ``(N, 6 + len(z), n_rec)``: each trajectory's samples together, so that
        threads never write to the same cache line), or keep the running summary.
    rec : ndarray
        The record (a dummy ``(1, 6, 1)`` array in summary mode).
    threshold : float
        Band of the convergence times (summary mode).
    selection : (int, int, int)
        ``(j_lo, j_hi, stride)``: the recorded samples that count for TV and effort.
    n_threads : int, optional
        Worker threads (default :func:`threads`).
    progress : callable, optional
        ``progress(fraction)``, called from the calling thread.
    model_rows : ndarray, shape (G, nm), optional
        The nominal model's rows of the block (its ``model``), for a kernel loaded with a
        ``model``; default none (``(G, 0)``).
    expression_rows : ndarray, shape (G, ne), optional
        The named constants of the disturbance per row of the block (its ``expression``), for
        a kernel loaded with ``ne`` constants; default none (``(G, 0)``).
    control : (int, int, ndarray), optional
        ``(period, delay, act)`` of :mod:`ffntsm_cli.engine.realistic` (default: ideal).
    sensor : (ndarray, int or ndarray, ndarray), optional
        ``(sen, seed, tid)``: the sensor vector, the noise seed (one for all, or one per
        trajectory) and each trajectory's index in the run
        (:func:`ffntsm_cli.engine.realistic.measure`; default: no sensor, ``0..N-1``).
    discrete_state : ndarray, shape (N, nd), optional
        The controller's initial discrete state, for a kernel loaded with ``nd`` discrete
        states (:func:`ffntsm_cli.engine.parameters.discrete_state`); default none
        (``(N, 0)``).

    Returns
    -------
    ndarray, shape (N, len(OUT_FIELDS))
    """
    def arr(v, dtype):  # read-only inputs: one signature whatever the caller's flags
        v = np.ascontiguousarray(v, dtype=dtype).view()
        v.setflags(write=False)
        return v

    x0 = arr(x0, dtype=np.float64)
    total = x0.shape[0]
    lo, hi = (0, total) if i_range is None else i_range
    out = np.full((max(total, 1), NOUT), np.nan)
    out[:, STATUS] = OK
    r, dr, ddr = (arr(v, dtype=np.float64) for v in ref)
    rh, drh, ddrh = (arr(v, dtype=np.float64) for v in ref_half)
    j_lo, j_hi, stride = (int(v) for v in selection)
    abort = np.zeros(1, np.int64)
    workers = max(1, min(n_threads or threads(), hi - lo))
    n_chunks = 1 if hi - lo <= 1 else min(hi - lo, 4 * workers)
    edges = np.linspace(lo, hi, n_chunks + 1).round().astype(int)
    done = np.zeros(n_chunks, np.int64)
    M = np.zeros((np.shape(P)[0], 0)) if model_rows is None else model_rows
    E = np.zeros((np.shape(P)[0], 0)) if expression_rows is None else expression_rows
    ZD = np.zeros((max(total, 1), 0)) if discrete_state is None else discrete_state
    args = (arr(P, np.float64), arr(Q, np.float64), arr(M, np.float64), arr(E, np.float64),
            arr(index, np.int64), arr(Z, np.float64), x0, arr(ZD, np.float64))
    tail = (r, dr, ddr, rh, drh, ddrh, float(dt), int(n), int(scheme), int(every), bool(record),
            rec, float(threshold), j_lo, j_hi, stride, out)
    period, delay, act = (1, 0, actuator.actuator_vector()) if control is None else control
    sen, seed, tid = ((realistic_module.SENSOR_OFF, 0, np.arange(max(total, 1)))
                      if sensor is None else sensor)
    seeds = np.broadcast_to(np.asarray(seed, dtype=np.int64), (max(total, 1),))
    sense = (arr(sen, np.float64), arr(seeds, np.int64), arr(tid, np.int64))

    def chunk(c):
        module.drive(*args, int(edges[c]), int(edges[c + 1]), *tail, abort, done[c:c + 1],
                     arr(act, np.float64), int(period), int(delay), *sense)

    steps_total = max(1, (hi - lo) * (n + 1))
    inline = hi - lo == 0 or (n_chunks == 1 and steps_total <= INLINE_STEPS)
    run_chunks(chunk, n_chunks, workers, inline, progress, done, steps_total, abort)
    return out[:total] if total else out
