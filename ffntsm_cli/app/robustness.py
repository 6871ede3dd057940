"""A Monte Carlo study: every controller on every sample of an experiment's ``uncertainty:``.

The study is part of ``ffntsm run CONFIG`` when the config has ``uncertainty:``
(:mod:`ffntsm_cli.config.uncertainty`); the nominal run and its metrics.csv are as without it.
The steps:

1. :func:`plan_study` draws the samples (:func:`~ffntsm_cli.config.uncertainty.draw_samples`:
   each path from its own generator keyed by ``(seed, path)``, so the draws never depend on
   chunking, workers or executor), applies each sample to the file's plant and initial state
   and checks it (a sample outside the plant's parameters or valid region is an ``invalid``
   row, not run), then cuts the samples into tasks: one per controller and chunk of samples
   (:func:`~ffntsm_cli.app.batches.chunk_size_for`);
2. :func:`run_task` runs one task as one ``simulate()`` batch without a record: each sample is
   a trajectory with its own row of the true plant's parameters
   (:class:`~ffntsm_cli.engine.parameters.ParameterBlock`) and its own initial state, while the
   controller sees the nominal model: the ``model:`` section, else the plant as written in the
   file (varying ``plant.*`` varies the truth only, as in a sweep,
   :func:`~ffntsm_cli.app.sweep_points.hold_model`). A plant without pure terms (no per-row
   parameters) runs its samples one by one;
3. :func:`run_study` runs the tasks on an executor (:mod:`ffntsm_cli.app.executors`: the
   process pool or Dask, like sweeps) with a progress callback, and
   :func:`write_study` writes ``robustness.csv`` (one row per sample and controller: ``sample``,
   the drawn values, the columns of metrics.csv) and ``robustness_summary.csv``
   (:mod:`ffntsm_cli.app.robustness_summary`) into the run's staged directory, with the
   figures of ``uncertainty.figures`` (:mod:`ffntsm_cli.app.robustness_figures`; for the
   envelope of ``e1``, each task also returns ``e1`` of its samples on a coarse time grid,
   :mod:`ffntsm_cli.app.robustness_envelope`).

Rows are ordered by sample, then controller, floats written as ``repr``: the files do not
depend on the executor, the number of workers or the chunk size.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ffntsm_cli.app import robustness_envelope as env
from ffntsm_cli.app.batches import _Memo, batch_rows, chunk_size_for, signals_of
from ffntsm_cli.app.cases import nominal_model
from ffntsm_cli.app.metric_rows import metric_columns, metric_row
from ffntsm_cli.app.robustness_summary import summarise, summary_columns
from ffntsm_cli.config import validate_data
from ffntsm_cli.config.loader import Source
from ffntsm_cli.config.uncertainty import draw_samples
from ffntsm_cli.config.uncertainty_paths import (
    SENSOR_SEED,
    study_paths,
    varies_constants,
    varies_plant,
    varies_seed,
)
from ffntsm_cli.engine.parameters import ParameterBlock, pure
from ffntsm_cli.model import registry
from ffntsm_cli.model.metrics import METRIC_COLUMNS
from ffntsm_cli.report.tables import write_csv


@dataclass
class Study:
    """A Monte Carlo study, planned (:func:`plan_study`) and, after :func:`run_study`, run.

    Attributes
    ----------
    paths : list of str
        The drawn fields, in the order of ``vary``.
    values : dict of str to ndarray
        Their draws (``values[path][k]``: sample ``k``).
    redraws : dict of str to int
        Draws outside the valid range, drawn again, per path.
    tasks : list of dict
        ``{"doc", "controller", "samples", "plants", "x0"}`` for :func:`run_task`.
    invalid : dict of int to str
        Samples that do not run, and why.
    rows, summary : list of dict
        The rows of robustness.csv and robustness_summary.csv (after :func:`run_study`).
    grid, envelope : ndarray and dict, or None
        With the envelope figure (:mod:`ffntsm_cli.app.robustness_envelope`): its times, and
        after :func:`run_study` its quantiles per controller label.
    info : dict
        What the manifest records.
    """

    paths: list[str]
    values: dict[str, np.ndarray]
    redraws: dict[str, int]
    tasks: list[dict]
    invalid: dict[int, str]
    samples: int
    labels: list[str]
    effort: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    summary: list[dict[str, Any]] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    grid: np.ndarray | None = None
    envelope: dict[str, dict] | None = None
    metric_columns: list[str] = field(default_factory=lambda: list(METRIC_COLUMNS))

    @property
    def columns(self) -> list[str]:
        """The columns of robustness.csv (those of metrics.csv after the drawn values)."""
        return ["sample", *self.paths, *self.metric_columns]


def _sample_plant(experiment, plant_fields: dict) -> tuple[dict | None, str | None]:
    """The plant document of a sample (None when no plant field is drawn), or why it is
    invalid."""
    if not plant_fields:
        return None, None
    cfg = {**experiment.plant.model_dump(mode="json"), **plant_fields}
    try:
        registry.create(registry.PLANTS, type(experiment.plant).model_validate(cfg))
    except (ValidationError, ValueError) as exc:
        errs = exc.errors(include_url=False) if isinstance(exc, ValidationError) else []
        why = "; ".join(e["msg"].removeprefix("Value error, ") for e in errs) or str(exc)
        return None, f"invalid sample: plant {why}"
    return cfg, None


def plan_study(experiment, data: dict, chunk_size: int | None = None) -> Study:
    """Draw the samples of ``experiment.uncertainty`` and cut them into tasks.

    Parameters
    ----------
    experiment : Experiment
        A validated config with ``uncertainty:``.
    data : dict
        Its document (after ``--set``).
    chunk_size : int, optional
        Samples per task (default: :func:`~ffntsm_cli.app.batches.chunk_size_for`).

    Returns
    -------
    Study
    """
    spec = experiment.uncertainty
    paths = study_paths(experiment)
    draws = draw_samples(spec, {k: r for k, (r, _) in paths.items()},
                         {k: x for k, (_, x) in paths.items()})
    names = list(draws.values)
    doc = copy.deepcopy(data)
    for key in ("uncertainty", "sweep", "ablation"):
        doc.pop(key, None)
    base = registry.create(registry.PLANTS, experiment.plant)
    x0_file = (experiment.initial_state.x1, experiment.initial_state.x2)
    good, plants, x0, invalid, constants, seeds = [], [], [], {}, [], []
    file_constants = experiment.parameters or {}
    seed_file = None if experiment.sensor is None else experiment.sensor.seed
    for k in range(spec.samples):
        drawn = {p: draws.values[p][k].item() for p in names}
        cfg, why = _sample_plant(experiment, {p.split(".", 1)[1]: v for p, v in drawn.items()
                                              if p.startswith("plant.")})
        state = [drawn.get(f"initial_state.x{i + 1}", x0_file[i]) for i in range(2)]
        if why is None:
            plant = base if cfg is None else registry.create(
                registry.PLANTS, type(experiment.plant).model_validate(cfg))
            msg = plant.validate_initial_state(*state)
            why = f"invalid sample: {msg}" if msg else None
        if why is not None:
            invalid[k] = why
            continue
        good.append(k)
        plants.append(cfg)
        x0.append(state)
        constants.append([drawn.get(f"parameters.{c}", v) for c, v in file_constants.items()])
        seeds.append(int(drawn.get(SENSOR_SEED, seed_file or 0)))
    size = chunk_size_for(experiment, chunk_size)
    hold, vary_c, vary_s = varies_plant(spec), varies_constants(spec), varies_seed(spec)
    sim, stride, grid = experiment.simulation, None, None
    if env.wants_envelope(experiment):
        stride = env.grid_stride(sim.steps)
        grid = env.grid_times(sim.steps, sim.dt, stride)
    tasks = [{"doc": doc, "controller": j, "samples": good[lo:lo + size],
              "plants": plants[lo:lo + size] if hold else None, "x0": x0[lo:lo + size],
              "constants": constants[lo:lo + size] if vary_c else None,
              "seeds": seeds[lo:lo + size] if vary_s else None, "envelope": stride}
             for j in range(len(experiment.controllers))
             for lo in range(0, len(good), size)]
    return Study(names, draws.values, draws.redraws, tasks, invalid, spec.samples,
                 [c.label for c in experiment.controllers], experiment.metrics.effort,
                 grid=grid, metric_columns=metric_columns(experiment.metrics))


def run_task(task: dict) -> list[dict]:
    """Run one task of :func:`plan_study`: one controller on a chunk of samples.

    Module-level and given plain data, so that a process pool or a Dask worker can run it.

    Returns
    -------
    list of dict
        One metrics row (the columns of metrics.csv) per sample of the task.
    """
    experiment = validate_data(task["doc"], Source("robustness task", {}, {}))
    plant = registry.create(registry.PLANTS, experiment.plant)
    controller = registry.create(registry.CONTROLLERS,
                                 experiment.controllers[task["controller"]])
    reference, disturbance = signals_of(experiment)
    x0, samples = task["x0"], task["samples"]
    seeds, rows_c = task.get("seeds"), task.get("constants")
    constants = dict(block_constants=disturbance.values,
                     rows=None if rows_c is None else np.array(rows_c, dtype=np.float64))
    if task["plants"] is None:  # the plant as written: the nominal run's loop
        model = nominal_model(experiment)
        block = None if rows_c is None else ParameterBlock.of(
            controller, plant, len(x0), model=model, constants=constants["block_constants"],
            constant_rows=constants["rows"])
        return batch_rows(experiment, plant, reference, disturbance, controller, x0, model,
                          parameters=block, trajectories=samples, sensor_seeds=seeds)
    # the truth varies, the controllers keep the nominal model (model:, else the file's plant)
    model = registry.create(registry.PLANTS, experiment.model or experiment.plant)
    truths = [registry.create(registry.PLANTS, type(experiment.plant).model_validate(cfg))
              for cfg in task["plants"]]
    if pure(plant) is not None:
        rows = np.array([pure(p).params for p in truths], dtype=np.float64)
        block = ParameterBlock.of(controller, plant, len(x0), plant_rows=rows, model=model,
                                  constants=constants["block_constants"],
                                  constant_rows=constants["rows"])
        return batch_rows(experiment, plant, reference, disturbance, controller, x0, model,
                          parameters=block, trajectories=samples, sensor_seeds=seeds)
    out = []
    for i, (p, s, k) in enumerate(zip(truths, x0, samples, strict=True)):
        block = None if rows_c is None else ParameterBlock.of(
            controller, p, 1, model=model, constants=constants["block_constants"],
            constant_rows=constants["rows"][i:i + 1])
        out += batch_rows(experiment, p, reference, disturbance, controller, [s], model,
                          parameters=block, trajectories=[k],
                          sensor_seeds=None if seeds is None else [seeds[i]])
    return out


def run_task_with_envelope(task: dict) -> tuple[list[dict], np.ndarray]:
    """:func:`run_task`'s rows (the same call), and ``e1`` of its samples on the envelope's
    grid (:func:`ffntsm_cli.app.robustness_envelope.coarse_e1`)."""
    rows = run_task(task)
    return rows, env.coarse_e1(task, rows)


def run_study(study: Study, experiment, executor="process", workers: int | None = None,
              scheduler: str | None = None, progress=None) -> Study:
    """Run every task of ``study`` and fill its rows, summary and info.

    Parameters
    ----------
    study : Study
        From :func:`plan_study`.
    experiment : Experiment
        The validated config.
    executor : {"process", "local", "dask"} or Executor
        Where the tasks run (:func:`ffntsm_cli.app.executors.make_executor`), or an open
        executor (left open).
    workers : int, optional
        Worker processes (default: every core).
    scheduler : str, optional
        Dask scheduler address.
    progress : callable, optional
        ``progress(samples_done, samples)``.

    Returns
    -------
    Study
        The same object.
    """
    from ffntsm_cli.app.executors import Executor, make_executor

    start = time.perf_counter()
    n_ctrl, n = len(study.labels), study.samples
    results: dict[tuple[int, int], dict] = {}
    memos = [_Memo(registry.create(registry.CONTROLLERS, c)) for c in experiment.controllers]
    for k, why in study.invalid.items():
        for j, memo in enumerate(memos):
            results[(k, j)] = {**dict.fromkeys(study.metric_columns, np.nan),
                               **metric_row(memo, error=why), "status": "invalid"}
    remaining = {k: n_ctrl for t in study.tasks for k in t["samples"]}
    done = n - len(remaining)
    own = not isinstance(executor, Executor)
    ex = make_executor(executor, workers, scheduler) if own else executor
    with_env = study.grid is not None
    e1 = [np.full((n, study.grid.size), np.nan) for _ in range(n_ctrl)] if with_env else None
    try:
        if progress is not None:
            progress(done, n)
        for t, out in ex.map_unordered(run_task_with_envelope if with_env else run_task,
                                       study.tasks):
            task = study.tasks[t]
            rows = out
            if with_env:  # the rows, and e1 of the task's samples on the envelope's grid
                rows, e1[task["controller"]][task["samples"]] = out
            for k, row in zip(task["samples"], rows, strict=True):
                results[(k, task["controller"])] = row
                remaining[k] -= 1
                done += remaining[k] == 0
            if progress is not None:
                progress(done, n)
    except BaseException:  # an error, Ctrl-C or SIGTERM: stop the workers now
        if own:
            ex.abort()
        raise
    if own:
        ex.close()
    study.rows = [{"sample": k, **{p: study.values[p][k].item() for p in study.paths},
                   **results[(k, j)]} for k in range(n) for j in range(n_ctrl)]
    study.summary = summarise(study.rows, study.labels, study.effort)
    if with_env:
        study.envelope = {lab: env.quantiles(x) for lab, x in zip(study.labels, e1, strict=True)}
    spec = experiment.uncertainty  # None for the repeated runs of an ablation's condition
    study.info = {"samples": n, "seed": spec and spec.seed, "vary": dict(spec.vary) if spec
                  else {},
                  "redraws": dict(study.redraws), "invalid": len(study.invalid),
                  "tasks": len(study.tasks), **ex.describe(),
                  **({"envelope_times": int(study.grid.size)} if with_env else {}),
                  "wall_time_s": round(time.perf_counter() - start, 3)}
    return study


def write_study(tmp: Path, study: Study, experiment=None) -> None:
    """Write robustness.csv and robustness_summary.csv into the staged run directory, and
    with ``experiment`` the figures of ``uncertainty.figures``
    (:func:`ffntsm_cli.app.robustness_figures.write_study_figures`)."""
    write_csv(tmp / "robustness.csv", study.columns, study.rows)
    write_csv(tmp / "robustness_summary.csv", summary_columns(study.effort), study.summary)
    if experiment is not None:
        from ffntsm_cli.app.robustness_figures import write_study_figures

        write_study_figures(tmp, experiment, study)
