"""Sweeps: one experiment over many values of its fields, as one table of metrics.

A sweep is the base experiment plus a spec (:class:`ffntsm_cli.config.models.SweepConfig`):
``over`` maps dot paths to values, and ``mode`` combines them (``grid``: the product; ``zip``:
equal-length axes side by side; ``random``: ``samples`` draws from
``numpy.random.default_rng(seed)``). The steps:

1. :func:`~ffntsm_cli.config.sweep_grammar.parse_axis` reads one axis with a whitelist parser
   (``ast``: list literals, numbers, ``linspace logspace uniform loguniform``; nothing else);
2. :func:`~ffntsm_cli.config.sweep_grammar.expand` lists the points;
3. :func:`~ffntsm_cli.app.sweep_points.prepare` applies each point to the base document with
   :func:`~ffntsm_cli.config.loader.apply_override` and validates it like ``ffntsm run --set``,
   every point before anything runs. Points that differ only in ``initial_state`` form one
   group: the first is validated in full, the others by their initial state alone;
4. :func:`plan` (here, like the steps below) cuts each group into batches (one per controller
   and chunk of initial states, the chunk sized by the work per trajectory) and drops batches
   that another point already runs;
5. :func:`run_task`, a module-level function an executor can ship to another process, runs one
   batch with a single ``simulate()`` call, without a record (the engine accumulates the
   metrics while running), and returns plain metric rows;
6. :func:`run_sweep` runs the tasks through an executor (:mod:`ffntsm_cli.app.executors`) and
   writes ``sweep.csv``, ``sweep.resolved.yaml``, ``manifest.json`` and
   ``figures/sweep_<metric>.png`` into an atomically renamed run directory.

On a plant of n > 1 joints the points and tasks are the same; :mod:`ffntsm_cli.app.joint_sweep`
fits the paths to per-joint entries, checks the initial states and runs each task on the
compiled n-joint engine, its rows those of the n-joint ``metrics.csv`` (from each trajectory's
record, in chunks).

Rows are sorted by point, then by controller order, and floats are written as ``repr``, so a
sweep's ``sweep.csv`` does not depend on the executor, the number of workers or the order in
which the tasks finish.
"""

from __future__ import annotations

import json
import math
import secrets
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from ffntsm_cli.app.batches import (  # noqa: F401 (MAX_CHUNK, TASK_STEPS: the sweep's too)
    MAX_CHUNK,
    TASK_STEPS,
    batch_rows,
    chunk_size_for,
    signals_of,
)
from ffntsm_cli.app.cases import nominal_model
from ffntsm_cli.app.metric_rows import metric_columns
from ffntsm_cli.app.rundir import check_run_dir, staged_dir
from ffntsm_cli.app.sweep_points import Group, load_sweep, parse_over, prepare
from ffntsm_cli.config import resolved_yaml, validate_data
from ffntsm_cli.config.joint_models import is_joint_document, is_joint_experiment
from ffntsm_cli.config.loader import Source
from ffntsm_cli.config.models import SweepConfig
from ffntsm_cli.config.sweep_grammar import Axis, axes_of, expand
from ffntsm_cli.model import registry
from ffntsm_cli.report.manifest import write_manifest
from ffntsm_cli.report.tables import write_csv


def _run_key(experiment, j: int, x0) -> str:
    """What the rows of controller ``j`` depend on (identical keys give identical rows)."""
    parts = experiment.model_dump(mode="json", by_alias=True, include={
        "plant", "model", "parameters", "reference", "disturbance", "simulation", "control",
        "actuator", "sensor", "metrics"})
    ctrl = experiment.controllers[j]  # on n joints: the resolved entry, a dict
    parts["controller"] = ctrl if isinstance(ctrl, dict) else ctrl.model_dump(
        mode="json", by_alias=True)
    return json.dumps([parts, x0], sort_keys=True)


def controller_labels(experiment) -> list[str]:
    """The controllers' labels, in order (on n joints the entries are resolved dicts)."""
    return [c["label"] if isinstance(c, dict) else c.label for c in experiment.controllers]


def plan(groups: list[Group], chunk_size: int | None = None):
    """The tasks of a sweep, and which points' rows each task gives.

    Returns
    -------
    (tasks, users) : tuple of lists
        ``tasks[t]`` is ``{"doc", "controller", "x0", "trajectories"}`` for :func:`run_task`;
        ``users[t]`` lists
        ``(points, controller_index)`` pairs whose rows are the task's result (several when
        points share a run, e.g. the unchanged controllers of a parameter sweep).
    """
    tasks, users, index = [], [], {}
    for g in groups:
        size = chunk_size_for(g.experiment, chunk_size)
        for j in range(len(g.experiment.controllers)):
            for lo in range(0, len(g.points), size):
                x0 = [list(x) for x in g.x0[lo:lo + size]]
                # the states' indices in the group key their sensor noise: a trajectory
                # sees the same noise whatever the chunk it runs in
                tids = list(range(lo, lo + len(x0)))
                key = _run_key(g.experiment, j, [x0, tids])
                if key not in index:
                    index[key] = len(tasks)
                    tasks.append({"doc": g.doc, "controller": j, "x0": x0,
                                  "trajectories": tids})
                    users.append([])
                users[index[key]].append((g.points[lo:lo + size], j))
    return tasks, users


