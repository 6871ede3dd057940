"""Integration of the closed loop over a batch of initial states: :func:`simulate`.

The closed loop is ``x1' = x2, x2' = f(x) + b(x) u + d(t, x)`` with ``u`` from a controller (or
``x1' = f + b u + d`` for a first-order plant; :mod:`ffntsm_cli.engine.steps` explains how one
engine serves both). With ``control_update = "sampled"`` (sampled-data, the default) ``u`` is
computed at each sample instant ``t_k = k dt`` and held over ``[t_k, t_k + dt)``; with
``"continuous"`` it is re-evaluated at every stage. Every step is checked: a non-finite state
or input, a state outside the plant's valid region, or a vanishing input gain stops the run
with a :class:`~ffntsm_cli.model.errors.SimulationError` naming the controller, the time and
the state (or, without a record, marks that trajectory failed and goes on with the others).

:data:`METHODS` maps ``options.method`` to its driver: the error-controlled ``adaptive``
(:mod:`ffntsm_cli.engine.adaptive`) or the fixed-step ``rk4`` and ``euler``, which run one loop
(:func:`ffntsm_cli.engine.loop.run`, made of the steps of :mod:`ffntsm_cli.engine.steps` and
the plugin's law and plant functions) in one of two ways:

* the compiled kernel (:mod:`ffntsm_cli.engine.kernels`), one trajectory at a time in machine
  code, on every core: used when the controller, the plant and the disturbance all have a pure
  form and numba is installed;
* the numpy loop, one step at a time over the whole batch: for plugins without a pure form,
  without numba (``FFNTSM_ENGINE=numpy`` forces it), and for runs so small that loading numba
  would cost more than it saves (:data:`KERNEL_MIN_WORK`).

Both give the same numbers to rounding (``tests/test_kernels.py``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ffntsm_cli.engine import steps
from ffntsm_cli.engine.kernel_choice import KERNEL_MIN_WORK, kernel_for
from ffntsm_cli.engine.loop import NOUT, OUT_FIELDS
from ffntsm_cli.engine.numpy_driver import reason, run_numpy
from ffntsm_cli.engine.options import ENGINES, SimulationOptions
from ffntsm_cli.engine.parameters import (
    ParameterBlock,
    constants_of,
    controller_state,
    discrete_state,
)
from ffntsm_cli.engine.realistic import control_args, estimator_functions, sensor_args
from ffntsm_cli.engine.results import RECORDED, SIGNALS, Summary, Trajectory
from ffntsm_cli.engine.steps import (
    ABORTED,
    B_MIN,
    BLOWUP,
    OK,
    scheme_code,
)
from ffntsm_cli.model.errors import FfntsmError, SimulationError

__all__ = ["B_MIN", "BLOWUP", "ENGINES", "KERNEL_MIN_WORK", "METHODS", "RECORDED", "ParameterBlock",
           "SimulationOptions", "Summary", "Trajectory", "constants_of", "simulate"]



def simulate(plant, controller, reference, disturbance, x0, options: SimulationOptions, *,
             progress=None, parameters: ParameterBlock | None = None, model=None,
             trajectories=None, sensor_seeds=None):
    """Integrate the closed loop from a batch of initial states.

    Parameters
    ----------
    plant : Plant
        Provides ``fb(x1, x2)`` and ``valid(x1, x2)`` (a plant with ``first_order = True``:
        ``rate(t, x1)``), and :meth:`~ffntsm_cli.model.plants.base.Plant.kernel` for the kernel.
    controller : Controller
        Provides ``control(ControlInput) -> (u, s)`` and, for the kernel, ``kernel()``.
    reference : Reference
        ``x1d(t)`` with exact derivatives.
    disturbance : callable
        ``d(t, x1, x2)``, vectorised (a :class:`~ffntsm_cli.model.signals.Disturbance` also
        gives the kernel its printed expression). A reference or disturbance with named
        constants (``names``, ``values``: :mod:`ffntsm_cli.model.signals`) is called as
        ``d(t, x1, x2, *w)`` with each trajectory's values ``w`` (the block's
        :attr:`~ffntsm_cli.engine.parameters.ParameterBlock.expression`, by default the
        file's); the two must name the same constants when both have some.
    x0 : array_like, shape (2,) or (N, 2)
        Initial states.
    options : SimulationOptions
        Integration (step, horizon, method of :data:`METHODS`, control update, tolerances),
        recording, the metrics of a run without a record, and the engine
        (:class:`~ffntsm_cli.engine.options.SimulationOptions`).
    progress : callable, optional
        Called as ``progress(fraction)`` now and then.
    parameters : ParameterBlock, optional
        Per-trajectory parameters of the law and the plant (one row per initial state;
        :mod:`ffntsm_cli.engine.parameters`), and of ``model``. Default: every row the
        plugins' own.
    model : Plant, optional
        The controller's nominal model: the law gets its ``f^, b^`` while the plant is
        integrated with its own ``f, b`` (:func:`ffntsm_cli.engine.steps.point`). A plant of
        the same order as ``plant``. Default (None, or ``plant`` itself): the law sees the
        plant, and the loop is the one without a model.
    trajectories : array_like of int, shape (N,), optional
        Each trajectory's index in the run, which numbers its sensor noise
        (:func:`ffntsm_cli.engine.realistic.measure`); default ``0..N-1``.
    sensor_seeds : array_like of int, shape (N,), optional
        Each trajectory's sensor noise seed (a study of ``sensor.seed``); default
        ``options.sensor_seed`` for every one. The noise of trajectory ``i`` at sample ``m``
        and channel ``c`` is the draw ``(sensor_seeds[i], trajectories[i], m, c)``.

    Returns
    -------
    Trajectory or Summary
        A :class:`Trajectory` with ``options.record``, else a :class:`Summary`.

    Raises
    ------
    SimulationError
        With a record: on NaN/Inf, blow-up, leaving the valid region or ``|b| < B_MIN``, at the
        earliest fault of the batch (a reference that is not finite there is named as the
        cause).
    FfntsmError
        A ``model`` of another order than the plant, or with the adaptive integrator.
    ValueError
        A bad ``x0`` shape, a ``sample_step`` that is not a whole multiple of
        ``dt * record_every``, or ``parameters`` whose model rows do not match ``model``.
    """
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.shape[1] != 2:
        raise ValueError(f"x0 must have shape (N, 2), got {x0.shape}")
    if model is plant:
        model = None
    names, values = constants_of(reference, disturbance)
    if parameters is None:
        parameters = ParameterBlock.of(controller, plant, x0.shape[0], model=model,
                                       constants=values)
    elif names and parameters.expression is None:
        parameters = replace(parameters, expression=np.broadcast_to(
            np.asarray(values, dtype=float), (parameters.controller.shape[0], len(values))))
    if parameters.constant_rows().shape[1] != len(names):
        raise ValueError(f"parameters: {parameters.constant_rows().shape[1]} named constants "
                         f"per row for the signals' {len(names)} ({', '.join(names)})")
    if parameters.n != x0.shape[0]:
        raise ValueError(f"parameters: {parameters.n} trajectories for {x0.shape[0]} initial "
                         f"states")
    if parameters.mismatch != (model is not None):
        raise ValueError("parameters: the block has model rows exactly when a model other "
                         "than the plant is given")
    if model is not None:
        _check_model(plant, model, controller, options)
    tid = np.arange(x0.shape[0]) if trajectories is None else np.asarray(trajectories, np.int64)
    if tid.shape != (x0.shape[0],) or np.any(tid < 0):
        raise ValueError(f"trajectories: {x0.shape[0]} indices >= 0 expected")
    seeds = np.full(x0.shape[0], options.sensor_seed, np.int64) if sensor_seeds is None else (
        np.asarray(sensor_seeds, np.int64))
    if seeds.shape != (x0.shape[0],) or np.any(seeds < 0):
        raise ValueError(f"sensor_seeds: {x0.shape[0]} seeds >= 0 expected")
    return METHODS[options.method](plant, controller, reference, disturbance, x0, options,
                                   progress, parameters, model, (tid, seeds))


def _check_model(plant, model, controller, options) -> None:
    """A nominal model the engine can run: of the plant's order, on a fixed-step integrator."""
    if bool(model.first_order) != bool(plant.first_order):
        order = {True: "first", False: "second"}
        raise FfntsmError(f"model: a {order[bool(model.first_order)]}-order model "
                          f"({type(model).__name__}) for a {order[bool(plant.first_order)]}-"
                          f"order plant ({type(plant).__name__}): the model must have the "
                          f"plant's order")
    if options.method == "adaptive":
        raise FfntsmError(f"controller '{controller.label}': model: a nominal model other than "
                          f"the plant runs on simulation.integrator rk4 or euler, not adaptive")


