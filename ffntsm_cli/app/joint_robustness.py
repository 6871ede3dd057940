"""The Monte Carlo study of an n-joint experiment's ``uncertainty:`` (issue 13, "the robustness
study"; docs/multi_joint.md, section "uncertainty").

The one-joint study (:mod:`ffntsm_cli.app.robustness`) on n joints, with its outputs:

1. :func:`plan_joint_study` draws the samples (:func:`~ffntsm_cli.config.uncertainty.
   draw_samples`, each path from its own generator keyed by ``(seed, path)``; the paths of
   :mod:`ffntsm_cli.config.joint_uncertainty`), applies each to the file's plant and initial
   state and checks it (a plant outside its parameters' ranges or a state outside the valid
   region is an ``invalid`` row, not run);
2. :func:`run_joint_study` runs every controller on the valid samples in chunks of
   :data:`CHUNK` trajectories, one batch each on the numpy n-joint loop
   (:func:`~ffntsm_cli.engine.joint_realistic.simulate_joints_realistic`, with the file's
   ``model``, ``control``, ``actuator``, ``sensor``): each trajectory integrates its own true
   plant (the parameter vectors of the chunk's plants side by side,
   :func:`stacked_plant`), while the controllers keep the nominal model (``model:``, else the
   plant as written). The sensor noise of sample ``k`` is that of trajectory ``k``. A chunk in
   which a trajectory fails runs on without it (its row failed, with its own error, the one
   a run of it alone raises; the others their metrics);
3. the rows are those of ``metrics.csv`` (:func:`~ffntsm_cli.app.joint_runner.joint_row`),
   ``robustness.csv`` and ``robustness_summary.csv`` and the figures are written by the
   one-joint writer (:func:`~ffntsm_cli.app.robustness.write_study`): the summary and the
   figures take the whole plant's columns (the convergence of ``|e|``, TV and effort summed
   over the inputs, the largest ``|u_i|``), the envelope figure ``|e|(t)`` (the norm of
   ``metrics.norm``).

The tasks (one controller, one chunk) run on the run's executor (a process pool by default,
``--executor``/``--workers`` as for one joint, or Dask), each validating the document again in
its worker; the rows are put back in sample order, so the files do not depend on the executor
or on the order the tasks finish in.
"""

from __future__ import annotations

import copy
import dataclasses
import time

import numpy as np

from ffntsm_cli.app import robustness_envelope as env
from ffntsm_cli.app.robustness import Study, _sample_plant
from ffntsm_cli.app.robustness_summary import summarise
from ffntsm_cli.config import validate_data
from ffntsm_cli.config.joint_uncertainty import joint_study_paths
from ffntsm_cli.config.loader import Source
from ffntsm_cli.config.uncertainty import draw_samples
from ffntsm_cli.config.uncertainty_paths import SENSOR_SEED
from ffntsm_cli.model import registry
from ffntsm_cli.model.joint_metrics import error_norm

#: Trajectories per batch (bounded memory: the record of a chunk is about
#: ``CHUNK x steps x n x 9`` floats).
CHUNK = 32


def stacked_plant(plants):
    """One plant object whose ``F, B`` and valid region are, for trajectory ``i`` of a batch,
    those of ``plants[i]`` (all of one type): their parameter vectors side by side, shape
    ``(P, N)``, which the plugin's ufunc-style ``joint_terms`` broadcast over the batch."""
    out = copy.copy(plants[0])
    out._kernel_params = np.stack([p.parameter_vector() for p in plants], axis=1)
    return out


def _plant_of(experiment, fields: dict):
    """The true plant of a sample, or the reason it is invalid
    (:func:`ffntsm_cli.app.robustness._sample_plant`)."""
    cfg, why = _sample_plant(experiment, fields)
    if why is not None:
        return None, why
    chosen = experiment.plant if cfg is None else type(experiment.plant).model_validate(cfg)
    return registry.create(registry.PLANTS, chosen), None