def run_task(task: dict) -> list[dict]:
    """Run one task of :func:`plan`: controller ``task["controller"]`` of ``task["doc"]`` from
    every initial state of ``task["x0"]``.

    Module-level and given plain data, so that a process pool or a Dask worker can run it.

    Returns
    -------
    list of dict
        One metrics row (the columns of metrics.csv, plain floats and strings) per initial
        state; a failed trajectory has status ``failed`` and the error text.
    """
    if is_joint_document(task["doc"]):  # a plant of n > 1 joints
        from ffntsm_cli.app.joint_sweep import task_rows

        return task_rows(task)
    experiment = validate_data(task["doc"], Source("sweep task", {}, {}))
    plant = registry.create(registry.PLANTS, experiment.plant)
    controller = registry.create(registry.CONTROLLERS,
                                 experiment.controllers[task["controller"]])
    reference, disturbance = signals_of(experiment)
    return batch_rows(experiment, plant, reference, disturbance, controller, task["x0"],
                      nominal_model(experiment), trajectories=task["trajectories"])


# --------------------------------------------------------------------------------------------
# the sweep


@dataclass
class SweepResult:
    """What a sweep produced.

    Attributes
    ----------
    experiment : Experiment
        The base config.
    spec : SweepConfig
        The effective spec (with the seed actually used).
    run_dir : Path
        Where the files are.
    columns : list of str
        The columns of sweep.csv.
    rows : list of dict
        Its rows, by point then controller.
    points : int
        Number of points.
    info : dict
        Executor, workers, tasks, timings (as in the manifest).
    """

    experiment: BaseModel
    spec: SweepConfig
    run_dir: Path
    columns: list[str]
    rows: list[dict[str, Any]]
    points: int
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def failed(self) -> int:
        """Number of failed rows."""
        return sum(r["status"] != "ok" for r in self.rows)

    @property
    def ok(self) -> bool:
        """True when every point of every controller ran to the end."""
        return self.failed == 0


def sweep_dir_for(experiment, out) -> Path:
    """The run directory of a sweep: ``out`` or ``output.directory / <name>_sweep``."""
    return Path(out) if out is not None else (
        Path(experiment.output.directory) / f"{experiment.name}_sweep")


@dataclass
class SweepPlan:
    """A sweep validated and planned, nothing run yet (:func:`plan_sweep`).

    Attributes
    ----------
    experiment : Experiment
        The base config.
    spec : SweepConfig
        The effective spec (a random sweep's seed drawn when it had none).
    run_dir : Path
        The run directory the sweep would write.
    axes : list of Axis
        The swept fields and their values.
    points : list of tuple
        One tuple of values per point, in axis order.
    groups, tasks, users : list
        The points grouped by the runs they share, the tasks of :func:`plan` and which
        points' rows each task gives.
    """

    experiment: BaseModel
    spec: SweepConfig
    run_dir: Path
    axes: list[Axis]
    points: list[tuple]
    groups: list[Group]
    tasks: list[dict[str, Any]]
    users: list[list[tuple[list[int], int]]]


def plan_sweep(config, overrides=(), over=(), *, mode=None, samples=None, seed=None,
               metric=None, plot=None, out=None, force: bool = False,
               chunk_size: int | None = None) -> SweepPlan:
    """Validate a sweep and every one of its points, and plan its tasks, without running.

    The parameters are those of :func:`run_sweep`; ``ffntsm sweep --dry-run`` prints the plan.

    Returns
    -------
    SweepPlan

    Raises
    ------
    ConfigError
        Invalid config, spec or point, or the run directory exists and ``force`` is False.
    """
    experiment, data, spec = load_sweep(config, overrides, over, mode=mode, samples=samples,
                                        seed=seed, metric=metric, plot=plot)
    if spec.mode == "random" and spec.seed is None:
        spec = spec.model_copy(update={"seed": secrets.randbelow(2**32)})
    run_dir = sweep_dir_for(experiment, out)
    check_run_dir(run_dir, force)
    axes = axes_of(spec)
    points = expand(axes, spec.mode, spec.samples, spec.seed)
    origins = {parse_over(item)[0]: f"--over {item}" for item in over}
    groups = prepare(data, axes, points, str(config), origins)
    tasks, users = plan(groups, chunk_size)
    return SweepPlan(experiment, spec, run_dir, axes, points, groups, tasks, users)


