"""One experiment, end to end: config -> simulations -> metrics -> files.

Both the command line and the Python API call :func:`run_experiment`; neither holds any
orchestration of its own. Outputs are written into a temporary directory next to the run
directory and renamed into place at the end (:mod:`ffntsm_cli.app.rundir`), so a failed or
interrupted run leaves nothing half-written, and an existing run directory is replaced only
with ``force=True``.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ffntsm_cli.app import evidence, paper_runs
from ffntsm_cli.app.cases import Built, build
from ffntsm_cli.app.metric_rows import metric_columns, metric_row, metric_rows
from ffntsm_cli.app.rundir import check_run_dir, staged_dir
from ffntsm_cli.config import load_experiment, resolved_yaml
from ffntsm_cli.config.joint_models import is_joint_experiment
from ffntsm_cli.engine import compile_ahead
from ffntsm_cli.engine.kernel_choice import kernel_need
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model import registry
from ffntsm_cli.model.errors import FfntsmError, SimulationError
from ffntsm_cli.report.base import RunOutputs
from ffntsm_cli.report.manifest import write_manifest
from ffntsm_cli.report.tables import write_csv, write_timeseries

__all__ = ["RunResult", "execute", "metric_row", "metric_rows", "run_experiment"]

if TYPE_CHECKING:
    from pydantic import BaseModel

    from ffntsm_cli.engine.simulate import Trajectory



@dataclass
class RunResult:
    """What a run produced.

    Attributes
    ----------
    experiment : Experiment
        The validated config.
    run_dir : Path or None
        Where the files are (None for a run in memory).
    rows : list of dict
        One metrics row per controller, in config order.
    trajectories : dict of str to Trajectory
        Label -> Trajectory of the successful runs.
    failures : dict of str to SimulationError
        Label -> SimulationError of the failed runs.
    built : Built or None
        The plugins and runs of :func:`~ffntsm_cli.app.cases.build` (for a plant of n > 1
        joints, :func:`~ffntsm_cli.app.joint_runner.build_joint`'s ``JointBuilt``).
    robustness : Study or None
        The Monte Carlo study of an ``uncertainty:`` section
        (:class:`ffntsm_cli.app.robustness.Study`).
    ablation : Ablation or None
        The conditions of an ``ablation:`` section (:class:`ffntsm_cli.app.ablation.Ablation`).
    """

    experiment: BaseModel
    run_dir: Path | None
    rows: list[dict[str, Any]]
    trajectories: dict[str, Trajectory] = field(default_factory=dict)
    failures: dict[str, SimulationError] = field(default_factory=dict)
    built: Built | None = None
    robustness: Any = None
    ablation: Any = None

    @property
    def ok(self) -> bool:
        """True when every controller ran to the end."""
        return not self.failures


def simulate_all(experiment, built: Built, progress=None):
    """Run every run of ``built``; a failure stops that run only.

    Returns
    -------
    (trajectories, failures, timings) : tuple of dicts keyed by label
    """
    x0 = [experiment.initial_state.x1, experiment.initial_state.x2]
    trajs, failures, timings = {}, {}, {}
    options = experiment.run_options()
    needs = [kernel_need(run.plant, run.controller, built.reference, built.disturbance, x0,
                         options, run.model) for run in built.runs]
    with compile_ahead.ahead(needs):  # the missing kernels compiled in child processes
        for run in built.runs:
            ctrl = run.controller
            start = time.perf_counter()
            cb = (lambda frac, lab=ctrl.label: progress(lab, frac)) if progress else None
            try:
                trajs[ctrl.label] = simulate(run.plant, ctrl, built.reference,
                                             built.disturbance, x0, experiment.run_options(),
                                             progress=cb, model=run.model)
            except SimulationError as exc:
                failures[ctrl.label] = exc
            timings[ctrl.label] = round(time.perf_counter() - start, 3)
    return trajs, failures, timings


#: The analyses a report may need (:attr:`ffntsm_cli.report.base.Report.needs`): the field of
#: :class:`~ffntsm_cli.report.base.RunOutputs` that holds the result, and the use case that
#: computes it from ``(experiment, built, trajectories, rows)``.
ANALYSES = {"comparison": paper_runs.compare, "evidence": evidence.collect}


def write_outputs(tmp: Path, experiment, built: Built, trajs, rows) -> None:
    """Write every output file of a run into ``tmp`` (manifest excluded).

    metrics.csv, the time series and the resolved config are written here; everything else
    (figures, the paper's tables, the evidence) by the report plugins that want the experiment
    (:mod:`ffntsm_cli.report.base`), in the order of their names, after the analyses they need
    (:data:`ANALYSES`) have run, each once.
    """
    write_csv(tmp / "metrics.csv", metric_columns(experiment.metrics), rows)
    if experiment.output.timeseries:
        (tmp / "timeseries").mkdir()
        for label, tr in trajs.items():
            write_timeseries(tmp / "timeseries" / f"{label}.csv", tr)
    (tmp / "config.resolved.yaml").write_text(resolved_yaml(experiment), encoding="utf-8")
    reports = {name: report for name, report in registry.plugins(registry.REPORTS).items()
               if report.wants(experiment)}
    analyses = {}
    for name, report in reports.items():
        for need in report.needs:
            if need not in ANALYSES:
                raise FfntsmError(f"report plugin {name!r} ({report.__module__}:"
                                  f"{report.__qualname__}) needs the analysis {need!r}, which "
                                  f"does not exist (known: {', '.join(ANALYSES)}); nothing "
                                  "was written")
            if need not in analyses:
                what = f"the {need} analysis (needed by report plugin {name!r})"
                analyses[need] = _guarded(what, what, ANALYSES[need], experiment, built,
                                          trajs, rows)
    run = RunOutputs(tmp, experiment, built.plant, built.reference, built.disturbance,
                     built.controllers, trajs, rows, list(built.runs), **analyses)
    for name, report in reports.items():
        write_report(name, report, run)


def write_report(name: str, report, run: RunOutputs) -> None:
    """Let one report plugin write; whatever it raises names it.

    An OSError or an encoding error keeps its type (and gains a note naming the plugin), so
    that :func:`~ffntsm_cli.app.rundir.staged_dir` reports the file; any other exception becomes
    an :class:`~ffntsm_cli.model.errors.FfntsmError` naming the plugin and its class.
    """
    _guarded(f"report plugin {name!r}",
             f"report plugin {name!r} ({report.__module__}:{report.__qualname__})",
             report.write, run)


def _guarded(note: str, what: str, fn, *args):
    """``fn(*args)``; an OSError or an encoding error keeps its type and gains ``note``, an
    FfntsmError passes, any other exception becomes an FfntsmError saying ``what`` failed."""
    try:
        return fn(*args)
    except FfntsmError:
        raise
    except (OSError, UnicodeError) as exc:
        exc.add_note(note)
        raise
    except Exception as exc:
        raise FfntsmError(f"{what} failed: {type(exc).__name__}: {exc}; nothing was "
                          "written") from None


def run_dir_for(experiment, out: str | Path | None) -> Path:
    """The run directory: ``out`` or ``output.directory / name``."""
    return Path(out) if out is not None else Path(experiment.output.directory) / experiment.name


def run_experiment(config, overrides=(), out=None, force: bool = False,
                   progress=None, write: bool = True, *, executor="process",
                   workers: int | None = None, scheduler: str | None = None,
                   chunk_size: int | None = None) -> RunResult:
    """Run an experiment and (unless ``write`` is False) write its results.

    Parameters
    ----------
    config : str, Path or mapping
        The YAML experiment file, or the experiment as a mapping
        (:func:`~ffntsm_cli.config.load_experiment`).
    overrides : sequence of str
        ``PATH=VALUE`` overrides (``controllers.0.alpha1=2.5``).
    out : str or Path, optional
        Run directory (default ``output.directory/<name>``).
    force : bool
        Replace an existing run directory.
    progress : callable, optional
        ``progress(label, fraction)`` during the simulations.
    write : bool
        False: run in memory only (``out`` and ``force`` are ignored, nothing is written and
        the result's ``run_dir`` is None). The simulations and metrics are the same calls.
    executor, workers, scheduler, chunk_size : optional
        Where the Monte Carlo study of an ``uncertainty:`` section runs, and its samples per
        task (:func:`ffntsm_cli.app.robustness.run_study`); ``progress`` then also gets
        ``("Monte Carlo", fraction)``.

    Returns
    -------
    RunResult

    Raises
    ------
    ConfigError
        Invalid config, or the run directory exists and ``force`` is False.
    FfntsmError
        The config has a ``sweep:`` section (:func:`ffntsm_cli.app.sweep.run_sweep` runs those).
    """
    experiment, data = load_experiment(config, list(overrides))
    config_name = "<dict>" if isinstance(config, Mapping) else str(config)
    if experiment.sweep is not None:
        raise FfntsmError(f"{config}: this experiment has a sweep: section; run it with "
                          f"`ffntsm sweep {config}` (or remove the section to run the base "
                          "config once)")
    if is_joint_experiment(experiment):  # a plant of n > 1 joints (docs/multi_joint.md)
        return _run_joint(experiment, config, overrides, out, force, progress, write, data,
                          (executor, workers, scheduler))
    run_dir = run_dir_for(experiment, out) if write else None
    if write:
        check_run_dir(run_dir, force)
    start = time.perf_counter()
    built, trajs, failures, timings, rows = execute(experiment, progress)
    study = None
    extra = {"engines": engines(trajs, failures)}
    if experiment.uncertainty is not None or experiment.ablation is not None:
        with shared_executor(executor, workers, scheduler) as ex:
            study, ablation = _studies(experiment, data, ex, chunk_size, progress, extra)
    else:
        ablation = None
    if write:
        with staged_dir(run_dir, force) as tmp:
            write_outputs(tmp, experiment, built, trajs, rows)
            write_studies(tmp, experiment, study, ablation)
            timings["total"] = round(time.perf_counter() - start, 3)
            write_manifest(tmp / "manifest.json", config=config_name,
                           overrides=list(overrides), timings=timings,
                           status={r["label"]: r["status"] for r in rows},
                           extra=extra, experiment=experiment)
    return RunResult(experiment, run_dir, rows, trajs, failures, built, study, ablation)


def write_studies(tmp, experiment, study, ablation) -> None:
    """The files of the Monte Carlo study and of the ablation (each when there is one)."""
    if study is not None:
        from ffntsm_cli.app.robustness import write_study

        write_study(tmp, study, experiment)
    if ablation is not None:
        from ffntsm_cli.report.ablation_doc import write_ablation

        write_ablation(tmp, experiment, ablation.names, ablation.sections, ablation.samples,
                       ablation.rows, ablation.claims,
                       study.summary if study is not None else None)


def _studies(experiment, data, ex, chunk_size, progress, extra):
    """The Monte Carlo study and the ablation of ``experiment``, on one open executor."""
    from ffntsm_cli.app.ablation import run_ablation
    from ffntsm_cli.app.robustness import plan_study, run_study

    study = ablation = None
    if experiment.uncertainty is not None:
        bar = (lambda done, n: progress("Monte Carlo", done / n)) if progress else None
        study = run_study(plan_study(experiment, data, chunk_size), experiment, ex, None, None,
                          bar)
        extra["robustness"] = study.info
    if experiment.ablation is not None:
        ablation = run_ablation(experiment, data, ex, None, None, chunk_size,
                                progress and (lambda name, f: progress(f"ablation: {name}", f)),
                                study)
        extra["ablation"] = ablation.info
    return study, ablation


def _joint_studies(experiment, built, data, ex, progress, extra):
    """The n-joint Monte Carlo study (app/joint_robustness.py) and ablation
    (app/joint_ablation.py) of ``experiment``, on one open executor."""
    from ffntsm_cli.app.joint_ablation import run_joint_ablation
    from ffntsm_cli.app.joint_robustness import run_joint_study

    study = ablation = None
    if experiment.uncertainty is not None:
        bar = (lambda done, n: progress("Monte Carlo", done / n)) if progress else None
        study = run_joint_study(experiment, built, data, ex, bar)
        extra["robustness"] = study.info
    if experiment.ablation is not None:
        ablation = run_joint_ablation(experiment, data, ex, study)
        extra["ablation"] = ablation.info
    return study, ablation


@contextlib.contextmanager
def shared_executor(executor, workers, scheduler):
    """One executor for every task of a run (its workers start once), closed at the end and
    aborted on an error, Ctrl-C or SIGTERM; an open executor is used as it is."""
    from ffntsm_cli.app.executors import Executor, make_executor

    if isinstance(executor, Executor):
        yield executor
        return
    ex = make_executor(executor, workers, scheduler)
    try:
        yield ex
    except BaseException:
        ex.abort()
        raise
    ex.close()


def _run_joint(experiment, config, overrides, out, force, progress, write,
               data=None, where=("process", None, None)) -> RunResult:
    """:func:`run_experiment` of an n-joint experiment (:mod:`ffntsm_cli.app.joint_runner`);
    ``where``: ``(executor, workers, scheduler)`` of its study and ablation."""
    from ffntsm_cli.app.joint_runner import execute_joint, joint_engines, write_joint_outputs

    run_dir = run_dir_for(experiment, out) if write else None
    if write:
        check_run_dir(run_dir, force)
    start = time.perf_counter()
    built, trajs, failures, timings, rows = execute_joint(experiment, progress)
    evidence = None
    if experiment.evidence is not None:  # app/joint_evidence.py: the fixed-step sample
        from ffntsm_cli.app.joint_evidence import collect

        begun = time.perf_counter()
        evidence = collect(experiment, built, progress)
        timings["evidence"] = round(time.perf_counter() - begun, 3)
    study, ablation, extra = None, None, {"engines": joint_engines(trajs, failures)}
    if experiment.uncertainty is not None or experiment.ablation is not None:
        with shared_executor(*where) as ex:
            study, ablation = _joint_studies(experiment, built, data, ex, progress, extra)
    if write:
        with staged_dir(run_dir, force) as tmp:
            write_joint_outputs(tmp, experiment, built, trajs, rows)
            write_studies(tmp, experiment, study, ablation)
            if evidence is not None:
                from ffntsm_cli.report.joint_evidence import write_joint_evidence

                r, _, redrawn, controllers, table = evidence
                write_joint_evidence(tmp, experiment, r, redrawn, controllers, table)
            timings["total"] = round(time.perf_counter() - start, 3)
            write_manifest(tmp / "manifest.json", config=str(config),
                           overrides=list(overrides), timings=timings,
                           status={r["label"]: r["status"] for r in rows},
                           extra=extra, experiment=experiment)
    return RunResult(experiment, run_dir, rows, trajs, failures, built, study, ablation)


def execute(experiment, progress=None):
    """Build, simulate and measure a validated experiment, in memory.

    Parameters
    ----------
    experiment : Experiment
        A validated config without ``sweep:``.
    progress : callable, optional
        ``progress(label, fraction)``.

    Returns
    -------
    (built, trajectories, failures, timings, rows) : tuple
        :func:`~ffntsm_cli.app.cases.build`'s :class:`~ffntsm_cli.app.cases.Built` (one run
        per case and controller with ``cases``); then :func:`simulate_all`'s dicts and
        :func:`metric_rows`' rows.
    """
    built = build(experiment)
    trajs, failures, timings = simulate_all(experiment, built, progress)
    rows = metric_rows(experiment, built.controllers, trajs, failures)
    return built, trajs, failures, timings, rows


#: The manifest's names of the engines of :attr:`ffntsm_cli.engine.simulate.Trajectory.info`.
ENGINE_NAMES = {"kernel": "numba", "numpy": "numpy"}


def engines(trajs, failures) -> dict[str, dict[str, str]]:
    """The manifest's ``engines``: for each controller, the engine that ran it (``numba`` or
    ``numpy``) and why (or how the compiled kernel was obtained), from the engine's ``info``.

    Parameters
    ----------
    trajs : dict
        Trajectories by label.
    failures : dict
        :class:`~ffntsm_cli.model.errors.SimulationError` by label (their ``info``, when set).
    """
    out = {}
    for label, item in {**trajs, **failures}.items():
        info = item.info or {}  # Trajectory.info, or SimulationError.info (None when unset)
        out[label] = {"engine": ENGINE_NAMES.get(info.get("engine"), "unknown"),
                      "reason": info.get("engine_note", "the engine did not say")}
    return out

