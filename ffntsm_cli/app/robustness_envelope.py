"""The envelope of ``e1(t)`` over a Monte Carlo study's samples, in bounded memory.

The study's tasks run without a record (:func:`ffntsm_cli.app.robustness.run_task`: the
engine accumulates the metrics, the memory does not grow with the horizon). For the envelope,
a task also returns ``e1`` of each of its samples on a coarse fixed grid of times,

    t_j = j s dt,   j = 0, 1, ..., floor(n / s),   s = ceil(n / ENVELOPE_POINTS),

with ``n`` the steps of the horizon: at most :data:`ENVELOPE_POINTS` + 1 times. The values are
**samples at the grid times** (the record's own ``e1`` at steps ``j s``, not a mean or a
min/max per bin): the task runs its trajectories once more with a record kept every ``s``
steps (``record_every = s``; the integration still steps by ``dt``), so the record holds
``chunk x signals x (n/s + 1)`` floats. The summary run that gives ``robustness.csv`` is the
same call as without the envelope, so its numbers do not change. A sample takes part when its
row is ``ok``; the others (failed, invalid) are NaN rows and are counted out.

At the end the study holds ``samples x (n/s + 1)`` floats per controller, and
:func:`quantiles` takes, at every grid time, the 5th, 50th and 95th percentiles across the
samples (:func:`numpy.percentile`, linear interpolation) of ``e1`` and of ``|e1|``. A
sample's grid values do not depend on the chunk it ran in (its trajectory index keys its
sensor noise), so neither does ``robustness_envelope.csv``.

The envelope costs a second run of every task (a record, decimated). It is computed only
when ``uncertainty.figures`` has ``envelope``, for the fixed-step integrators.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ffntsm_cli.app.batches import signals_of
from ffntsm_cli.app.cases import nominal_model
from ffntsm_cli.config import validate_data
from ffntsm_cli.config.loader import Source
from ffntsm_cli.engine.parameters import ParameterBlock, pure
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model import registry
from ffntsm_cli.model.errors import SimulationError

#: Most intervals of the envelope's time grid (the grid has at most one more point).
ENVELOPE_POINTS = 1000
#: The percentiles of the envelope.
PERCENTILES = (5, 50, 95)
#: The columns of robustness_envelope.csv.
COLUMNS = ("label", "t", "n", "e1_p5", "e1_p50", "e1_p95", "abs_e1_p5", "abs_e1_p50",
           "abs_e1_p95")


def grid_stride(steps: int, points: int = ENVELOPE_POINTS) -> int:
    """The steps between two times of the envelope's grid: ``ceil(steps / points)``."""
    return max(1, math.ceil(steps / points))


def grid_times(steps: int, dt: float, stride: int) -> np.ndarray:
    """The envelope's times ``j stride dt``, ``j = 0 .. steps // stride`` (the record's)."""
    return np.arange(0, steps + 1, stride) * dt


def wants_envelope(experiment) -> bool:
    """Whether the study computes the envelope: ``uncertainty.figures`` has ``envelope`` and
    the integrator is a fixed-step one."""
    spec = experiment.uncertainty
    return (spec is not None and "envelope" in spec.figures
            and experiment.simulation.integrator != "adaptive")


