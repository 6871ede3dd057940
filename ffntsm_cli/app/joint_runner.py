"""One experiment on a plant of n > 1 joints, end to end (issue 13; docs/multi_joint.md).

:func:`ffntsm_cli.app.runner.run_experiment` hands an n-joint experiment
(:func:`~ffntsm_cli.config.joint_models.is_joint_experiment`) to :func:`execute_joint` and
:func:`write_joint_outputs`: every controller runs with
:func:`~ffntsm_cli.engine.joint_kernels.simulate_joints_compiled` (the compiled n-joint
engine, the numpy one where no kernel can be built; with ``integrator: adaptive``
:func:`~ffntsm_cli.engine.adaptive.joints.simulate_joints_adaptive`; each law per joint,
eq. (33) in vector form), its metrics come from :func:`~ffntsm_cli.model.joint_metrics.
joint_metrics`, and the files from :mod:`ffntsm_cli.report.joint_report`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from ffntsm_cli.app.cases import run_label
from ffntsm_cli.config import resolved_yaml
from ffntsm_cli.config.joint_cases import case_experiments
from ffntsm_cli.config.joint_realism import is_realistic, run_arguments
from ffntsm_cli.engine import compile_ahead
from ffntsm_cli.engine.adaptive.joints import simulate_joints_adaptive
from ffntsm_cli.engine.joint_kernels import kernel_need, simulate_joints_compiled
from ffntsm_cli.engine.joint_realistic import simulate_joints_realistic
from ffntsm_cli.model import registry
from ffntsm_cli.model.controllers.vector import joint_controllers
from ffntsm_cli.model.errors import SimulationError
from ffntsm_cli.model.joint_metrics import joint_metric_columns, joint_metrics
from ffntsm_cli.model.joint_signals import JointDisturbance
from ffntsm_cli.model.metrics import METRIC_COLUMNS
from ffntsm_cli.model.signals import Reference
from ffntsm_cli.report.joint_report import write_joint_report
from ffntsm_cli.report.tables import write_csv

#: The assumption every per-joint bound rests on (docstrings of the controllers' bounds).
ASSUMPTION = ("exact model (the law knows F and B), |d_i| below joint i's switching gain; "
              "per joint, overall the largest")
#: The same with ``disturbance_enters: input``: the law sees the acceleration ``B d``.
ASSUMPTION_INPUT = ("exact model (the law knows F and B), |(B d)_i| below joint i's switching "
                    "gain (d enters with the input: q'' = F + B (u + d)); per joint, overall "
                    "the largest")


def assumption(experiment) -> str:
    """What the bounds in an n-joint experiment's tables rest on (:data:`ASSUMPTION`, or
    :data:`ASSUMPTION_INPUT` with ``disturbance_enters: input``)."""
    return ASSUMPTION_INPUT if experiment.disturbance_enters == "input" else ASSUMPTION

#: Why a file with ``model``, ``control``, ``actuator`` or ``sensor`` runs on numpy.
REALISTIC_NOTE = ("model/control/actuator/sensor: the compiled n-joint engine does not take "
                  "them yet, the numpy loop (engine/joint_realistic.py) runs them")


@dataclass
class JointBuilt:
    """The plugins of an n-joint experiment: the plant, one reference per joint, the
    disturbance, one :class:`~ffntsm_cli.model.controllers.vector.VectorLaw` per controller."""

    plant: object
    joints: tuple
    references: list
    disturbance: JointDisturbance
    laws: list


def build_joint(experiment) -> JointBuilt:
    """The plant, signals and controllers of a validated n-joint experiment."""
    plant = registry.create(registry.PLANTS, experiment.plant)
    joints = tuple(plant.joints)
    laws = [joint_controllers(entry, joints) for entry in experiment.controllers]
    disturbance = JointDisturbance(experiment.disturbance, joints,
                                   experiment.disturbance_enters or "acceleration")
    return JointBuilt(plant, joints, [Reference(r) for r in experiment.reference],
                      disturbance, laws)


def joint_bounds(vlaw) -> tuple[list[float], str]:
    """Each joint's settling-time bound (NaN without one) and the formula of the first."""
    t_max, formula = [], ""
    for ctrl in vlaw.controllers:
        try:
            b = ctrl.bound()
        except ValueError:
            b = None
        t_max.append(b.t_max if b is not None else math.nan)
        formula = formula or (b.formula if b is not None else "")
    return t_max, formula


def joint_columns(joints) -> list[str]:
    """The columns of an n-joint metrics.csv: one joint's, then the per-joint ones."""
    return METRIC_COLUMNS + joint_metric_columns(joints)


def joint_row(experiment, vlaw, joints, traj=None, error=None, entry_label=None) -> dict:
    """One row of an n-joint metrics.csv (a failed run: NaN metrics and the error);
    ``entry_label``: the controller's label in the file when the run's differs (a case's
    ``<case>.<controller>``)."""
    entry_label = vlaw.label if entry_label is None else entry_label
    entry = next(c for c in experiment.controllers if c["label"] == entry_label)
    t_max, formula = joint_bounds(vlaw)
    finite = [x for x in t_max if math.isfinite(x)]
    row = {"label": vlaw.label, "controller": entry["type"], "source": entry.get("source"),
           "note": entry.get("note", ""),
           "t_max": max(finite) if len(finite) == len(t_max) and finite else math.nan,
           "bound_formula": f"{formula} (per joint; t_max the largest)" if formula else ""}
    row.update({f"t_max_{j}": v for j, v in zip(joints, t_max, strict=True)})
    if error is not None:
        row.update({c: math.nan for c in joint_columns(joints)
                    if c not in row and c not in ("status", "error")})
        row.update(status="failed", error=str(error))
        return row
    m = experiment.metrics
    row.update(joint_metrics(
        traj.t, traj.e1[:, 0, :], traj.u[:, 0, :],
        experiment.simulation.dt * experiment.simulation.record_every, joints=joints,
        thresholds=m.thresholds(len(joints)), threshold_per_joint=isinstance(m.threshold, list),
        norm=m.norm, mode=m.mode, sample_step=m.sample_step, window=m.window))
    row["status"] = "ok"
    return row