def run_sweep(config, overrides=(), over=(), *, mode=None, samples=None, seed=None,
              metric=None, plot=None, out=None, force: bool = False, executor="process",
              workers: int | None = None, scheduler: str | None = None,
              chunk_size: int | None = None, progress=None) -> SweepResult:
    """Run a sweep and write its run directory.

    Parameters
    ----------
    config : str or Path
        The experiment file (its ``sweep:`` section is the default spec).
    overrides : sequence of str
        ``PATH=VALUE`` overrides of the base config (``--set``).
    over : sequence of str
        ``PATH=SPEC`` axes; when given they replace the file's ``over``.
    mode, samples, seed, metric, plot : optional
        Replace the spec's fields. A random sweep without a seed draws one, recorded in
        ``sweep.resolved.yaml`` and the manifest.
    out : str or Path, optional
        Run directory (default ``output.directory/<name>_sweep``).
    force : bool
        Replace an existing run directory.
    executor : {"process", "local", "dask"} or Executor
        Where the tasks run (:func:`ffntsm_cli.app.executors.make_executor`), or an open executor
        (left open).
    workers : int, optional
        Worker processes (default: every core).
    scheduler : str, optional
        Dask scheduler address (default: a LocalCluster).
    chunk_size : int, optional
        Initial states per batch (default: :func:`chunk_size_for`).
    progress : callable, optional
        ``progress(points_done, points_total)``.

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        Invalid config, spec or point (before anything runs), or the run directory exists.
    FfntsmError
        The executor is unavailable (e.g. dask not installed).
    """
    from ffntsm_cli.app.executors import Executor, make_executor

    start = time.perf_counter()
    sp = plan_sweep(config, overrides, over, mode=mode, samples=samples, seed=seed,
                    metric=metric, plot=plot, out=out, force=force, chunk_size=chunk_size)
    experiment, spec, run_dir, axes, points = sp.experiment, sp.spec, sp.run_dir, sp.axes, \
        sp.points
    groups, tasks, users = sp.groups, sp.tasks, sp.users
    validated = time.perf_counter()
    n_ctrl = len(experiment.controllers)
    remaining = [n_ctrl] * len(points)
    done, results = 0, {}
    own = not isinstance(executor, Executor)
    ex = make_executor(executor, workers, scheduler) if own else executor
    try:
        if progress is not None:
            progress(0, len(points))
        for t, rows in ex.map_unordered(run_task, tasks):
            for pts, j in users[t]:
                for k, row in zip(pts, rows, strict=True):
                    results[(k, j)] = row
                    remaining[k] -= 1
                    done += remaining[k] == 0
            if progress is not None:
                progress(done, len(points))
    except BaseException:  # an error, Ctrl-C or SIGTERM: stop the workers now, not gracefully
        if own:
            ex.abort()
        raise
    if own:
        ex.close()
    simulated = time.perf_counter()
    if is_joint_experiment(experiment):
        from ffntsm_cli.app.joint_runner import joint_columns

        metrics = joint_columns(experiment.joints)
    else:
        metrics = metric_columns(experiment.metrics)
    columns = ["point", *(a.key for a in axes), *metrics]
    table = []
    for k, values in enumerate(points):
        head = {"point": k, **{a.key: v for a, v in zip(axes, values, strict=True)}}
        table += [{**head, **results[(k, j)]} for j in range(n_ctrl)]
    info = {"mode": spec.mode, "seed": spec.seed, "samples": spec.samples,
            "points": len(points), "rows": len(table), "axes": [a.key for a in axes],
            "over": list(over), "groups": len(groups), "tasks": len(tasks),
            **ex.describe()}
    labels = controller_labels(experiment)
    with staged_dir(run_dir, force) as tmp:
        write_csv(tmp / "sweep.csv", columns, table)
        resolved = experiment.model_copy(update={"sweep": spec})
        (tmp / "sweep.resolved.yaml").write_text(resolved_yaml(resolved), encoding="utf-8")
        info["figure"] = _write_figure(tmp, table, axes, spec, labels) if spec.plot else None
        failed = {lab: sum(r["label"] == lab and r["status"] != "ok" for r in table)
                  for lab in labels}
        info["failed"] = failed
        timings = {"validate": round(validated - start, 3),
                   "simulate": round(simulated - validated, 3),
                   "total": round(time.perf_counter() - start, 3)}
        write_manifest(tmp / "manifest.json", config=str(config), overrides=list(overrides),
                       timings=timings,
                       status={lab: "ok" if not n else "failed" for lab, n in failed.items()},
                       extra={"sweep": dict(info)}, experiment=resolved)
        info["wall_time_s"] = timings
    return SweepResult(experiment, spec, run_dir, columns, table, len(points), info)


def _write_figure(tmp: Path, table, axes, spec, labels) -> str | None:
    """Write ``figures/sweep_<metric>.png``; its relative path, or None when every value is
    NaN (nothing to draw)."""
    from ffntsm_cli.report import figures as figs
    from ffntsm_cli.report.sweep_plots import sweep_figure

    if not any(isinstance(r[spec.metric], float) and math.isfinite(r[spec.metric])
               for r in table):
        return None
    (tmp / "figures").mkdir()
    fig = sweep_figure(table, [a.key for a in axes], spec.metric, labels,
                       grid=spec.mode == "grid")
    name = f"figures/sweep_{spec.metric}.png"
    figs.save(fig, tmp / name)
    return name