def coarse_e1(task: dict, rows: list[dict]) -> np.ndarray:
    """``e1`` of each sample of a task on the envelope's grid (module docstring).

    Parameters
    ----------
    task : dict
        A task of :func:`ffntsm_cli.app.robustness.plan_study` with ``"envelope"``: the grid's
        stride in steps.
    rows : list of dict
        Its rows from :func:`~ffntsm_cli.app.robustness.run_task`: only ``ok`` samples run.

    Returns
    -------
    ndarray, shape (len(task["samples"]), steps // stride + 1)
        NaN rows for the samples that are not ``ok``.
    """
    experiment = validate_data(task["doc"], Source("robustness task", {}, {}))
    stride, steps = task["envelope"], experiment.simulation.steps
    out = np.full((len(rows), steps // stride + 1), np.nan)
    ok = [i for i, r in enumerate(rows) if r["status"] == "ok"]
    if not ok:
        return out
    plant = registry.create(registry.PLANTS, experiment.plant)
    controller = registry.create(registry.CONTROLLERS,
                                 experiment.controllers[task["controller"]])
    reference, disturbance = signals_of(experiment)
    # a record every ``stride`` steps (the metrics' sample_step and window do not apply)
    options = dataclasses.replace(experiment.run_options(), record=True, record_every=stride,
                                  sample_step=None, window=None)
    x0, ids = np.asarray(task["x0"], dtype=float), task["samples"]
    seeds, rows_c = task.get("seeds"), task.get("constants")
    rows_c = None if rows_c is None else np.array(rows_c, dtype=np.float64)
    truths, model = None, nominal_model(experiment)
    if task["plants"] is not None:  # as run_task: the truth varies, the model is nominal
        model = registry.create(registry.PLANTS, experiment.model or experiment.plant)
        truths = [registry.create(registry.PLANTS, type(experiment.plant).model_validate(c))
                  for c in task["plants"]]

    def block_of(idx, truth, plant_rows=None):  # run_task's block for the samples ``idx``
        if plant_rows is None and rows_c is None:
            return None
        return ParameterBlock.of(controller, truth, len(idx), plant_rows=plant_rows,
                                 model=model, constants=disturbance.values,
                                 constant_rows=None if rows_c is None else rows_c[idx])

    def run(idx, truth, block):
        traj = simulate(truth, controller, reference, disturbance, x0[idx], options,
                        model=model, parameters=block, trajectories=[ids[i] for i in idx],
                        sensor_seeds=None if seeds is None else [seeds[i] for i in idx])
        out[idx] = np.asarray(traj.e1).reshape(len(traj.t), -1).T

    def alone(idx):  # one by one, a failure (not expected: the row is ok) a NaN row
        for i in idx:
            truth = plant if truths is None else truths[i]
            try:
                run([i], truth, block_of([i], truth))
            except SimulationError:
                out[i] = np.nan

    if truths is not None and pure(plant) is None:
        alone(ok)
        return out
    params = (None if truths is None
              else np.array([pure(truths[i]).params for i in ok], dtype=np.float64))
    try:
        run(ok, plant, block_of(ok, plant, params))
    except SimulationError:
        alone(ok)
    return out


def quantiles(e1: np.ndarray) -> dict[str, np.ndarray]:
    """The envelope of one controller: percentiles across samples at every grid time.

    Parameters
    ----------
    e1 : ndarray, shape (samples, grid)
        :func:`coarse_e1` of every sample; a row with a NaN (a sample that is not ``ok``)
        is left out.

    Returns
    -------
    dict
        ``n`` (the samples used), ``e1_p5``, ``e1_p50``, ``e1_p95`` and ``abs_e1_p5`` ...
        ``abs_e1_p95``, each of shape ``(grid,)`` (NaN when no sample is used).
    """
    used = e1[np.isfinite(e1).all(axis=1)]
    out = {"n": used.shape[0]}
    for name, x in (("e1", used), ("abs_e1", np.abs(used))):
        q = (np.percentile(x, PERCENTILES, axis=0) if used.shape[0]
             else np.full((len(PERCENTILES), e1.shape[1]), np.nan))
        out.update({f"{name}_p{p}": q[c] for c, p in enumerate(PERCENTILES)})
    return out


def envelope_rows(t: np.ndarray, envelopes: dict[str, dict]) -> list[dict]:
    """The rows of robustness_envelope.csv (:data:`COLUMNS`): per controller (in the order
    of ``envelopes``), one row per grid time."""
    rows = []
    for label, env in envelopes.items():
        for j, tj in enumerate(t):
            rows.append({"label": label, "t": float(tj), "n": env["n"],
                         **{c: float(env[c][j]) for c in COLUMNS[3:]}})
    return rows