def _adaptive(plant, controller, reference, disturbance, x0, options, progress, parameters,
              model=None, keys=None):
    """``method = "adaptive"``: :func:`ffntsm_cli.engine.adaptive.simulate_adaptive` (no
    sensor: ``keys`` unused; one row of the block for the batch, named constants included)."""
    from ffntsm_cli.engine.adaptive.driver import ADAPTIVE_ENGINE, simulate_adaptive

    try:
        return simulate_adaptive(plant, controller, reference, disturbance, x0, options,
                                 progress=progress, parameters=parameters)
    except SimulationError as exc:
        err = _blamed(exc, reference, options.dt)
        err.info = dict(ADAPTIVE_ENGINE)
        raise err from None


def _fixed_step(plant, controller, reference, disturbance, x0, options, progress, parameters,
                model=None, keys=None):
    """``method = "rk4"`` or ``"euler"``: the compiled kernel or the numpy loop.

    ``keys``: ``(tid, seeds)``, each trajectory's index in the run and its sensor noise seed.
    The trajectories whose reference differs (a reference that reads named constants the block
    varies) run as separate batches of the same kernel, each with its own reference grid.
    """
    o = options
    dt, engine, record = o.dt, o.engine, o.record
    scheme = scheme_code(o.method, o.control_update)
    n, every = o.steps, o.record_every
    z0 = controller_state(controller, x0.shape[0])
    zd0 = discrete_state(controller, x0.shape[0])
    n_rec = n // every + 1
    t_rec = np.arange(0, n + 1, every) * dt
    names, _ = constants_of(reference, disturbance)
    selection = _selection(t_rec, dt * every, o.sample_step, o.window)

    module, note = None, "engine: numpy requested"
    if engine != "numpy":
        module, note = kernel_for(plant, controller, disturbance, x0.shape[0], n, engine,
                                   parameters, z0, model, o.realistic, names,
                                   estimator_functions(o), zd0.shape[1])
        if module is None and engine == "kernel":
            raise FfntsmError(f"controller '{controller.label}': no compiled kernel: {note}")
    info = {"engine": "kernel" if module is not None else "numpy", "engine_note": note}
    # trajectory-major: each trajectory's samples together (threads write disjoint lines)
    nz, na = z0.shape[1] + zd0.shape[1], int(o.realistic)  # na: the applied input's row,
    # after the states (continuous, then discrete)
    nm = 2 * int(o.sensor is not None)  # the measured x1, x2 after it
    rows = 6 + nz + na + nm
    rec = np.empty((x0.shape[0], rows, n_rec)) if record else np.zeros((1, rows, 1))
    tid, seeds = (np.arange(x0.shape[0]), np.zeros(x0.shape[0], np.int64)) if keys is None \
        else keys
    run = (module, plant, controller, disturbance, model, o, scheme, selection, progress)
    groups = reference_groups(reference, names, parameters)
    try:
        if len(groups) == 1:
            ref = _grids(reference, n, dt, scheme, groups[0][1])
            out = _run_part(run, x0, parameters, (z0, zd0), rec, tid, seeds, *ref)
        else:
            out = np.empty((x0.shape[0], NOUT))
            for idx, w in groups:
                ref = _grids(reference, n, dt, scheme, w)
                sub = np.empty((idx.size, *rec.shape[1:])) if record else rec
                out[idx] = _run_part(run, x0[idx], parameters.take(idx), (z0[idx], zd0[idx]), sub,
                                     tid[idx], seeds[idx], *ref)
                if record:
                    rec[idx] = sub
        if progress is not None:
            progress(1.0)
        if not record:
            step = dt * every if o.sample_step is None else o.sample_step
            summary = _summary(controller.label, plant, out, o.threshold, step, info)
            summary.reasons = [r + _reference_blame(reference, dt, t)
                               for r, t in zip(summary.reasons, summary.fault_time, strict=True)]
            return summary
        status = out[:, _col("status")]
        if np.any(status != OK):
            raise _first_error(controller.label, plant, out)
    except SimulationError as exc:
        err = _blamed(exc, reference, dt)
        err.info = info
        raise err from None
    names = {name: rec[:, c, :].T for c, name in enumerate(SIGNALS)}
    state = {name: rec[:, 6 + c, :].T for c, name in enumerate(
        (*controller.state_names, *controller.discrete_state_names))}
    applied = rec[:, 6 + nz, :].T if na else None
    measured = {f"{x}_measured": rec[:, 7 + nz + c, :].T if nm else None
                for c, x in enumerate(("x1", "x2"))}
    x1d = _grids(reference, n, dt, scheme, groups[0][1])[0][0]  # the first group's (cached)
    return Trajectory(label=controller.label, t=t_rec, x1d=x1d[::every][:n_rec].copy(),
                      dt=dt * every, info=info, state=state, u_applied=applied, **measured,
                      **names)