def plan_joint_study(experiment, doc: dict, samples: int | None = None,
                     envelope: bool = True) -> Study:
    """Draw the samples and cut them into tasks (module docstring, step 1); without
    ``uncertainty:``, ``samples`` runs of the file's plant and initial state (an ablation's
    condition with sensor noise: each sample another realisation of the noise).

    Parameters
    ----------
    experiment : JointExperiment
        The validated config.
    doc : dict
        Its document (after ``--set``): what each task validates again in its worker.
    samples : int, optional
        Without ``uncertainty:``: the number of runs.
    envelope : bool
        Whether the tasks return ``|e|`` on the envelope's grid.

    Returns
    -------
    Study
        Its ``tasks``: ``{"doc", "controller", "samples", "plants", "x0", "seeds",
        "envelope"}`` for :func:`run_joint_task`, one per controller and chunk of
        :data:`CHUNK` valid samples (``plants``: each sample's drawn plant fields; ``seeds``:
        each sample's drawn noise seed, or None when the study does not draw it).
    """
    from ffntsm_cli.app.joint_runner import joint_columns

    spec = experiment.uncertainty
    paths = joint_study_paths(experiment)
    values, redraws = {}, {}
    if spec is not None:
        draws = draw_samples(spec, {k: r for k, (r, _) in paths.items()},
                             {k: x for k, (_, x) in paths.items()})
        values, redraws, samples = draws.values, draws.redraws, spec.samples
    names = list(values)
    n = len(experiment.joints)
    x0_file = [*experiment.initial_state.x1, *experiment.initial_state.x2]
    good, fields, x0, invalid, seeds = [], [], [], {}, []
    for k in range(samples):
        drawn = {p: values[p][k].item() for p in names}
        mine = {p.split(".", 1)[1]: v for p, v in drawn.items() if p.startswith("plant.")}
        plant, why = _plant_of(experiment, mine)
        state = list(x0_file)
        for p, v in drawn.items():
            if p.startswith("initial_state."):
                _, key, i = p.split(".")
                state[int(i) + (n if key == "x2" else 0)] = v
        if why is None:
            msg = plant.validate_initial_state(state[:n], state[n:])
            why = f"invalid sample: {msg}" if msg else None
        if why is not None:
            invalid[k] = why
            continue
        good.append(k)
        fields.append(mine)
        x0.append(state)
        seeds.append(int(drawn[SENSOR_SEED]) if SENSOR_SEED in drawn else None)
    grid = None
    if envelope and env.wants_envelope(experiment):
        sim = experiment.simulation  # the envelope's grid: recorded samples
        recorded = sim.steps // sim.record_every
        grid = env.grid_times(recorded, sim.dt * sim.record_every, env.grid_stride(recorded))
    doc = {k: v for k, v in doc.items() if k not in ("uncertainty", "sweep", "ablation")}
    tasks = [{"doc": doc, "controller": j, "samples": good[lo:lo + CHUNK],
              "plants": fields[lo:lo + CHUNK], "x0": x0[lo:lo + CHUNK],
              "seeds": seeds[lo:lo + CHUNK] if SENSOR_SEED in values else None,
              "envelope": grid is not None}
             for j in range(len(experiment.controllers)) for lo in range(0, len(good), CHUNK)]
    return Study(names, values, redraws, tasks, invalid, samples,
                 [c["label"] for c in experiment.controllers], experiment.metrics.effort,
                 grid=grid, metric_columns=joint_columns(experiment.joints))


