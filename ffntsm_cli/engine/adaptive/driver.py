"""The entry points of the adaptive integrator.

:func:`integrate` runs a batch of a :class:`~ffntsm_cli.engine.adaptive.closed_loop.ClosedLoop`.
:func:`simulate_adaptive` is the engine's ``integrator: adaptive``: the record is on the
uniform grid ``k dt record_every`` (dense output), so the metrics, which assume uniform
samples, apply unchanged; on the sliding motion the recorded ``u`` is the equivalent control.
Any fault raises :class:`~ffntsm_cli.model.errors.SimulationError`. :func:`settling_batch` is what
the
fixed-time evidence uses: no record, a terminal event at the first entry into a band around the
origin of the tracking error (:class:`~ffntsm_cli.engine.adaptive.closed_loop.Band`, located on the
dense output between steps), and a status per trajectory instead of an exception.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.engine.adaptive.closed_loop import SETTLED, Band, BatchResult, ClosedLoop
from ffntsm_cli.engine.adaptive.schemes import _rate
from ffntsm_cli.engine.adaptive.stepper import (
    _Active,
    _advance,
    _initial_step,
    _Options,
    _Outcome,
    _store,
)
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.results import SIGNALS, Trajectory
from ffntsm_cli.model.budgets import ADAPTIVE_MAX_STEPS
from ffntsm_cli.model.errors import FfntsmError, SimulationError

#: Default budget of step attempts per trajectory.
MAX_STEPS = ADAPTIVE_MAX_STEPS
#: The engine of ``method = "adaptive"`` (part of its trajectories' ``info``).
ADAPTIVE_ENGINE = {"engine": "numpy",
                   "engine_note": "integrator: adaptive runs on numpy only (it has no kernel)"}


def integrate(loop: ClosedLoop, y0, t_end: float, *, rtol: float = 1e-6, atol: float = 1e-9,
              max_step: float | None = None, band: Band | None = None,
              sample_dt: float | None = None, grid: tuple[float, int] | None = None,
              max_steps: int = MAX_STEPS, method: str = "auto", sliding: bool = True,
              first_step: float | None = None, progress=None):
    """Integrate a batch of trajectories with error control, each with its own step.

    Parameters
    ----------
    loop : ClosedLoop
        The right-hand side.
    y0 : ndarray, shape (m, N)
        Initial states.
    t_end : float
        Horizon, s.
    rtol, atol : float
        Relative and absolute tolerances, ``> 0``.
    max_step : float, optional
        Largest step, s.
    band : Band, optional
        Stop each trajectory at its first entry into the band (a terminal event located on the
        dense output: probed at four points of every step, then bisected).
    sample_dt : float, optional
        Hold the control over ``[k sample_dt, (k+1) sample_dt)`` (sampled-data); default: the
        law is evaluated at every stage.
    grid : (float, int), optional
        ``(spacing, count)``: record the signals of :data:`ffntsm_cli.engine.results.RECORDED` at
        ``k spacing``, ``k = 0 .. count - 1`` (all inside the horizon), by dense output.
    max_steps : int
        Budget of step attempts per trajectory.
    method : {"auto", "dp5", "ros3"}
        ``auto`` starts every trajectory with Dormand-Prince 5(4) and moves it to ROS3 while
        DOPRI5's stiffness test fires (:func:`ffntsm_cli.engine.adaptive.stepper._switch`); the
        others
        force one method.
    sliding : bool
        Follow the sliding motion on ``s = 0`` once a trajectory chatters across the surface
        and Filippov's condition holds (:mod:`ffntsm_cli.engine.adaptive.stepper`); needs
        ``controller.surface`` and a second-order plant, and is off with ``sample_dt``.
    first_step : float, optional
        The first step (default: Hairer's estimate from the rate and its change).
    progress : callable, optional
        ``progress(fraction)`` now and then (the least advanced trajectory's time).

    Returns
    -------
    (BatchResult, dict or None)
        The outcome of each trajectory, and the record (arrays of shape ``(count, N)``; a
        trajectory's samples after its failure are NaN) when ``grid`` is given.
    """
    if method not in ("auto", "dp5", "ros3"):
        raise ValueError(f"unknown method {method!r}; use auto, dp5 or ros3")
    y0 = np.array(y0, dtype=float, ndmin=2)
    m, n = y0.shape
    out = _Outcome(loop, n, m)
    opt = _Options(t_end, rtol, atol, max_step, band, sample_dt, None, 0.0, 0, max_steps,
                   method, sliding and sample_dt is None and loop.can_slide)
    if grid is not None:
        opt.grid_dt, opt.n_grid = grid
        opt.record = {name: np.full((opt.n_grid, n, *loop.record_tail), np.nan)
                      for name in SIGNALS}
        opt.record["t"] = np.arange(opt.n_grid) * opt.grid_dt
    record = opt.record
    with np.errstate(all="ignore"):
        t0 = np.zeros(n)
        u0 = None if sample_dt is None else np.array(loop.law(t0, y0)[0], dtype=float)
        w = _Active(idx=np.arange(n), t=t0, h=np.zeros(n), y=y0.copy(),
                    f=_rate(loop, t0, y0, u0), stiff=np.full(n, method == "ros3"),
                    count=np.zeros(n, dtype=np.int64), calm=np.zeros(n, dtype=np.int64),
                    rej=np.zeros(n, dtype=bool),
                    grid=np.zeros(n, dtype=np.int64), k=np.zeros(n, dtype=np.int64), u=u0,
                    slide=np.zeros(n, dtype=bool), rest=np.zeros(n, dtype=bool),
                    score=np.zeros((*loop.record_tail, n)), sign=np.zeros((*loop.record_tail, n)),
                    joint=np.zeros((loop.n, n), dtype=np.int8) if loop.record_tail else None)
        # the initial state: a fault, an entry at t = 0, the first grid sample
        code = loop.fault(w.y, w.t)
        done = code != ""
        for key in set(code[done]):
            out.finish(w, code == key, key, w.t, w.y)
        if band is not None:
            out.approach(w.idx, band.ratio(*loop.errors(w.t, w.y)))
            inside = ~done & band.inside(*loop.errors(w.t, w.y))
            out.finish(w, inside, SETTLED, w.t, w.y, settle=True)
            done |= inside
        w.keep(~done)
        if record is not None and w.size:
            _store(record, 0, w.idx, loop.observe(w.t, w.y, w.u))
            w.grid[:] = 1
        w.h = (_initial_step(loop, w, rtol, atol, max_step, t_end) if first_step is None
               else np.full(w.size, float(first_step)))
        last_report = -1.0
        while w.size:
            _advance(loop, w, out, opt)
            if progress is not None and w.size:
                frac = float(w.t.min()) / t_end
                if frac - last_report >= 0.01:
                    progress(frac)
                    last_report = frac
    if progress is not None:
        progress(1.0)
    return out.result(), record


def _initial(plant, x0):
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.shape[1] != 2:
        raise ValueError(f"x0 must have shape (N, 2), got {x0.shape}")
    return x0[:, :1].T.copy() if plant.first_order else x0.T.copy()


def simulate_adaptive(plant, controller, reference, disturbance, x0,
                      options: SimulationOptions, *, progress=None,
                      parameters=None) -> Trajectory:
    """The engine's ``method = "adaptive"``: Dormand-Prince 5(4) with error control.

    Parameters
    ----------
    plant, controller, reference, disturbance, x0
        As :func:`ffntsm_cli.engine.simulate.simulate` (``x0`` of shape ``(2,)`` or ``(N, 2)``;
        each trajectory of a batch gets its own steps).
    options : SimulationOptions
        What this integrator uses of it:

        * ``dt``: the spacing of the recorded grid (times ``record_every``) and, with
          ``control_update = "sampled"``, the sampling period of the control (the law held
          over each ``[k dt, (k+1) dt)``; ``"continuous"``: evaluated at every stage). It does
          not limit the steps.
        * ``t_final``: the horizon, rounded to a whole number of ``dt`` (as the fixed-step
          engine does).
        * ``rtol``, ``atol``, ``max_step``, ``max_steps``, ``sliding``: the tolerances of the
          local error, the largest step, the budget of step attempts per trajectory, and
          whether to follow the sliding motion on ``s = 0`` where the law chatters
          (:mod:`ffntsm_cli.engine.adaptive.stepper`).
        * ``record_every``: the record is on the grid ``k dt record_every`` (dense output), so
          the metrics' uniform-spacing assumption holds.
        * ``record`` must be True: the adaptive integrator always records (no summary mode).
    progress : callable, optional
        ``progress(fraction)`` now and then.
    parameters : ParameterBlock, optional
        The parameters of the law and the plant, the same row for every trajectory
        (:class:`ClosedLoop`); default: the plugins' own.

    Returns
    -------
    Trajectory
        ``info`` holds the integrator, the tolerances and the accepted and rejected steps.

    Raises
    ------
    SimulationError
        At the earliest fault of the batch: NaN/Inf, blow-up, leaving the valid region, a
        vanishing ``b``, step-size underflow ("unstable or non-finite step") or an exhausted
        step budget.
    """
    o = options
    record, dt, record_every, rtol, atol = o.record, o.dt, o.record_every, o.rtol, o.atol
    max_step = o.max_step
    if not record:
        raise FfntsmError("integrator 'adaptive' always records: record=False is not supported")
    y0 = _initial(plant, x0)
    label = controller.label
    n = o.steps
    n_rec = n // record_every + 1
    loop = ClosedLoop(plant, controller, reference, disturbance, parameters)
    res, rec = integrate(loop, y0, n * dt, rtol=rtol, atol=atol, max_step=max_step,
                         sample_dt=dt if o.control_update == "sampled" else None,
                         grid=(dt * record_every, n_rec), max_steps=o.max_steps,
                         sliding=o.sliding, progress=progress)
    failed = np.flatnonzero(res.failed)
    if failed.size:
        i = int(failed[np.argmin(res.t_end[failed])])
        where = f" (trajectory {i})" if y0.shape[1] > 1 else ""
        raise SimulationError(label, res.t_end[i], tuple(res.x_end[i]),
                              loop.failure(res.status[i]) + where)
    t_rec = rec.pop("t")
    return Trajectory(label=label, t=t_rec, x1d=np.asarray(reference(t_rec)[0], dtype=float),
                      dt=dt * record_every,
                      info={**ADAPTIVE_ENGINE, "integrator": "adaptive", "rtol": rtol,
                            "atol": atol, "max_step": max_step, "steps": res.steps,
                            "rejected": res.rejected, "sliding_steps": res.sliding_steps},
                      **rec)


def settling_batch(plant, controller, reference, disturbance, x0, *, t_max: float, band: Band,
                   rtol: float = 1e-6, atol: float = 1e-9, max_step: float | None = None,
                   max_steps: int = MAX_STEPS, sliding: bool = True,
                   progress=None) -> BatchResult:
    """Settling instants of a batch of initial states, a status per trajectory.

    Each trajectory is integrated with the law evaluated at every stage until its first entry
    into ``band`` (a terminal event located on the dense output) or ``t_max``.

    Parameters
    ----------
    plant, controller, reference, disturbance
        As :func:`ffntsm_cli.engine.simulate.simulate`.
    x0 : array_like, shape (N, 2)
        Initial states.
    t_max : float
        Horizon, s: a trajectory still outside the band then has status ``"horizon"``.
    band : Band
        The settling band.
    rtol, atol, max_step, max_steps, sliding
        As :func:`integrate`.
    progress : callable, optional
        ``progress(fraction)`` now and then.

    Returns
    -------
    BatchResult
        Failures are statuses (:data:`~ffntsm_cli.engine.adaptive.closed_loop.FAILURES`), never
        exceptions.
    """
    loop = ClosedLoop(plant, controller, reference, disturbance)
    res, _ = integrate(loop, _initial(plant, x0), t_max, rtol=rtol, atol=atol,
                       max_step=max_step, band=band, max_steps=max_steps, sliding=sliding,
                       progress=progress)
    return res
