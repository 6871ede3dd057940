"""The rows of metrics.csv: one per controller run, from its record or the engine's summary.

Used by ``ffntsm run`` (:mod:`ffntsm_cli.app.runner`, which re-exports them), the batches of
sweeps and of Monte Carlo studies (:mod:`ffntsm_cli.app.batches`).
"""

from __future__ import annotations

import math

from ffntsm_cli.model.chattering import CHATTER_NAMES, applied_input, chatter_metrics
from ffntsm_cli.model.metrics import METRIC_COLUMNS, compute_metrics


def metric_columns(metrics) -> list[str]:
    """The columns of metrics.csv for a ``metrics:`` section: :data:`METRIC_COLUMNS`, with
    the chattering columns before ``note`` and ``error`` when ``metrics.chattering`` is on."""
    if not metrics.chatter:
        return list(METRIC_COLUMNS)
    at = METRIC_COLUMNS.index("note")
    return [*METRIC_COLUMNS[:at], *CHATTER_NAMES, *METRIC_COLUMNS[at:]]


def chatter_row(experiment, tr) -> dict:
    """The chattering columns of one record (:func:`~ffntsm_cli.model.chattering.
    chatter_metrics` on :func:`applied_input`, the samples of TV and effort)."""
    m, a = experiment.metrics, experiment.actuator
    limit = None if a is None or a.limit is None else float(a.limit)
    return chatter_metrics(tr.t, applied_input(tr), tr.dt, cutoff_hz=m.cutoff_hz, limit=limit,
                           sample_step=m.sample_step, window=m.window)


def metric_rows(experiment, controllers, trajs, failures) -> list[dict]:
    """One metrics row per controller (failed ones carry the error and NaN metrics), with
    the chattering columns when ``metrics.chattering`` is on."""
    m = experiment.metrics
    rows = []
    for ctrl in controllers:
        label = ctrl.params.label
        if label not in trajs:
            rows.append(metric_row(ctrl, error=failures[label]))
            if m.chatter:
                rows[-1].update(dict.fromkeys(CHATTER_NAMES, math.nan))
            continue
        tr = trajs[label]
        metrics = compute_metrics(tr.t, tr.column("e1"), tr.column("u"), tr.dt,
                                  threshold=m.threshold, mode=m.mode,
                                  sample_step=m.sample_step, window=m.window)
        if m.chatter:
            metrics.update(chatter_row(experiment, tr))
        rows.append(metric_row(ctrl, metrics))
    return rows


def metric_row(controller, metrics: dict | None = None, error=None) -> dict:
    """One row of metrics.csv.

    Parameters
    ----------
    controller : Controller
        Gives the label, type, source, note and the bound (``t_max``, ``bound_formula``).
    metrics : dict, optional
        The run's metrics (:func:`~ffntsm_cli.model.metrics.compute_metrics` on its record, or
        :meth:`ffntsm_cli.engine.simulate.Summary.metrics`).
    error : Exception, optional
        Why the run failed: the row then has status ``failed``, NaN metrics and the error.

    Returns
    -------
    dict
    """
    p = controller.params
    bound = controller.bound()
    row = {"label": p.label, "controller": p.type, "source": p.source, "note": p.note,
           "t_max": bound.t_max if bound is not None else math.nan,
           "bound_formula": bound.formula if bound is not None else ""}
    if error is None:
        row.update(metrics)
        row["status"] = "ok"
    else:
        row.update({c: math.nan for c in METRIC_COLUMNS
                    if c not in row and c not in ("status", "error")})
        row["status"] = "failed"
        row["error"] = str(error)
    return row
