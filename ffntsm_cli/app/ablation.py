"""An ablation: the comparison once per set of non-idealities (``ablation:``).

For each condition of :mod:`ffntsm_cli.config.ablation` the file is rewritten with the
non-ideal sections the condition does not keep removed, and every controller runs on it:

- a condition that keeps ``uncertainty`` is a Monte Carlo study of ``ablation.samples``
  samples drawn as the file says (:func:`ffntsm_cli.app.robustness.plan_study`);
- a condition with sensor noise but no ``uncertainty`` runs the file's plant and initial
  state ``ablation.samples`` times, sample ``k`` with the noise of trajectory ``k`` (each a
  realisation of the noise, :mod:`ffntsm_cli.model.noise`);
- a condition without randomness runs once.

Each condition's rows are summarised as robustness_summary.csv is
(:func:`~ffntsm_cli.app.robustness_summary.summarise`), and :func:`condition_rows` gives the
ablation table: per condition and controller, the samples, failures, the share held in the
band, and the median convergence time, TV, effort and max |u| over *all* samples, where a
failed run, or (for the convergence time) one that never entered the band, counts as
infinitely bad: a median is infinite when at least half the samples have no value.
:func:`claims` says, per condition, whether the paper's comparative claims (the proposed
controller fastest, with the smallest TV, with the least effort) hold on those medians.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ffntsm_cli.app.metric_rows import metric_columns
from ffntsm_cli.app.robustness import Study, plan_study, run_study
from ffntsm_cli.app.robustness_summary import summarise
from ffntsm_cli.config import validate_data
from ffntsm_cli.config.ablation import (
    SECTIONS,
    condition_name,
    conditions_of,
    kept_sections,
    present_sections,
)
from ffntsm_cli.config.loader import Source

#: Samples of a random condition when neither ``ablation.samples`` nor ``uncertainty.samples``
#: says.
DEFAULT_SAMPLES = 100
#: The columns of ablation.csv.
COLUMNS = ("condition", "sections", "label", "controller", "samples", "failed", "share_held",
           "median_convergence_time", "median_tv", "median_effort", "median_max_abs_u")
#: The comparative claims: id, text, the median compared (smallest wins).
CLAIMS = (("fastest", "the proposed controller converges fastest", "median_convergence_time"),
          ("smallest_tv", "the proposed controller has the smallest TV", "median_tv"),
          ("least_effort", "the proposed controller needs the least control effort",
           "median_effort"))
CLAIM_COLUMNS = ("condition", "claim", "statement", "proposed", "best_other", "best_other_label",
                 "holds")


@dataclass
class Ablation:
    """The conditions run and their rows (module docstring)."""

    names: list[str]
    sections: dict[str, list[str]]
    samples: dict[str, int]
    rows: list[dict[str, Any]] = field(default_factory=list)
    claims: list[dict[str, Any]] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)


def condition_doc(data: dict, kept: list[str]) -> dict:
    """The file's document with the non-ideal sections not in ``kept`` removed."""
    doc = copy.deepcopy(data)
    for key in ("ablation", "sweep", *(s for s in SECTIONS if s not in kept)):
        doc.pop(key, None)
    return doc


def _noisy(experiment) -> bool:
    sen = experiment.sensor
    return sen is not None and bool(np.any(np.asarray(sen.vector())[1:3] > 0))


def _repeated(experiment, doc: dict, samples: int) -> Study:
    """A study of ``samples`` runs of the file's plant and initial state (no draws)."""
    from ffntsm_cli.app.batches import chunk_size_for

    x0 = [experiment.initial_state.x1, experiment.initial_state.x2]
    size = chunk_size_for(experiment, None)
    task_doc = {k: v for k, v in doc.items() if k != "uncertainty"}
    tasks = [{"doc": task_doc, "controller": j, "samples": list(range(lo, min(lo + size,
                                                                               samples))),
              "plants": None, "x0": [x0] * (min(lo + size, samples) - lo)}
             for j in range(len(experiment.controllers)) for lo in range(0, samples, size)]
    return Study([], {}, {}, tasks, {}, samples, [c.label for c in experiment.controllers],
                 experiment.metrics.effort, metric_columns=metric_columns(experiment.metrics))


def _median(values) -> float:
    """The median with every missing value (NaN) counted as +inf."""
    x = np.array(values, dtype=float)
    x[~np.isfinite(x)] = math.inf
    return float(np.median(x)) if x.size else math.nan