def _grids(reference, n, dt, scheme, w):
    """The reference grids at ``k dt`` and (continuous scheme) ``(k + 1/2) dt``, with the
    constants ``w`` (the file's when empty)."""
    ref = _reference_grid(reference, n, dt, 0.0, w)
    half = _reference_grid(reference, n, dt, 0.5, w) if scheme == steps.RK4_CONTINUOUS else ref
    return ref, half


def _run_part(run, x0, parameters, states, rec, tid, seeds, ref, ref_half):
    """``out`` of one batch sharing its reference grids: the kernel's or the numpy loop's
    (``states``: the controller's initial continuous and discrete states)."""
    z0, zd0 = states
    module, plant, controller, disturbance, model, o, scheme, selection, progress = run
    args = (ref, ref_half, o.dt, o.steps, scheme, o.record_every, o.record, rec, o.threshold,
            selection)
    control = control_args(o)
    sen, _, _ = sensor_args(o, tid)
    if module is not None:
        from ffntsm_cli.engine import kernels

        return kernels.execute(module, parameters.controller, parameters.plant,
                               parameters.index, z0, x0, *args, n_threads=o.threads,
                               progress=progress, model_rows=parameters.model_rows(),
                               expression_rows=parameters.constant_rows(), control=control,
                               sensor=(sen, seeds, tid), discrete_state=zd0)
    return run_numpy(plant, controller, disturbance, x0, parameters, z0, *args, progress,
                     model, (o.realistic, *control), (sen, seeds, tid, estimator_functions(o)),
                     zd0)


