"""The fixed-time evidence on plants of n > 1 joints (``evidence:`` of an n-joint file; issue 13).

Every controller is run from the same ``evidence.n`` initial states ``x0 = r u``: ``u``
uniform on the unit sphere of R^(2n) (positions and rates of every joint; a normal vector
normalised), ``r`` log-uniform over ``[r_min, r_max]``, both from
``numpy.random.default_rng(seed)``; a state outside the plant's valid region is redrawn and
the redraws are counted. The **settling time** is the first sample ``t_k = k dt`` at which
every joint is inside the band, ``|e1_i| <= threshold`` and ``|e2_i| <= threshold2``, within
the horizon ``t_max``.

With ``simulation.integrator: adaptive`` (as the one-joint evidence,
:mod:`ffntsm_cli.app.evidence`) every trajectory runs on the n-joint adaptive integrator
(:func:`~ffntsm_cli.engine.adaptive.joints.joint_settling_batch`: ``simulation.rtol``,
``atol``, ``max_step``, the law at every stage) until its first entry into the band, located
between steps on the dense output (not resolved to ``dt``), or ``t_max``; a failure is a
status with its reason. Otherwise the
compiled n-joint engine (:func:`~ffntsm_cli.engine.joint_kernels.simulate_joints_compiled`)
with the config's ``simulation.integrator`` (RK4 or Euler) and ``dt``, the control sampled at
``k dt`` and held, each trajectory's record scanned for its settling time (resolved to ``dt``),
in chunks of at most :data:`~ffntsm_cli.app.batches.RECORD_BYTES` of record. Sampled-data
control is unstable at large states (the fixed-time laws' gains grow with the error), so
``r_max`` must be chosen where the fixed step is stable: a trajectory that fails (leaves the
valid region, blows up) is counted with its reason, never dropped.

Each controller is compared with its overall bound, the largest of its joints' bounds (each
from that joint's gains; exact model, ``|d_i|`` below joint i's switching gain).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ffntsm_cli.app.batches import RECORD_BYTES
from ffntsm_cli.app.evidence import verdict
from ffntsm_cli.app.joint_sweep import RECORD_COLUMNS
from ffntsm_cli.engine.adaptive import HORIZON, SETTLED
from ffntsm_cli.engine.adaptive.joints import JointBand, joint_settling_batch
from ffntsm_cli.engine.joint_kernels import simulate_joints_compiled
from ffntsm_cli.model.errors import ConfigError, SimulationError

#: Rounds of redrawing states outside the valid region before giving up.
MAX_ROUNDS = 100


@dataclass
class Outcome:
    """One controller's batch, as the one-joint evidence's figure reads it.

    Attributes
    ----------
    t_settle : ndarray, shape (N,)
        Settling times (NaN where none).
    status : ndarray of str
        ``settled``, ``horizon`` (not settled by ``t_max``) or ``failed``.
    closest : ndarray, shape (N,)
        The smallest ``max_i max(|e1_i| / threshold, |e2_i| / threshold2)`` over the run.
    reasons : list of str
        The faults of the failed trajectories.
    """

    t_settle: np.ndarray
    status: np.ndarray
    closest: np.ndarray
    reasons: list


@dataclass
class JointControllerEvidence:
    """A controller's evidence: its joint law (``vlaw``), the bound of its slowest joint
    (``bounds``: one :class:`~ffntsm_cli.model.bounds.common.Bound`, or none), that joint's
    one-joint controller (``controller``, for the panel title) and the :class:`Outcome`
    (``result``)."""

    vlaw: object
    controller: object
    bounds: list
    result: Outcome


def initial_states(cfg, plant):
    """The sample of ``cfg`` (module docstring) for ``plant``.

    Returns
    -------
    (r, x0, redrawn) : ndarray (N,), ndarray (N, 2n), int
        ``|x0|``, the states ``(q_1..q_n, q'_1..q'_n)`` and how many draws fell outside the
        valid region.

    Raises
    ------
    ConfigError
        When the valid region holds too few of the draws (``r_max`` far too large).
    """
    n, rng = plant.dof, np.random.default_rng(cfg.seed)
    lo, hi = math.log10(cfg.r_min), math.log10(cfg.r_max)
    rs, xs, redrawn = [], [], 0
    for _ in range(MAX_ROUNDS):
        need = cfg.n - sum(len(r) for r in rs)
        if need <= 0:
            break
        r = 10.0 ** rng.uniform(lo, hi, need)
        u = rng.standard_normal((need, 2 * n))
        x = r[:, None] * u / np.linalg.norm(u, axis=1)[:, None]
        inside = np.asarray(plant.inside(x[:, :n], x[:, n:]), dtype=bool)
        redrawn += int((~inside).sum())
        rs.append(r[inside])
        xs.append(x[inside])
    r, x0 = np.concatenate(rs), np.concatenate(xs)
    if len(r) < cfg.n:
        raise ConfigError(f"evidence: after {MAX_ROUNDS} rounds only {len(r)} of {cfg.n} "
                          f"initial states lie in the valid region {plant.valid_region}: "
                          f"lower evidence.r_max = {cfg.r_max:g}")
    return r, x0, redrawn


def settling(tr, cfg) -> tuple[np.ndarray, np.ndarray]:
    """Each trajectory's settling time (NaN where none) and closest approach to the band,
    from a record (``e1``, ``e2`` of shape ``(K, N, n)``)."""
    a = np.maximum(np.abs(tr.e1) / cfg.threshold, np.abs(tr.e2) / cfg.threshold2).max(axis=2)
    inside = a <= 1.0
    first = np.argmax(inside, axis=0)
    settled = inside.any(axis=0)
    return np.where(settled, tr.t[first], np.nan), a.min(axis=0)


def run_adaptive(experiment, built, vlaw, x0, progress=None) -> Outcome:
    """One controller from every state of ``x0`` on the adaptive integrator (module
    docstring): the band entry located on the dense output, a status per trajectory."""
    cfg, sim = experiment.evidence, experiment.simulation
    tick = None if progress is None else (lambda f: progress(vlaw.label, f))
    res = joint_settling_batch(built.plant, vlaw, built.references, built.disturbance, x0,
                               t_max=cfg.t_max, band=JointBand(cfg.threshold, cfg.threshold2),
                               rtol=sim.rtol, atol=sim.atol, max_step=sim.max_step,
                               progress=tick)
    failed = res.failed
    status = np.where(failed, "failed", res.status).astype(object)
    reasons = [why.split(" at t = ")[0] for why, bad in zip(res.reason, failed, strict=True)
               if bad]
    return Outcome(np.where(res.status == SETTLED, res.t_settle, np.nan), status,
                   res.closest, reasons)


def run_controller(experiment, built, vlaw, x0, progress=None) -> Outcome:
    """One controller from every state of ``x0``; a chunk with a failing trajectory is run
    again one trajectory at a time, so that only that trajectory is lost. With
    ``integrator: adaptive``: :func:`run_adaptive`."""
    if experiment.simulation.integrator == "adaptive":
        return run_adaptive(experiment, built, vlaw, x0, progress)
    cfg = experiment.evidence
    options = replace(experiment.simulation.options(), t_final=cfg.t_max)
    per = RECORD_COLUMNS * len(built.joints) * (options.steps // options.record_every + 1) * 8
    size = max(1, RECORD_BYTES // per)
    N = len(x0)
    t_settle, closest = np.full(N, np.nan), np.full(N, np.nan)
    failed, reasons = np.zeros(N, dtype=bool), []

    def run(states):
        return simulate_joints_compiled(built.plant, vlaw, built.references, states, options,
                                        built.disturbance)

    for lo in range(0, N, size):
        hi = min(N, lo + size)
        try:
            t_settle[lo:hi], closest[lo:hi] = settling(run(x0[lo:hi]), cfg)
        except SimulationError:
            for i in range(lo, hi):
                try:
                    t_settle[i:i + 1], closest[i:i + 1] = settling(run(x0[i]), cfg)
                except SimulationError as exc:
                    failed[i] = True
                    reasons.append(exc.reason if hasattr(exc, "reason") else str(exc))
        if progress is not None:
            progress(vlaw.label, hi / N)
    status = np.where(failed, "failed", np.where(np.isfinite(t_settle), SETTLED, HORIZON))
    return Outcome(t_settle, status.astype(object), closest, reasons)


def _slowest(vlaw):
    """The joint controller with the largest bound and that bound (None without one)."""
    best, ctrl = None, vlaw.controllers[0]
    for c in vlaw.controllers:
        try:
            b = c.bound()
        except ValueError:
            b = None
        if b is None:
            return c, None  # a joint without a bound: no overall bound
        if best is None or b.t_max > best.t_max:
            best, ctrl = b, c
    return ctrl, best


def collect(experiment, built, progress=None):
    """The fixed-time evidence of an n-joint experiment.

    Returns
    -------
    (r, x0, redrawn, evidence, rows) : tuple
        The sample (:func:`initial_states`), one :class:`JointControllerEvidence` per
        controller and the rows of ``evidence.csv`` (:func:`table_rows`).
    """
    r, x0, redrawn = initial_states(experiment.evidence, built.plant)
    out = []
    for vlaw in built.laws:
        ctrl, bound = _slowest(vlaw)
        out.append(JointControllerEvidence(vlaw, ctrl, [] if bound is None else [bound],
                                           run_controller(experiment, built, vlaw, x0,
                                                          progress)))
    return r, x0, redrawn, out, table_rows(experiment, r, x0, redrawn, out)


def table_rows(experiment, r, x0, redrawn, evidence) -> list[dict]:
    """One row of ``evidence.csv`` per controller: the worst settling time, where, and the
    overall bound (the columns of :data:`ffntsm_cli.report.joint_evidence.COLUMNS`)."""
    cfg, sim, rows = experiment.evidence, experiment.simulation, []
    for ev in evidence:
        res = ev.result
        settled, horizon = res.status == SETTLED, res.status == HORIZON
        failed = res.status == "failed"
        bound = ev.bounds[0] if ev.bounds else None
        row = {"label": ev.vlaw.label, "controller": ev.controller.params.type,
               "bound": f"{bound.formula}, the largest of the joints' bounds" if bound
               else "none", "t_max": bound.t_max if bound else math.nan,
               "n": int(res.status.size), "redrawn": redrawn, "settled": int(settled.sum()),
               "not_settled": int(horizon.sum()), "failed": int(failed.sum()),
               "failures": "; ".join(f"{k}: {c}" for k, c in zip(
                   *np.unique(res.reasons, return_counts=True), strict=True)) if res.reasons
               else "", "integrator": sim.integrator, "dt": sim.dt}
        if settled.any():
            i = int(np.nanargmax(np.where(settled, res.t_settle, np.nan)))
            row.update(worst_time=float(res.t_settle[i]), worst_r=float(r[i]),
                       worst_x0=" ".join(repr(float(v)) for v in x0[i]),
                       median_time=float(np.nanmedian(res.t_settle[settled])))
        else:
            row.update(worst_time=math.nan, worst_r=math.nan, worst_x0="",
                       median_time=math.nan)
        row["closest_not_settled"] = (float(np.median(res.closest[horizon])) if horizon.any()
                                      else math.nan)
        row["holds"] = bool(bound is not None and settled.all()
                            and row["worst_time"] <= bound.t_max)
        row["margin"] = row["t_max"] - row["worst_time"]
        row["verdict"] = verdict(row, cfg)
        rows.append(row)
    return rows
