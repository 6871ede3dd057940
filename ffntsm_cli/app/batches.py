"""Batches: one controller from many initial states (and parameter rows) in one ``simulate()``
call without a record, as rows of metrics.csv.

The tasks of sweeps (:mod:`ffntsm_cli.app.sweep`) and of Monte Carlo studies
(:mod:`ffntsm_cli.app.robustness`) run through :func:`batch_rows`; :func:`chunk_size_for`
sizes their chunks.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ffntsm_cli.app.metric_rows import metric_row, metric_rows
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model.errors import SimulationError
from ffntsm_cli.model.signals import Disturbance, Reference

#: Most initial states simulated in one batch (bounds the rows a task returns at once).
MAX_CHUNK = 1000
#: Trajectory-steps a batch aims at (:func:`chunk_size_for`): about 0.2 s of one core for the
#: compiled kernel, against a few milliseconds of overhead per task (validating the config,
#: building the plugins, returning the rows).
TASK_STEPS = 2**20
#: Bytes of record a batch with ``metrics.chattering`` holds at once (:func:`_recorded_rows`):
#: the energy share needs each trajectory's input, so such a batch runs with a record, this
#: much at a time.
RECORD_BYTES = 64 * 2**20
#: Float columns per recorded sample that :data:`RECORD_BYTES` budgets for (time, the six
#: signals, the applied input, two measured states and two controller states).
RECORD_COLUMNS = 12


# --------------------------------------------------------------------------------------------
# tasks: batches of initial states for one controller


def chunk_size_for(experiment, chunk_size: int | None = None) -> int:
    """Initial states per batch: ``chunk_size``, else enough for :data:`TASK_STEPS`
    trajectory-steps, at most :data:`MAX_CHUNK`.

    A batch keeps no record, so its memory does not bound it: the size only weighs the
    overhead of a task against having tasks for every worker. It depends on the config only
    (never on the executor or the workers), so that sweep.csv does not either.
    """
    if chunk_size is not None:
        return max(1, int(chunk_size))
    return int(min(MAX_CHUNK, -(-TASK_STEPS // (experiment.simulation.steps + 1))))


class _Memo:
    """A controller as :func:`~ffntsm_cli.app.runner.metric_row` reads it, its bound computed
    once."""

    def __init__(self, controller):
        self.params = controller.params
        self.label = controller.label
        self._bound = controller.bound()

    def bound(self):
        return self._bound


class _Column:
    """Trajectory ``i`` of a batch, as metric_rows reads a Trajectory (contiguous 1-D)."""

    def __init__(self, traj, i: int):
        self.t, self.dt, self._traj, self._i = traj.t, traj.dt, traj, i
        self.u_applied = traj.u_applied

    def column(self, name: str):
        return np.ascontiguousarray(self._traj.column(name, self._i))


def signals_of(experiment):
    """The experiment's compiled reference and disturbance, with its named constants
    (``parameters:``), shared by the tasks of one process."""
    return _signals(experiment.reference, experiment.disturbance,
                    tuple((experiment.parameters or {}).items()))


@lru_cache(maxsize=16)
def _signals(reference: str, disturbance: str, parameters: tuple = ()):
    """Compiled reference and disturbance (``parameters``: the named constants as
    ``(name, value)`` pairs)."""
    return Reference(reference, dict(parameters)), Disturbance(disturbance, dict(parameters))


def batch_rows(experiment, plant, reference, disturbance, controller, x0,
               model=None, parameters=None, trajectories=None,
               sensor_seeds=None) -> list[dict]:
    """Metrics rows of a batch of initial states, from one ``simulate()`` call.

    The fixed-step integrators run without a record: the engine accumulates each
    trajectory's metrics while running (:class:`~ffntsm_cli.engine.simulate.Summary`), and a
    trajectory that fails is reported alone while the others run to the end. The adaptive
    integrator always records: a failing batch is halved until the failing trajectories are
    alone (:func:`_rows_or_split`).

    ``parameters`` (a :class:`~ffntsm_cli.engine.parameters.ParameterBlock`, fixed-step
    integrators only) gives each trajectory its own rows (a Monte Carlo study's plants).
    ``trajectories`` (fixed-step only) are the trajectories' indices in the whole sweep or
    study, which key their sensor noise (:func:`~ffntsm_cli.engine.simulate.simulate`), so
    that the noise a trajectory sees does not depend on the batch it runs in;
    ``sensor_seeds`` (fixed-step only) their noise seeds, when a study draws them.

    Returns
    -------
    list of dict
        One row of :func:`~ffntsm_cli.app.runner.metric_row` per initial state.
    """
    sim, m = experiment.simulation, experiment.metrics
    memo = _Memo(controller)

    def run(states, tids=None, seeds=None, block=parameters, **kw):
        return simulate(plant, controller, reference, disturbance,
                        np.asarray(states, dtype=float), experiment.run_options(**kw), model=model,
                        parameters=block, trajectories=tids, sensor_seeds=seeds)

    if sim.integrator == "adaptive":
        if parameters is not None:
            raise ValueError("per-trajectory parameters run on the fixed-step integrators")
        def recorded(states):
            traj = run(states)
            return [metric_rows(experiment, [memo], {memo.label: _Column(traj, i)}, {})[0]
                    for i in range(len(states))]

        return _rows_or_split(recorded, x0, lambda exc: metric_row(memo, error=exc))
    if m.chatter:  # the energy share needs the input's record
        return _recorded_rows(experiment, memo, run, x0, parameters, trajectories,
                              sensor_seeds)
    summary = run(x0, trajectories, sensor_seeds, record=False, threshold=m.threshold,
                  sample_step=m.sample_step, window=m.window)
    return [metric_row(memo, summary.metrics(i, m.mode), summary.error(i))
            for i in range(len(x0))]


def _recorded_rows(experiment, memo, run, x0, parameters, trajectories,
                   sensor_seeds=None) -> list[dict]:
    """Rows of a batch run with a record, in chunks of at most :data:`RECORD_BYTES` of it:
    every metric from the record, as for metrics.csv, the chattering columns included."""
    sim = experiment.simulation
    per = (sim.steps // sim.record_every + 2) * RECORD_COLUMNS * 8
    size = max(1, RECORD_BYTES // per)
    n = len(x0)
    tids = np.arange(n) if trajectories is None else np.asarray(trajectories, dtype=np.int64)

    def recorded(idx):
        block = None if parameters is None else parameters.take(idx)
        seeds = None if sensor_seeds is None else np.asarray(sensor_seeds)[idx]
        traj = run(np.asarray(x0, dtype=float)[idx], tids[idx], seeds, block=block)
        return [metric_rows(experiment, [memo], {memo.label: _Column(traj, i)}, {})[0]
                for i in range(len(idx))]

    failed = lambda exc: metric_rows(experiment, [memo], {}, {memo.label: exc})[0]  # noqa: E731
    rows = []
    for lo in range(0, n, size):
        rows += _rows_or_split(recorded, np.arange(lo, min(n, lo + size)), failed)
    return rows


def _rows_or_split(run, x0, failed) -> list[dict]:
    """Rows of a batch; a failing batch is halved until the failing trajectories are alone."""
    try:
        return run(x0)
    except SimulationError as exc:
        if len(x0) == 1:
            return [failed(exc)]
        mid = len(x0) // 2
        return _rows_or_split(run, x0[:mid], failed) + _rows_or_split(run, x0[mid:], failed)