def reference_groups(reference, names, parameters) -> list[tuple[np.ndarray, tuple]]:
    """The trajectories sharing a reference: ``[(indices, w)]``, ``w`` the constants' values
    (``()``: the file's) when the reference reads constants the block varies, else one group of
    all with ``()``."""
    used = [names.index(c) for c in getattr(reference, "uses", lambda: ())()]
    if not used or parameters.expression is None:
        return [(np.arange(parameters.n), ())]
    keys = parameters.expression[parameters.index][:, used]
    rows, inverse = np.unique(keys, axis=0, return_inverse=True)
    if rows.shape[0] == 1:
        return [(np.arange(parameters.n), parameters.constant_row(0))]
    inverse = inverse.ravel()
    return [(np.flatnonzero(inverse == g), parameters.constant_row(int(np.argmax(inverse == g))))
            for g in range(rows.shape[0])]


#: The integration methods: ``options.method`` -> its driver ``(plant, controller, reference,
#: disturbance, x0, options, progress, parameters, model, keys)`` (the names:
#: :data:`~ffntsm_cli.engine.options.METHOD_NAMES`).
METHODS = {"rk4": _fixed_step, "euler": _fixed_step, "adaptive": _adaptive}


def _blamed(exc: SimulationError, reference, dt) -> SimulationError:
    """``exc``, its reason completed by :func:`_reference_blame` when the reference is to blame."""
    note = _reference_blame(reference, dt, exc.t)
    return SimulationError(exc.controller, exc.t, exc.state, exc.reason + note) if note else exc


def _reference_blame(reference, dt, t) -> str:
    """``", because ..."`` when the reference or a derivative is not finite at ``t`` or within
    the step before it (the fault is then the reference's, not the controller's), else ``""``.

    Parameters
    ----------
    reference : Reference
        ``x1d(t)`` with its derivatives; its expression is named in the note.
    dt : float
        Step (or spacing of the record, for the adaptive integrator).
    t : float
        When the fault was found (NaN for a trajectory that did not fail).

    Returns
    -------
    str
    """
    if not np.isfinite(t):
        return ""
    times = np.maximum(t - np.array([0.0, 0.5, 1.0]) * dt, 0.0)
    with np.errstate(all="ignore"):
        values = [np.broadcast_to(np.asarray(v, dtype=float), times.shape)
                  for v in reference(times)]
    if all(np.isfinite(v).all() for v in values):
        return ""
    what = f"x1d(t) = {reference.expression.source}"
    return f", because the reference {what} or a derivative of it is not finite there"


