"""The figures of a Monte Carlo study: what they show, computed here; drawn by
:mod:`ffntsm_cli.report.study_plots`.

The computation is kept apart from the plotting (python-control's model): :func:`spread`
and :func:`ecdf` are pure functions of the rows of ``robustness.csv``,
:mod:`ffntsm_cli.app.robustness_envelope` gives the envelope, and
:func:`write_study_figures` hands their results to the plotting functions. The kinds, under
``uncertainty.figures`` (default: all three; ``{}``: none):

- ``box``: convergence time and TV per controller, box plots, one panel each;
- ``envelope``: the median and the p5-p95 band of ``|e1(t)|`` over the samples, one panel per
  controller, log axis, with the band ``metrics.threshold``;
- ``cdf``: the empirical CDF of the convergence time per controller, with each controller's
  nominal bound ``t_max`` marked where it has one.

A sample that failed (or is invalid) is not plotted; each panel's labels count it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ffntsm_cli.app.robustness_envelope import COLUMNS, envelope_rows
from ffntsm_cli.model import registry
from ffntsm_cli.report.tables import write_csv


def spread(rows: list[dict], label: str, metric: str) -> dict:
    """The values of one metric of one controller, and what is left out.

    Parameters
    ----------
    rows : list of dict
        The rows of robustness.csv.
    label : str
        The controller.
    metric : str
        A column of metrics.csv (``convergence_time``, ``tv``).

    Returns
    -------
    dict
        ``values`` (the finite values of the ``ok`` rows, in sample order), ``samples`` (the
        controller's rows), ``failed`` (rows that failed while running), ``invalid`` (samples
        that could not run) and ``missing`` (``ok`` rows without a finite value: for the
        convergence time, a run whose ``|e1|`` never entered the band).
    """
    mine = [r for r in rows if r["label"] == label]
    ok = [r for r in mine if r["status"] == "ok"]
    x = np.array([float(r[metric]) for r in ok], dtype=float)
    good = x[np.isfinite(x)]
    invalid = sum(1 for r in mine if r["status"] == "invalid")
    return {"values": good, "samples": len(mine), "failed": len(mine) - len(ok) - invalid,
            "invalid": invalid, "missing": len(ok) - good.size}


def ecdf(values: np.ndarray, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The empirical CDF of ``values`` as a share of all ``samples``.

    ``F(t) = #{k : x_k <= t} / samples``: the share of the controller's samples that have
    converged by ``t``. A sample without a value (failed, never in the band) never counts,
    so ``F`` ends at ``len(values) / samples``, and ``F(t_max)`` is robustness_summary.csv's
    ``share_within_bound``.

    Returns
    -------
    (x, F) : tuple of ndarray
        The sorted values and ``F`` just after each (``F[i] = (i + 1) / samples``; equal
        values keep their own steps). Drawn as a step plot ``where="post"`` from ``(x[0], 0)``.
    """
    x = np.sort(np.asarray(values, dtype=float))
    return x, np.arange(1, x.size + 1) / max(samples, 1)


#: The longest line of a box's tick label: the note's parts go on the next line beyond it, so
#: that neighbouring labels do not run into each other.
TICK_WIDTH = 20


def _note(s: dict, missing: str = "", n: int | None = None, width: int | None = None) -> str:
    """``n = <plotted>, <k> failed, <j> invalid, <m> <missing>`` (the parts that are not 0),
    on lines of at most ``width`` characters where a part fits (one line: no ``width``)."""
    parts = [f"n = {s['values'].size if n is None else n}"]
    parts += [f"{s[k]} {k}" for k in ("failed", "invalid") if s[k]]
    if s["missing"] and missing:
        parts.append(f"{s['missing']} {missing}")
    lines = [parts[0]]
    for part in parts[1:]:
        if width is not None and len(lines[-1]) + 2 + len(part) > width:
            lines.append(part)
        else:
            lines[-1] += f", {part}"
    return "\n".join(lines)


def write_study_figures(tmp: Path, experiment, study) -> list[str]:
    """Write the figures of ``uncertainty.figures`` (and, with the envelope,
    ``robustness_envelope.csv``) into the staged run directory.

    Parameters
    ----------
    tmp : Path
        The staged run directory.
    experiment : Experiment
        The validated config (``output.dpi`` and ``output.format`` apply).
    study : Study
        After :func:`~ffntsm_cli.app.robustness.run_study`.

    Returns
    -------
    list of str
        The files written, relative to ``tmp``.
    """
    from ffntsm_cli.report import study_plots
    from ffntsm_cli.report.figures import save_for
    from ffntsm_cli.report.style import figure_style

    written = []
    if study.envelope is not None:
        write_csv(tmp / "robustness_envelope.csv", list(COLUMNS),
                  envelope_rows(study.grid, study.envelope))
        written.append("robustness_envelope.csv")
    figures, output = experiment.uncertainty.figures, experiment.output
    if not figures:
        return written
    units = registry.create(registry.PLANTS, experiment.plant).units
    labels = study.labels
    (tmp / "figures").mkdir(exist_ok=True)
    for kind, fname in figures.items():
        with figure_style():
            if kind == "box":
                panels = []
                for metric, missing in (("convergence_time", "never in band"), ("tv", "")):
                    per = [spread(study.rows, lab, metric) for lab in labels]
                    panels.append([(lab, s["values"], _note(s, missing, width=TICK_WIDTH))
                                   for lab, s in zip(labels, per, strict=True)])
                fig = study_plots.box_figure(panels, units[2], dpi=output.dpi)
            elif kind == "cdf":
                curves = []
                for lab, summary in zip(labels, study.summary, strict=True):
                    s = spread(study.rows, lab, "convergence_time")
                    t_max = float(summary["t_max"])
                    curves.append((lab, *ecdf(s["values"], s["samples"]),
                                   t_max if math.isfinite(t_max) else None))
                fig = study_plots.cdf_figure(curves, dpi=output.dpi)
            else:  # envelope
                if study.envelope is None:
                    continue
                notes = {lab: _note(spread(study.rows, lab, "tv"), n=study.envelope[lab]["n"])
                         for lab in labels}
                joints = getattr(experiment, "joints", None)  # n joints: the norm |e|
                ylabel = (f"$|e|$ ({experiment.metrics.norm}, {units[0]})"
                          if joints and len(joints) > 1 else None)
                fig = study_plots.envelope_figure(study.grid, study.envelope, notes,
                                                  experiment.metrics.threshold, units[0],
                                                  dpi=output.dpi, ylabel=ylabel)
            written += [f"figures/{n}" for n in save_for(fig, tmp / "figures", fname, output)]
    return written
