"""The settling-time bound of every controller of an experiment (``ffntsm bound CONFIG``),
beside the convergence time a run of it measured (its ``metrics.csv``, when there is one).

The runs are those of the runner (:func:`ffntsm_cli.app.cases.build`: one per controller, or
per case and controller); nothing is simulated.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ffntsm_cli.app.cases import build, run_label
from ffntsm_cli.app.runner import run_dir_for
from ffntsm_cli.config import load_experiment
from ffntsm_cli.config.joint_cases import case_experiments
from ffntsm_cli.config.joint_models import is_joint_experiment
from ffntsm_cli.report.tables import read_csv


def _measured(path: Path, column: str = "convergence_time") -> dict[str, float] | None:
    """Label -> ``column`` (a convergence time) of a run's metrics.csv (None for a failed or
    unconverged run), or None when there is no such file."""
    if not path.is_file():
        return None
    found = {}
    for row in read_csv(path):
        try:
            value = float(row.get(column, "nan"))
        except ValueError:
            value = math.nan
        ok = row.get("status", "ok") == "ok" and math.isfinite(value)
        found[row.get("label", "")] = value if ok else None
    return found


def config_bounds(config: Path, overrides: list[str], run_dir: Path | None) -> dict[str, Any]:
    """The bound of every controller of an experiment, with the measured settling time.

    Parameters
    ----------
    config : Path
        Experiment file.
    overrides : list of str
        ``--set PATH=VALUE`` items.
    run_dir : Path, optional
        Where a run's ``metrics.csv`` is (default: the config's run directory).

    Returns
    -------
    dict
        ``config``, ``run_dir``, ``metrics`` (the file read, or None), ``threshold``, ``mode``
        and ``controllers``: one entry per run (``label``, ``case``, ``controller``, ``of``,
        ``formula``, ``equation``, ``t_max``, ``parts``, ``parameters``,
        ``measured_convergence_time``, ``exact_settling_time``, ``error``).
    """
    experiment, _ = load_experiment(config, overrides)
    rd = Path(run_dir) if run_dir is not None else run_dir_for(experiment, None)
    if is_joint_experiment(experiment):
        return joint_config_bounds(experiment, config, rd)
    measured = _measured(rd / "metrics.csv")
    entries = []
    for run in build(experiment).runs:
        label, case, ctrl, p = run.label, run.case, run.controller, run.plant
        entry = {"label": label, "case": case, "controller": ctrl.params.type, "of": "controller",
                 "formula": None, "equation": None, "t_max": None, "parts": None,
                 "parameters": None, "exact_settling_time": None, "error": None,
                 "measured_convergence_time": None if measured is None else measured.get(label)}
        try:
            bound = ctrl.bound()
            if bound is None and ctrl.closed_loop_is_plant:  # u = 0: the plant's own bound
                bound = p.bound()
                if bound is not None:
                    entry["of"] = "plant"
                    entry["exact_settling_time"] = p.settling_time(experiment.initial_state.x1)
        except ValueError as exc:
            bound, entry["error"] = None, str(exc)
        if bound is not None:
            entry.update(formula=bound.formula, equation=bound.equation, t_max=bound.t_max,
                         parts=dict(bound.parts), parameters=dict(bound.parameters))
        elif entry["error"] is None:
            entry["error"] = "no settling-time bound for this controller"
        entries.append(entry)
    metrics = rd / "metrics.csv"
    return {"config": str(config), "name": experiment.name, "run_dir": str(rd),
            "metrics": str(metrics) if measured is not None else None,
            "threshold": experiment.metrics.threshold, "mode": experiment.metrics.mode,
            "controllers": entries}


def _entry(label, joint, ctrl_type, bound, measured, error=None, case=None) -> dict[str, Any]:
    entry = {"label": label, "case": case, "joint": joint, "controller": ctrl_type,
             "of": "controller", "formula": None, "equation": None, "t_max": None,
             "parts": None, "parameters": None, "exact_settling_time": None, "error": error,
             "measured_convergence_time": measured}
    if bound is not None:
        entry.update(formula=bound.formula, equation=bound.equation, t_max=bound.t_max,
                     parts=dict(bound.parts), parameters=dict(bound.parameters))
    elif error is None:
        entry["error"] = "no settling-time bound for this controller"
    return entry


def joint_config_bounds(experiment, config, rd: Path) -> dict[str, Any]:
    """:func:`config_bounds` of an n-joint experiment: each controller's bound per joint (from
    that joint's gains; ``label joint``) and overall (the largest; ``label all``), beside the
    measured convergence of each joint and of ``|e|``, with the assumption they rest on."""
    from ffntsm_cli.app.joint_runner import assumption, build_joint

    built = build_joint(experiment)
    columns = ["convergence_time", *(f"convergence_time_{j}" for j in built.joints)]
    measured = {c: _measured(rd / "metrics.csv", c) for c in columns}
    found = measured["convergence_time"] is not None
    entries = []
    runs = [(case, vlaw, spec, vlaw.label if case is None else run_label(case, vlaw.label))
            for case, _ in case_experiments(experiment)  # a bound per run, as the runner's
            for vlaw, spec in zip(built.laws, experiment.controllers, strict=True)]
    for case, vlaw, spec, label in runs:
        per = []
        for joint, ctrl in zip(built.joints, vlaw.controllers, strict=True):
            try:
                bound, error = ctrl.bound(), None
            except ValueError as exc:
                bound, error = None, str(exc)
            seen = measured[f"convergence_time_{joint}"] if found else None
            per.append(_entry(f"{label} {joint}", joint, spec["type"], bound,
                              None if seen is None else seen.get(label), error, case))
        times = [e["t_max"] for e in per]
        whole = _entry(f"{label} all", None, spec["type"], None,
                       measured["convergence_time"].get(label) if found else None,
                       None if None not in times else "no bound for every joint", case)
        if None not in times:
            top = per[times.index(max(times))]
            whole.update(formula=f"{top['formula']} (overall, the largest over the joints)",
                         equation=top["equation"], t_max=max(times))
        entries += [*per, whole]
    m = experiment.metrics
    return {"config": str(config), "name": experiment.name, "run_dir": str(rd),
            "metrics": str(rd / "metrics.csv") if found else None,
            "threshold": m.threshold, "mode": m.mode, "norm": m.norm,
            "joints": list(built.joints), "assumption": assumption(experiment),
            "controllers": entries}