_GRIDS: dict = {}


def _reference_grid(reference, n, dt, offset, w=()):
    """``reference((k + offset) dt, *w)`` for ``k = 0..n`` as read-only float arrays,
    remembered for the last few grids (the controllers of one experiment share them)."""
    key = (id(reference), n, dt, offset, tuple(w))
    hit = _GRIDS.get(key)
    if hit is not None and hit[0] is reference:
        return hit[1]
    grid = tuple(np.array(np.broadcast_to(v, (n + 1,)), dtype=float)
                 for v in reference((np.arange(n + 1) + offset) * dt, *w))
    for v in grid:
        v.setflags(write=False)
    if n > 1_000_000:  # not worth keeping hundreds of MB alive
        return grid
    if len(_GRIDS) >= 8:
        _GRIDS.pop(next(iter(_GRIDS)))
    _GRIDS[key] = (reference, grid)
    return grid


def _selection(t_rec, dt_rec, sample_step, window):
    """``(j_lo, j_hi, stride)`` of the samples :func:`ffntsm_cli.model.metrics.sample_indices`
    picks."""
    from ffntsm_cli.model.metrics import sample_indices

    idx = sample_indices(t_rec, dt_rec, sample_step, window)
    if idx.size == 0:
        return 1, 0, 1
    stride = int(idx[1] - idx[0]) if idx.size > 1 else 1
    return int(idx[0]), int(idx[-1]), stride


def _col(name: str) -> int:
    return OUT_FIELDS.index(name)


def _first_error(label, plant, out) -> SimulationError | KeyboardInterrupt:
    """The earliest fault of the batch (lowest index on a tie) as an exception."""
    status, t = out[:, _col("status")], out[:, _col("fault_t")]
    bad = np.flatnonzero(status != OK)
    i = int(bad[np.lexsort((bad, t[bad]))[0]])
    if status[i] == ABORTED:
        return KeyboardInterrupt()
    return SimulationError(label, t[i], (out[i, _col("fault_x1")], out[i, _col("fault_x2")]),
                           reason(status[i], plant, out[i, _col("fault_b")], i, len(out)))


def _summary(label, plant, out, threshold, step, info) -> Summary:
    c = {name: out[:, _col(name)] for name in (*steps.SUMMARY_STATE, "status", "fault_t")}
    status = c["status"].astype(int)
    failed = status != OK
    nan = np.where(failed, np.nan, 1.0)
    first = np.where(c["first_entry"] < 0.0, np.nan, c["first_entry"])
    last = np.where(c["out_ever"] == 0.0, 0.0, np.where(c["out_now"] != 0.0, np.nan,
                                                         c["last_exit"]))
    steady = {mode: _steady(t_conv * nan, c[f"{key}_sq"], c[f"{key}_n"], c[f"{key}_max"])
              for mode, key, t_conv in (("first_entry", "fe", first), ("last_exit", "le", last))}
    x1 = np.where(failed, out[:, _col("fault_x1")], out[:, _col("x1")])
    x2 = np.where(failed, out[:, _col("fault_x2")], out[:, _col("x2")])
    reasons = ["ok" if s == OK else reason(s, plant, out[i, _col("fault_b")], i, 1)
               for i, s in enumerate(status)]
    if np.any(status == ABORTED):
        raise KeyboardInterrupt
    return Summary(
        label=label, x1=x1, x2=x2, first_entry_time=first * nan, last_exit_time=last * nan,
        tv=c["tv"] * nan, effort_l2_samples=np.sqrt(c["sq"]) * nan,
        effort_l2_integral=np.sqrt(c["sq_before"] * step) * nan,
        max_abs_u=c["max_abs_u"] * nan, iae=c["iae"] * nan, ise=c["ise"] * nan,
        itae=c["itae"] * nan, steady=steady, status=status,
        fault_time=np.where(failed, c["fault_t"], np.nan), reasons=reasons,
        threshold=threshold, info=info)


def _steady(t_conv, sq, n, peak):
    """``(rms, max)`` of ``|e1|`` after ``t_conv`` from the gathered sum of squares, count and
    max; NaN where ``t_conv`` is NaN or no sample came after it
    (:func:`ffntsm_cli.model.metrics.steady_state`)."""
    keep = np.isfinite(t_conv) & (n > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(keep, np.sqrt(sq / n), np.nan), np.where(keep, peak, np.nan)
