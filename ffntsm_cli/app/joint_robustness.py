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
   which a trajectory fails is run again one trajectory at a time, so that a failed row has
   its own error and the others their metrics;
3. the rows are those of ``metrics.csv`` (:func:`~ffntsm_cli.app.joint_runner.joint_row`),
   ``robustness.csv`` and ``robustness_summary.csv`` and the figures are written by the
   one-joint writer (:func:`~ffntsm_cli.app.robustness.write_study`): the summary and the
   figures take the whole plant's columns (the convergence of ``|e|``, TV and effort summed
   over the inputs, the largest ``|u_i|``), the envelope figure ``|e|(t)`` (the norm of
   ``metrics.norm``).

Runs in the calling process (no executor), sample-ordered, so the files do not depend on the
chunk size.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from ffntsm_cli.app import robustness_envelope as env
from ffntsm_cli.app.robustness import Study, _sample_plant
from ffntsm_cli.app.robustness_summary import summarise
from ffntsm_cli.config.joint_uncertainty import joint_study_paths
from ffntsm_cli.config.uncertainty import draw_samples
from ffntsm_cli.model import registry
from ffntsm_cli.model.errors import SimulationError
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


def plan_joint_study(experiment, samples: int | None = None) -> tuple[Study, list, np.ndarray]:
    """Draw the samples (module docstring, step 1); without ``uncertainty:``, ``samples``
    runs of the file's plant and initial state (an ablation's condition with sensor noise:
    each sample another realisation of the noise).

    Returns
    -------
    (study, plants, x0) : tuple
        The :class:`~ffntsm_cli.app.robustness.Study` (its ``tasks`` the valid samples'
        indices), the valid samples' true plants and their initial states ``(M, 2n)``.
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
    good, plants, x0, invalid = [], [], [], {}
    for k in range(samples):
        drawn = {p: values[p][k].item() for p in names}
        plant, why = _plant_of(experiment, {p.split(".", 1)[1]: v for p, v in drawn.items()
                                            if p.startswith("plant.")})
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
        plants.append(plant)
        x0.append(state)
    grid = None
    if env.wants_envelope(experiment):
        grid = env.grid_times(experiment.simulation.steps, experiment.simulation.dt,
                              env.grid_stride(experiment.simulation.steps))
    study = Study(names, values, redraws, [good], invalid, samples,
                  [c["label"] for c in experiment.controllers], experiment.metrics.effort,
                  grid=grid, metric_columns=joint_columns(experiment.joints))
    return study, plants, np.array(x0, dtype=float).reshape(len(good), 2 * n)


class _One:
    """Trajectory ``i`` of a batch's record as :func:`joint_row` reads a run of one."""

    def __init__(self, traj, i: int):
        self.t = traj.t
        self.e1 = np.ascontiguousarray(traj.e1[:, i:i + 1, :])
        self.u = np.ascontiguousarray(traj.u[:, i:i + 1, :])


def _batch(experiment, built, vlaw, plants, x0, samples, options, kwargs):
    """Rows and the coarse ``|e|`` of one chunk (a failing chunk: one trajectory at a time)."""
    from ffntsm_cli.app.joint_runner import joint_row
    from ffntsm_cli.engine.joint_realistic import simulate_joints_realistic

    stride = env.grid_stride(options.steps)
    m = experiment.metrics

    def run(ps, states, tid):
        tr = simulate_joints_realistic(stacked_plant(ps), vlaw, built.references, states,
                                       options, built.disturbance, trajectories=tid, **kwargs)
        K, N, n = tr.e1.shape
        norm = error_norm(tr.e1.reshape(K * N, n), m.norm).reshape(K, N)[::stride]
        rows = [joint_row(experiment, vlaw, built.joints, _One(tr, i)) for i in range(len(ps))]
        return rows, norm.T

    try:
        return run(plants, x0, samples)
    except SimulationError:
        if len(plants) == 1:
            raise
    rows, coarse = [], []
    for i, k in enumerate(samples):
        try:
            r, c = run(plants[i:i + 1], x0[i:i + 1], [k])
        except SimulationError as exc:
            r = [joint_row(experiment, vlaw, built.joints, error=exc)]
            c = np.full((1, options.steps // stride + 1), np.nan)
        rows += r
        coarse.append(c)
    return rows, np.concatenate(coarse)


def run_joint_study(experiment, built, options, kwargs, progress=None, samples=None,
                    envelope: bool = True) -> Study:
    """Plan and run the study (module docstring, steps 1-2).

    Parameters
    ----------
    experiment : JointExperiment
        With ``uncertainty:``.
    built : JointBuilt
        :func:`~ffntsm_cli.app.joint_runner.build_joint` of it.
    options, kwargs
        The nominal run's engine options and keyword arguments
        (:func:`~ffntsm_cli.config.joint_realism.run_arguments`).
    progress : callable, optional
        ``progress(label, fraction)`` per controller.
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
    if kwargs.get("model") is None:  # the controllers keep the plant as written
        kwargs = {**kwargs, "model": registry.create(registry.PLANTS, experiment.plant)}
    study, plants, x0 = plan_joint_study(experiment, samples)
    if not envelope:
        study.grid = None
    good = study.tasks[0]
    n = study.samples
    results, e1 = {}, {}
    for j, vlaw in enumerate(built.laws):
        for k, why in study.invalid.items():
            results[(k, j)] = {**dict.fromkeys(study.metric_columns, np.nan),
                               **joint_row(experiment, vlaw, built.joints, error=why),
                               "status": "invalid"}
        coarse = np.full((n, options.steps // env.grid_stride(options.steps) + 1), np.nan)
        for lo in range(0, len(good), CHUNK):
            idx = good[lo:lo + CHUNK]
            rows, c = _batch(experiment, built, vlaw, plants[lo:lo + CHUNK],
                             x0[lo:lo + CHUNK], idx, options, kwargs)
            for k, row, ck in zip(idx, rows, c, strict=True):
                results[(k, j)] = row
                coarse[k] = ck if row["status"] == "ok" else np.nan
            if progress is not None:
                progress(vlaw.label, min(1.0, (lo + CHUNK) / max(1, len(good))))
        e1[vlaw.label] = coarse
    study.rows = [{"sample": k, **{p: study.values[p][k].item() for p in study.paths},
                   **results[(k, j)]} for k in range(n) for j in range(len(built.laws))]
    study.summary = summarise(study.rows, study.labels, study.effort)
    if study.grid is not None:
        study.envelope = {lab: env.quantiles(x) for lab, x in e1.items()}
    spec = experiment.uncertainty
    study.info = {"samples": n, "seed": spec and spec.seed,
                  "vary": dict(spec.vary) if spec else {},
                  "redraws": dict(study.redraws), "invalid": len(study.invalid),
                  "engine": "numpy (engine/joint_realistic.py)", "chunk": CHUNK,
                  **({"envelope_times": int(study.grid.size)} if study.grid is not None
                     else {}),
                  "wall_time_s": round(time.perf_counter() - start, 3)}
    return study