def condition_rows(name: str, sections: list[str], study: Study, effort: str) -> list[dict]:
    """The ablation table's rows of one condition (module docstring)."""
    summary = {r["label"]: r for r in summarise(study.rows, study.labels, effort)}
    out = []
    for label in study.labels:
        rows = [r for r in study.rows if r["label"] == label]
        s = summary[label]
        out.append({"condition": name, "sections": "+".join(sections) or "none",
                    "label": label, "controller": rows[0]["controller"],
                    "samples": s["samples"], "failed": s["failed"],
                    "share_held": s["share_held"],
                    "median_convergence_time": _median([r["convergence_time"] for r in rows]),
                    "median_tv": _median([r["tv"] for r in rows]),
                    "median_effort": _median([r[f"effort_{effort}"] for r in rows]),
                    "median_max_abs_u": _median([r["max_abs_u"] for r in rows])})
    return out


def claims(rows: list[dict], names: list[str]) -> list[dict]:
    """Per condition and claim: the proposed controller's median against the best other's;
    the claim holds when the proposed one's is finite and strictly smaller. Empty when no
    controller is of type ``proposed``."""
    out = []
    for name in names:
        group = [r for r in rows if r["condition"] == name]
        mine = [r for r in group if r["controller"] == "proposed"]
        others = [r for r in group if r["controller"] != "proposed"]
        if not mine or not others:
            continue
        for cid, text, column in CLAIMS:
            best = min(others, key=lambda r: r[column])
            value = min(r[column] for r in mine)
            out.append({"condition": name, "claim": cid, "statement": text, "proposed": value,
                        "best_other": best[column], "best_other_label": best["label"],
                        "holds": bool(math.isfinite(value) and value < best[column])})
    return out


def run_ablation(experiment, data: dict, executor="process", workers=None, scheduler=None,
                 chunk_size=None, progress=None, study=None, run_condition=None) -> Ablation:
    """Run every condition of ``experiment.ablation`` (module docstring).

    Parameters
    ----------
    experiment : Experiment
        The validated config, with ``ablation:``.
    data : dict
        Its document (after ``--set``).
    executor, workers, scheduler, chunk_size
        As for :func:`ffntsm_cli.app.robustness.run_study`.
    progress : callable, optional
        ``progress(condition_name, fraction)``.
    study : Study, optional
        The file's own Monte Carlo study, already run: reused for the condition that keeps
        every section when it has the same number of samples.
    run_condition : callable, optional
        ``run_condition(experiment, kept, samples, doc) -> Study``: how a condition runs (the
        n-joint study, :mod:`ffntsm_cli.app.joint_ablation`); default the one-joint study on
        ``executor``.

    Returns
    -------
    Ablation
    """
    start = time.perf_counter()
    fields = {n: getattr(experiment, n) for n in type(experiment).model_fields}
    spec = experiment.ablation
    default = (spec.samples or (experiment.uncertainty.samples if experiment.uncertainty
                                else DEFAULT_SAMPLES))
    every = present_sections(fields)
    conditions = conditions_of(spec, fields)
    ab = Ablation([condition_name(c) for c in conditions], {}, {})
    for cond in conditions:
        name, kept = condition_name(cond), kept_sections(cond, fields)
        doc = condition_doc(data, kept)
        if "uncertainty" in kept:
            doc["uncertainty"] = {**doc["uncertainty"], "samples": default}
        exp_c = validate_data(doc, Source(f"ablation condition {name}", {}, {}))
        bar = (lambda done, n, name=name: progress(name, done / n)) if progress else None
        if (study is not None and sorted(kept) == sorted(every)
                and study.samples == default):
            run = study
        elif run_condition is not None:
            run = run_condition(exp_c, kept, default, doc)
        elif "uncertainty" in kept:
            planned = plan_study(exp_c, doc, chunk_size)
            planned.grid = None  # the ablation's tables need no envelope of e1
            run = run_study(planned, exp_c, executor, workers, scheduler, bar)
        else:
            n = default if _noisy(exp_c) else 1
            run = run_study(_repeated(exp_c, doc, n), exp_c, executor, workers, scheduler, bar)
        ab.sections[name], ab.samples[name] = kept, run.samples
        ab.rows += condition_rows(name, kept, run, experiment.metrics.effort)
    ab.claims = claims(ab.rows, ab.names)
    ab.info = {"conditions": {n: {"sections": ab.sections[n], "samples": ab.samples[n]}
                              for n in ab.names},
               "wall_time_s": round(time.perf_counter() - start, 3)}
    return ab