def _batch(experiment, built, vlaw, plants, x0, samples, options, kwargs):
    """Rows and the coarse ``|e|`` of one chunk, one batch: a trajectory that fails is a
    failed row with its own error (the one a run of it alone raises), the others run on."""
    from ffntsm_cli.app.joint_runner import batch_rows_of
    from ffntsm_cli.engine.joint_realistic import simulate_joints_realistic

    stride = env.grid_stride(options.steps // options.record_every)
    m = experiment.metrics
    faults: dict = {}
    tr = simulate_joints_realistic(stacked_plant(plants), vlaw, built.references, x0, options,
                                   built.disturbance, trajectories=samples, faults=faults,
                                   **kwargs)
    K, N, n = tr.e1.shape
    with np.errstate(all="ignore"):
        norm = error_norm(tr.e1.reshape(K * N, n), m.norm).reshape(K, N)[::stride].T.copy()
    norm[list(faults)] = np.nan
    return batch_rows_of(experiment, vlaw, built.joints, tr, faults), norm


def run_joint_task(task: dict) -> tuple[list[dict], np.ndarray]:
    """Run one task of :func:`plan_joint_study`: one controller on a chunk of samples.

    Module-level and given plain data (the document, the samples' plant fields and initial
    states), so that a process pool or a Dask worker can run it.

    Returns
    -------
    (rows, coarse) : tuple
        One metrics row per sample (the columns of the n-joint metrics.csv) and ``|e|`` of
        each on the envelope's grid (NaN rows for a failed sample; an empty array without the
        envelope).
    """
    from ffntsm_cli.app.joint_runner import build_joint, run_setup

    experiment = validate_data(task["doc"], Source("robustness task", {}, {}))
    built = build_joint(experiment)
    _, options, kwargs = run_setup(experiment)
    if kwargs.get("model") is None:  # the controllers keep the plant as written
        kwargs = {**kwargs, "model": registry.create(registry.PLANTS, experiment.plant)}
    if task.get("seeds") is not None:  # each sample's drawn noise seed
        kwargs["sensor"] = dataclasses.replace(kwargs["sensor"],
                                               seed=np.array(task["seeds"], dtype=np.int64))
    plants = [_plant_of(experiment, f)[0] for f in task["plants"]]
    x0 = np.array(task["x0"], dtype=float).reshape(len(plants), -1)
    rows, coarse = _batch(experiment, built, built.laws[task["controller"]], plants, x0,
                          task["samples"], options, kwargs)
    return rows, coarse if task["envelope"] else np.empty((len(rows), 0))


def run_joint_study(experiment, built, doc: dict, executor, progress=None, samples=None,
                    envelope: bool = True) -> Study:
    """Plan and run the study (module docstring, steps 1-2).

    Parameters
    ----------
    experiment : JointExperiment
        With ``uncertainty:``.
    built : JointBuilt
        :func:`~ffntsm_cli.app.joint_runner.build_joint` of it (the rows of invalid samples).
    doc : dict
        Its document (after ``--set``).
    executor : Executor
        Where the tasks run (:mod:`ffntsm_cli.app.executors`; an open one, left open).
    progress : callable, optional
        ``progress(samples_done, samples)``.
    samples : int, optional
        Without ``uncertainty:``: the runs of the file's plant (:func:`plan_joint_study`).
    envelope : bool
        Whether to keep the envelope (an ablation's tables need none).

    Returns
    -------
    Study
        With ``rows``, ``summary``, ``envelope`` (with the envelope figure) and ``info``.
    """
    from ffntsm_cli.app.joint_runner import joint_row

    start = time.perf_counter()
    study = plan_joint_study(experiment, doc, samples, envelope)
    n, laws = study.samples, built.laws
    results = {}
    for j, vlaw in enumerate(laws):
        for k, why in study.invalid.items():
            results[(k, j)] = {**dict.fromkeys(study.metric_columns, np.nan),
                               **joint_row(experiment, vlaw, built.joints, error=why),
                               "status": "invalid"}
    width = 0 if study.grid is None else study.grid.size
    e1 = [np.full((n, width), np.nan) for _ in laws]
    remaining = {k: len(laws) for t in study.tasks for k in t["samples"]}
    done = n - len(remaining)
    if progress is not None:
        progress(done, n)
    for t, (rows, coarse) in executor.map_unordered(run_joint_task, study.tasks):
        task = study.tasks[t]
        for k, row, ck in zip(task["samples"], rows, coarse, strict=True):
            results[(k, task["controller"])] = row
            e1[task["controller"]][k] = ck if row["status"] == "ok" else np.nan
            remaining[k] -= 1
            done += remaining[k] == 0
        if progress is not None:
            progress(done, n)
    study.rows = [{"sample": k, **{p: study.values[p][k].item() for p in study.paths},
                   **results[(k, j)]} for k in range(n) for j in range(len(laws))]
    study.summary = summarise(study.rows, study.labels, study.effort)
    if study.grid is not None:
        study.envelope = {lab: env.quantiles(x) for lab, x in zip(study.labels, e1,
                                                                   strict=True)}
    spec = experiment.uncertainty
    study.info = {"samples": n, "seed": spec and spec.seed,
                  "vary": dict(spec.vary) if spec else {},
                  "redraws": dict(study.redraws), "invalid": len(study.invalid),
                  "engine": "numpy (engine/joint_realistic.py)", "chunk": CHUNK,
                  "tasks": len(study.tasks), **executor.describe(),
                  **({"envelope_times": int(study.grid.size)} if study.grid is not None
                     else {}),
                  "wall_time_s": round(time.perf_counter() - start, 3)}
    return study