class _OneOfBatch:
    """Trajectory ``i`` of a batch's record laid out as the record of a run of one
    (contiguous arrays of shape ``(K, 1, n)``), as :func:`joint_row` reads it."""

    def __init__(self, traj, i: int):
        self.t = traj.t
        self.e1 = np.ascontiguousarray(traj.e1[:, i:i + 1, :])
        self.u = np.ascontiguousarray(traj.u[:, i:i + 1, :])


def batch_rows_of(experiment, vlaw, joints, traj, faults=None) -> list[dict]:
    """One metrics row per trajectory of the batch record ``traj`` (:func:`joint_row` of each
    laid out as a run of one), or, for a trajectory in ``faults``, its failed row."""
    faults = faults or {}
    return [joint_row(experiment, vlaw, joints, error=faults[i]) if i in faults
            else joint_row(experiment, vlaw, joints, _OneOfBatch(traj, i))
            for i in range(traj.e1.shape[1])]


def run_setup(experiment) -> tuple[bool, object, dict]:
    """``(realistic, options, kwargs)``: whether the experiment has the realistic loop's
    sections (:mod:`ffntsm_cli.config.joint_realism`), the engine options and the keyword
    arguments of :func:`~ffntsm_cli.engine.joint_realistic.simulate_joints_realistic`."""
    realistic = is_realistic(experiment)
    changes, kwargs = run_arguments(experiment, lambda cfg: registry.create(
        registry.PLANTS, cfg)) if realistic else ({}, {})
    return realistic, experiment.simulation.options(**changes), kwargs


def execute_joint(experiment, progress=None):
    """Build, simulate and measure a validated n-joint experiment, in memory.

    Returns
    -------
    (built, trajectories, failures, timings, rows) : tuple
        :class:`JointBuilt`; label -> :class:`~ffntsm_cli.engine.multi_joint.
        JointTrajectory`; label -> error; label -> seconds; one metrics row per controller.
    """
    x0 = np.array([*experiment.initial_state.x1, *experiment.initial_state.x2], dtype=float)
    trajs, failures, timings, rows = {}, {}, {}, []
    runs = []  # (the case's experiment, plugins and run setup, the law, the run's label)
    for case, exp in case_experiments(experiment):
        built, setup = build_joint(exp), run_setup(exp)  # the case's plant in both
        runs += [(exp, built, setup, vlaw, vlaw.label if case is None else
                  run_label(case, vlaw.label)) for vlaw in built.laws]
    realistic, options, _ = runs[0][2]  # the sections, the same in every case
    adaptive = options.method == "adaptive"
    needs = [] if realistic or adaptive else [  # numpy loops for those: no kernel
        kernel_need(b.plant, vlaw, b.references, x0, options, b.disturbance)
        for _, b, _, vlaw, _ in runs]
    with compile_ahead.ahead(needs):  # the missing kernels compiled in child processes
        for exp, built, (_, options, kwargs), law, label in runs:
            vlaw = law if label == law.label else dataclasses.replace(law, label=label)
            start = time.perf_counter()
            if progress:
                progress(vlaw.label, 0.0)
            try:
                if realistic:
                    tr = simulate_joints_realistic(built.plant, vlaw, built.references, x0,
                                                   options, built.disturbance, **kwargs)
                    tr.info = {"engine": "numpy", "engine_note": REALISTIC_NOTE}
                else:
                    run = simulate_joints_adaptive if adaptive else simulate_joints_compiled
                    tr = run(built.plant, vlaw, built.references, x0, options,
                             built.disturbance)
                trajs[vlaw.label] = tr
                rows.append(joint_row(exp, vlaw, built.joints, tr, entry_label=law.label))
            except SimulationError as exc:
                failures[vlaw.label] = exc
                rows.append(joint_row(exp, vlaw, built.joints, error=exc,
                                      entry_label=law.label))
            if progress:
                progress(vlaw.label, 1.0)
            timings[vlaw.label] = round(time.perf_counter() - start, 3)
    return runs[0][1], trajs, failures, timings, rows


def write_joint_outputs(tmp, experiment, built: JointBuilt, trajs, rows) -> None:
    """metrics.csv, the time series, the tables and the figures, and config.resolved.yaml
    (manifest excluded), into ``tmp``."""
    write_csv(tmp / "metrics.csv", joint_columns(built.joints), rows)
    (tmp / "config.resolved.yaml").write_text(resolved_yaml(experiment), encoding="utf-8")
    write_joint_report(tmp, experiment, built.plant, trajs, rows, assumption(experiment))


def joint_engines(trajs, failures) -> dict[str, dict[str, str]]:
    """The manifest's ``engines`` of an n-joint run: per controller, the engine that ran it and
    why (:func:`~ffntsm_cli.engine.joint_kernels.simulate_joints_compiled` records both; a
    failed run says it failed)."""
    out = {}
    for label, tr in trajs.items():
        info = getattr(tr, "info", None) or {}
        engine = str(info.get("engine", "numpy"))
        out[label] = {"engine": "numba" if engine == "kernel" else engine,
                      "reason": str(info.get("engine_note", ""))}
    for label in failures:
        out[label] = {"engine": "n/a", "reason": "the run failed (metrics.csv has the error)"}
    return out
