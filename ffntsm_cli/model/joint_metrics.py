"""The metrics of an n-joint response, per joint, per input and for the whole plant (issue 13).

Each joint's metrics are those of one joint (:func:`ffntsm_cli.model.metrics.compute_metrics`)
on its own ``e1_i`` and input ``u_i``. The whole plant's row (the columns of one joint's
``metrics.csv``) is:

* ``convergence_time``, ``first_entry_time``, ``last_exit_time``: of the norm
  ``|e| = sqrt(sum_i e1_i^2)`` (``norm: euclidean``) or ``max_i |e1_i|`` (``norm: max``) into
  ``|e| <= threshold`` when one threshold is given; with one threshold per joint, the last
  joint's time (NaN when any joint never converges);
* ``tv``, ``effort_l2_samples``, ``effort_l2_integral``: TV (41) and effort summed over the
  inputs; ``max_abs_u``: the largest ``|u_i|``;
* ``steady_rms_e1``, ``steady_max_e1``, ``iae``, ``ise``, ``itae``: of ``|e|``.

The per-joint columns follow (:func:`joint_metric_columns`): ``<metric>_<joint>`` for the
error metrics and the bound, ``<metric>_<input>`` for the input metrics.
"""

from __future__ import annotations

import math

import numpy as np

from ffntsm_cli.model.metrics import (
    CONVERGENCE_METRICS,
    METRIC_NAMES,
    compute_metrics,
    convergence_time,
    integral_errors,
    steady_state,
)

#: The metrics of one joint's error (named ``<metric>_<joint>``).
ERROR_METRICS = ("convergence_time", "first_entry_time", "last_exit_time", "t_max",
                 "steady_rms_e1", "steady_max_e1", "iae", "ise", "itae")
#: The metrics of one input (named ``<metric>_<input>``).
INPUT_METRICS = ("tv", "effort_l2_samples", "effort_l2_integral", "max_abs_u")
#: Summed over the inputs in the whole plant's row.
SUMMED = ("tv", "effort_l2_samples", "effort_l2_integral")


def input_names(n: int) -> tuple[str, ...]:
    """``u1 .. un``."""
    return tuple(f"u{i + 1}" for i in range(n))


def joint_metric_columns(joints, inputs=None) -> list[str]:
    """The per-joint and per-input columns, after one joint's columns."""
    inputs = input_names(len(joints)) if inputs is None else inputs
    return ([f"{m}_{j}" for j in joints for m in ERROR_METRICS]
            + [f"{m}_{u}" for u in inputs for m in INPUT_METRICS])


def error_norm(e1, norm: str = "euclidean"):
    """``|e|`` of every sample: ``e1`` of shape ``(K, n)``."""
    e1 = np.asarray(e1, dtype=float)
    if norm == "euclidean":
        return np.sqrt(np.sum(e1 * e1, axis=1))
    if norm == "max":
        return np.max(np.abs(e1), axis=1)
    raise ValueError(f"unknown norm {norm!r}; use 'euclidean' or 'max'")


def joint_metrics(t, e1, u, dt: float, *, joints, thresholds, threshold_per_joint: bool,
                  norm: str, mode: str, sample_step=None, window=None) -> dict[str, float]:
    """Every metric of one n-joint trajectory.

    Parameters
    ----------
    t : ndarray, shape (K,)
    e1, u : ndarray, shape (K, n)
        Tracking errors and inputs.
    dt : float
        Spacing of the record.
    joints : sequence of str
    thresholds : sequence of float
        Each joint's band.
    threshold_per_joint : bool
        True when the bands were given per joint: the whole plant's convergence is then the
        last joint's; else that of ``|e|`` into ``thresholds[0]``.
    norm : {"euclidean", "max"}
    mode, sample_step, window
        As :func:`~ffntsm_cli.model.metrics.compute_metrics`.

    Returns
    -------
    dict
        The whole plant's metrics under :data:`~ffntsm_cli.model.metrics.METRIC_NAMES`, then
        the columns of :func:`joint_metric_columns` (``t_max_<joint>`` excluded).
    """
    n = len(joints)
    inputs = input_names(n)
    each = [compute_metrics(t, e1[:, i], u[:, i], dt, threshold=thresholds[i], mode=mode,
                            sample_step=sample_step, window=window) for i in range(n)]
    out: dict[str, float] = {}
    norm_e = error_norm(e1, norm)
    for m in CONVERGENCE_METRICS:
        which = mode if m.name == "convergence_time" else m.name.removesuffix("_time")
        if threshold_per_joint:
            times = [d[m.name] for d in each]
            out[m.name] = math.nan if any(math.isnan(x) for x in times) else max(times)
        else:
            out[m.name] = convergence_time(t, norm_e, thresholds[0], which)
    for name in SUMMED:
        out[name] = float(sum(d[name] for d in each))
    out["max_abs_u"] = float(max(d["max_abs_u"] for d in each))
    out.update(steady_state(t, norm_e, out["convergence_time"]))
    out.update(integral_errors(t, norm_e))
    row = {name: out[name] for name in METRIC_NAMES}
    for j, d in zip(joints, each, strict=True):
        row.update({f"{m}_{j}": d[m] for m in ERROR_METRICS if m != "t_max"})
    for name, d in zip(inputs, each, strict=True):
        row.update({f"{m}_{name}": d[m] for m in INPUT_METRICS})
    return row
