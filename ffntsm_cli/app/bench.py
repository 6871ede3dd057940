"""``ffntsm bench``: how fast the engine runs the paper's Simulation 2, against the ecosystem
(the measurements; :mod:`ffntsm_cli.cli.bench` renders them).

The closed loop is Simulation 2 (proposed controller, inverted pendulum, ``x1d = sin(0.5 pi
t)``, ``d = sin(10 x1) + cos(x2)``, ``x(0) = (1, 0.5)``; the defaults of the plugins are the
paper's values, i.e. ``configs/sip_proposed.yaml``) at ``dt = 1e-4`` over 10 s, RK4 with
sampled-data control. In one run on one machine it times:

* ffntsm, one trajectory (compiled kernel, full record) and its numpy loop;
* a bare compiled fixed-step loop of the same functions (no checks, record or threads): the
  yardstick of the single-trajectory target (at most 1.2x);
* ffntsm, a batch of 10^4 initial states without a record, against a bare compiled batch loop
  of the same closed loop (numba ``prange`` over the trajectories, the same threads): the
  yardstick of the batch target (at least 0.9x its speed);
* the same single trajectory and batch through the realistic loop of issue 12 (a nominal
  model, sensor noise and quantization with an estimated ``x2``, a delay, a saturating,
  rate-limited, lagging actuator), against the ideal ones: at most 1.5x per trajectory-step
  (:mod:`ffntsm_cli.app.bench_realistic`);
* the two-link arm on the compiled n-joint engine, one trajectory against a hand-written
  compiled loop of the same arm and a batch of 10^4 against the single trajectory's rate
  (issue 13's targets, :mod:`ffntsm_cli.app.bench_joints`);
* an initial-condition sweep of 10^4 x 10 s at ``dt = 1e-3``;
* ``ffntsm run configs/sip_compare.yaml`` as a whole process (imports, four controllers,
  tables, figures), cold (an empty kernel cache: every kernel compiled) and warm, against the
  import of ffntsm's dependencies by a new process, the same initial-condition sweep through
  ``ffntsm sweep`` and the writing of Figures 3-6 (:mod:`ffntsm_cli.app.bench_process`);
* with ``study=True``, ``ffntsm run configs/sip_robustness.yaml`` warm against its
  trajectory-steps at the bare batch loop's rate (:mod:`ffntsm_cli.app.bench_study`);
* with ``evidence=True``, the evidence of ``configs/fixed_time_evidence.yaml`` against the
  ideal fixed-step batch on the same initial states (:mod:`ffntsm_cli.app.bench_evidence`);
* python-control (``nlsys`` + ``input_output_response``, default tolerances and
  ``rtol = 1e-6``), scipy ``solve_ivp`` (RK45, LSODA, ``rtol = 1e-6``) and a plain-Python RK4
  loop, each written as a user would, calling ffntsm's pure law and plant functions.

Slow methods run on a shorter horizon where noted and are scaled to 10 s (linear in the
horizon); the table says which. The adaptive solvers evaluate ``u`` continuously, so their
final states are compared with ffntsm's ``control_update: continuous`` run as well.

The targets are ratios of two times of the same run (:mod:`ffntsm_cli.app.bench_table`);
absolute numbers are information without a verdict. The result names the machine
(:mod:`ffntsm_cli.app.machine`) and the load average before and after.
"""

from __future__ import annotations

import math
import os
import resource
import time
import tracemalloc
from dataclasses import dataclass

import numpy as np

from ffntsm_cli.app.bench_evidence import evidence_part
from ffntsm_cli.app.bench_joints import joints_part
from ffntsm_cli.app.bench_process import find_config, process_part
from ffntsm_cli.app.bench_realistic import realistic_part
from ffntsm_cli.app.bench_study import study_part
from ffntsm_cli.app.bench_table import Row, engine_targets, information, target, traced_peak
from ffntsm_cli.app.bench_table import best as _best
from ffntsm_cli.app.bench_table import cpu_seconds as _cpu
from ffntsm_cli.app.bench_user_loops import python_loop, user_closed_loop
from ffntsm_cli.app.machine import describe

X0 = (1.0, 0.5)
REFERENCE = "sin(0.5*pi*t)"
DISTURBANCE = "sin(10*x1) + cos(x2)"
INSTALL_CONTROL = "pip install 'ffntsm_cli[bench]'  (or: pip install control)"


@dataclass
class Sizes:
    """Horizons (s) and batch sizes of one bench run."""

    dt: float = 1e-4
    horizon: float = 10.0
    numpy_horizon: float = 1.0
    python_horizon: float = 0.1
    solver_horizon: float = 10.0
    batch: int = 10_000
    batch_horizon: float = 0.2
    sweep: int = 10_000
    sweep_dt: float = 1e-3
    sweep_horizon: float = 10.0
    repeat: int = 3

    @classmethod
    def quick(cls) -> Sizes:
        """About a minute: shorter horizons and a 10^3 sweep."""
        return cls(horizon=10.0, numpy_horizon=0.2, python_horizon=0.02, solver_horizon=1.0,
                   batch=10_000, batch_horizon=0.02, sweep=1_000, repeat=2)

    @classmethod
    def tiny(cls) -> Sizes:
        """Seconds (tests)."""
        return cls(dt=1e-3, horizon=0.5, numpy_horizon=0.05, python_horizon=0.01,
                   solver_horizon=0.2, batch=50, batch_horizon=0.05, sweep=20,
                   sweep_horizon=0.5, repeat=1)


def _sim2():
    from ffntsm_cli.model.registry import CONTROLLERS, PLANTS, config_model, create
    from ffntsm_cli.model.signals import Disturbance, Reference

    plant = create(PLANTS, config_model(PLANTS, "inverted_pendulum")(type="inverted_pendulum"))
    ctrl = create(CONTROLLERS, config_model(CONTROLLERS, "proposed")(type="proposed",
                                                                     label="proposed"))
    return plant, ctrl, Reference(REFERENCE), Disturbance(DISTURBANCE)


def _tv(u) -> float:
    return float(np.sum(np.abs(np.diff(np.asarray(u, dtype=float)))))


def compiled_loop(module):
    """A bare compiled RK4 loop with sampled-data control over the kernel ``module``'s own
    step functions (the same law, plant and disturbance, compiled the same way), without the
    engine's checks, record, summaries and threads: the yardstick of the single-trajectory
    target."""
    from numba import njit

    from ffntsm_cli.engine.steps import RK4

    point, derivative, advance = module.point, module.derivative, module.advance_held

    @njit(error_model="numpy")
    def loop(p, q, y1, y2, r, dr, ddr, dt, n):
        for k in range(n):
            t = k * dt
            u, s, f, b, v, _ = point(p, q, (), (), t, y1, y2, r[k], dr[k], ddr[k])
            g1, g2 = derivative((), t, y1, y2, f, b, u)
            y1, y2 = advance((), q, RK4, t, dt, y1, y2, g1, g2, u)
        return y1, y2

    return loop


def compiled_batch_loop(module):
    """The bare compiled loop of :func:`compiled_loop` over a batch of initial states, numba
    ``prange`` over the trajectories (no checks, summaries, faults or progress): the
    yardstick of the batch target. ``loop(p, q, x0, r, dr, ddr, dt, n, out)`` writes each
    trajectory's final state into ``out[i]``."""
    from numba import njit, prange

    from ffntsm_cli.engine.steps import RK4

    point, derivative, advance = module.point, module.derivative, module.advance_held

    @njit(parallel=True, error_model="numpy")
    def loop(p, q, x0, r, dr, ddr, dt, n, out):
        for i in prange(x0.shape[0]):
            y1, y2 = x0[i, 0], x0[i, 1]
            for k in range(n):
                t = k * dt
                u, s, f, b, v, _ = point(p, q, (), (), t, y1, y2, r[k], dr[k], ddr[k])
                g1, g2 = derivative((), t, y1, y2, f, b, u)
                y1, y2 = advance((), q, RK4, t, dt, y1, y2, g1, g2, u)
            out[i, 0] = y1
            out[i, 1] = y2

    return loop


def _numba_threads(n: int) -> int:
    """Set numba's ``prange`` threads to ``n`` (at most its pool); the number set."""
    import numba

    n = max(1, min(n, numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


def _grid(reference, dt, horizon):
    n = int(round(horizon / dt))
    r = [np.array(np.broadcast_to(v, (n + 1,)), dtype=float)
         for v in reference(np.arange(n + 1) * dt)]
    return n, r


def run_bench(sizes: Sizes | None = None, *, control: bool = True, scipy: bool = True,
              sweep: bool = True, run_command: bool = True, evidence: bool = False,
              realistic: bool = True, study: bool = False, joints: bool = True,
              log=print) -> dict:
    """Run the bench and return its measurements (see the module docstring).

    Parameters
    ----------
    sizes : Sizes, optional
        Horizons and batch sizes (default: the full bench).
    control, scipy, sweep, run_command : bool
        Include python-control (skipped with a note when it is not installed), scipy, the
        initial-condition sweep, the timing of ``ffntsm run configs/sip_compare.yaml``
        (skipped with a note when the configs are not found;
        :func:`ffntsm_cli.app.bench_process.process_part`).
    realistic : bool
        Also time the realistic loop against the ideal one
        (:mod:`ffntsm_cli.app.bench_realistic`).
    study : bool
        Also time ``ffntsm run configs/sip_robustness.yaml`` warm against its
        trajectory-steps at the bare batch loop's rate (:mod:`ffntsm_cli.app.bench_study`;
        a few minutes).
    evidence : bool
        Also time the evidence of ``configs/fixed_time_evidence.yaml`` against the ideal
        fixed-step batch (:mod:`ffntsm_cli.app.bench_evidence`; about a minute or more).
    joints : bool
        Time the two-link arm on the compiled n-joint engine against a hand-written loop and
        as a batch (:mod:`ffntsm_cli.app.bench_joints`, issue 13's targets).
    log : callable
        Progress lines.

    Returns
    -------
    dict
        ``rows`` (list of :class:`~ffntsm_cli.app.bench_table.Row`), ``targets`` (list of
        :class:`~ffntsm_cli.app.bench_table.Target`), ``memory``, ``compile``, ``load`` (the
        load averages before and after) and ``machine``
        (:func:`ffntsm_cli.app.machine.describe`).
    """
    from ffntsm_cli.engine import kernels
    from ffntsm_cli.engine.options import SimulationOptions
    from ffntsm_cli.engine.simulate import simulate

    z = sizes or Sizes()
    load0 = os.getloadavg()
    machine = describe()
    cpu_name = machine["model"]
    plant, ctrl, ref, dist = _sim2()
    rows, targets, memory = [], [], {}
    n = int(round(z.horizon / z.dt))
    scale = 10.0 / z.horizon

    def sim(x0, **kw):
        return simulate(plant, ctrl, ref, dist, x0,
                        SimulationOptions(**{"dt": z.dt, "t_final": z.horizon, **kw}))

    # -- compile or load ------------------------------------------------------------------
    loaded = len(kernels._LOADED)
    t0 = time.perf_counter()
    ck, pk = ctrl.kernel(), plant.kernel()
    module, why = kernels.load(ck.law, pk.terms, pk.valid, pk.first_order, dist.kernel_source(),
                               (ck.params.size, pk.params.size, 0))
    if module is None:
        raise RuntimeError(f"the bench times the compiled engine, which is unavailable: {why}")
    sim(X0, t_final=1000 * z.dt, engine="kernel", record=False)
    first = time.perf_counter() - t0
    hits = sum(module.drive.stats.cache_hits.values())
    compile_note = ("already loaded in this process" if len(kernels._LOADED) == loaded
                    else "loaded from cache" if hits else "compiled (cold)")
    log(f"kernel: {compile_note} in {first:.2f} s (numba import included)")

    # -- ffntsm single trajectory -----------------------------------------------------------
    t_single, tr = _best(lambda: sim(X0, engine="kernel"), z.repeat)
    memory["single (record)"] = traced_peak(lambda: sim(X0, engine="kernel"))
    u = tr.column("u")
    rows.append(Row("ffntsm single (kernel, record)", z.horizon, t_single, t_single * scale,
                    (float(tr.x1[-1, 0]), float(tr.x2[-1, 0])), _tv(u),
                    f"{t_single / n * 1e9:.0f} ns/step"))
    single = rows[-1]
    t_cont, trc = _best(lambda: sim(X0, engine="kernel", control_update="continuous"), 1)
    cont_final = (float(trc.x1[-1, 0]), float(trc.x2[-1, 0]))
    rows.append(Row("ffntsm single, continuous u", z.horizon, t_cont, t_cont * scale,
                    cont_final, _tv(trc.column("u")), "reference for the adaptive solvers"))

    # -- bare compiled loop and plain Python ------------------------------------------------
    loop = compiled_loop(module)
    nn, r = _grid(ref, z.dt, z.horizon)
    pt, qt = tuple(ctrl.kernel().params), tuple(plant.kernel().params)
    loop(pt, qt, *X0, *r, z.dt, 10)
    t_bare, yb = _best(lambda: loop(pt, qt, *X0, *r, z.dt, nn), z.repeat)
    rows.append(Row("compiled fixed-step loop (bare)", z.horizon, t_bare, t_bare * scale,
                    (float(yb[0]), float(yb[1])), note=f"{t_bare / nn * 1e9:.0f} ns/step"))

    t_np, trn = _best(lambda: sim(X0, engine="numpy", t_final=z.numpy_horizon), 1)
    rows.append(Row("ffntsm single (numpy loop)", z.numpy_horizon, t_np,
                    t_np * 10.0 / z.numpy_horizon, note="scaled to 10 s"))
    py = python_loop(plant, ctrl, dist)
    npy, rpy = _grid(ref, z.dt, z.python_horizon)
    t_py, _ = _best(lambda: py(ctrl.kernel().params, plant.kernel().params, *X0, *rpy, z.dt,
                               npy), 1)
    rows.append(Row("plain-Python RK4 loop", z.python_horizon, t_py,
                    t_py * 10.0 / z.python_horizon, note="scaled to 10 s"))

    # -- batch -----------------------------------------------------------------------------
    rng = np.random.default_rng(0)
    xb = np.column_stack([rng.uniform(-1.2, 1.2, z.batch), rng.uniform(-1.0, 1.0, z.batch)])
    cpu0 = _cpu()
    t_batch, sb = _best(lambda: sim(xb, t_final=z.batch_horizon, record=False, engine="kernel"),
                        z.repeat)
    cpu = (_cpu() - cpu0) / max(1, z.repeat)
    memory["batch (no record)"] = traced_peak(
        lambda: sim(xb, t_final=z.batch_horizon, record=False, engine="kernel"))
    nb, rb = _grid(ref, z.dt, z.batch_horizon)
    rate = z.batch * nb / t_batch
    cpu_ns = cpu / (z.batch * nb) * 1e9
    rows.append(Row(f"ffntsm batch {z.batch} (no record)", z.batch_horizon, t_batch,
                    math.nan, note=f"{rate / 1e6:.2f} M traj-steps/s, {int(sb.ok.sum())} ok, "
                                   f"{kernels.threads()} threads, {cpu_ns:.0f} CPU-ns/step"))
    batch_loop = compiled_batch_loop(module)
    workers = _numba_threads(kernels.threads())
    fin = np.empty((z.batch, 2))
    batch_loop(pt, qt, xb[:2], *rb, z.dt, 1, fin[:2])  # compile
    cpu0 = _cpu()
    t_bare_batch, _ = _best(lambda: batch_loop(pt, qt, xb, *rb, z.dt, nb, fin), z.repeat)
    cpu_bare = (_cpu() - cpu0) / max(1, z.repeat)
    bare_rate = z.batch * nb / t_bare_batch
    ok = np.asarray(sb.ok)
    same = bool(np.array_equal(fin[ok, 0], np.asarray(sb.x1)[ok])
                and np.array_equal(fin[ok, 1], np.asarray(sb.x2)[ok]))
    rows.append(Row(f"compiled batch loop (bare, prange) {z.batch}", z.batch_horizon,
                    t_bare_batch, math.nan,
                    note=f"{bare_rate / 1e6:.2f} M traj-steps/s, {workers} threads, "
                         f"{cpu_bare / (z.batch * nb) * 1e9:.0f} CPU-ns/step, final states "
                         f"{'identical to' if same else 'DIFFERENT from'} ffntsm's (ok ones)",
                    extra={"final": fin.copy(), "same": same}))
    targets += engine_targets(t_single, t_bare, t_batch, t_bare_batch, cpu, cpu_bare)
    targets.append(information("batch trajectory-steps/s (M), ffntsm", rate / 1e6, cpu_name))
    targets.append(information("batch trajectory-steps/s (M), bare loop", bare_rate / 1e6,
                               cpu_name))
    if realistic:
        more, goals = realistic_part(z, plant, ctrl, ref, dist, X0, xb, t_single, t_batch,
                                     _best, log)
        rows += more
        targets += goals
    if joints:  # issue 13: the two-link arm (:mod:`ffntsm_cli.app.bench_joints`)
        more, goals = joints_part(z.dt, z.horizon, z.batch, z.batch_horizon,
                                  z.numpy_horizon / 10, z.repeat, log, cpu_name)
        rows += more
        targets += goals

    # -- ecosystem --------------------------------------------------------------------------
    law_at, rhs = user_closed_loop(plant, ctrl, ref, dist)
    ns = int(round(z.solver_horizon / z.dt))
    t_eval = np.arange(ns + 1) * z.dt
    solver_note = "" if z.solver_horizon == 10.0 else "scaled to 10 s"
    pc_per_traj = None
    if control:
        try:
            import control as ct
        except ImportError:
            log(f"python-control is not installed: {INSTALL_CONTROL}")
            control = False
    if control:
        def upd(t, x, u_in, params):
            return list(rhs(t, x[0], x[1]))

        def out(t, x, u_in, params):
            return [x[0], x[1], law_at(t, x[0], x[1])[0]]

        system = ct.nlsys(upd, out, inputs=0, states=2, outputs=3, name="simulation2")
        for label, kw in (("default tolerances", {}),
                          ("rtol=1e-6", {"solve_ivp_kwargs": {"rtol": 1e-6}})):
            t0 = time.perf_counter()
            resp = ct.input_output_response(system, t_eval, 0.0, initial_state=list(X0), **kw)
            sec = time.perf_counter() - t0
            y = np.asarray(resp.outputs)
            rows.append(Row(f"python-control input_output_response ({label})",
                            z.solver_horizon, sec, sec * 10.0 / z.solver_horizon,
                            (float(y[0, -1]), float(y[1, -1])), _tv(y[2]), solver_note))
            if label == "default tolerances":
                pc_per_traj = sec
    if scipy:
        from scipy.integrate import solve_ivp

        for method in ("RK45", "LSODA"):
            t0 = time.perf_counter()
            sol = solve_ivp(lambda t, y: rhs(t, y[0], y[1]), (0.0, t_eval[-1]), list(X0),
                            method=method, rtol=1e-6, t_eval=t_eval)
            sec = time.perf_counter() - t0
            us = [law_at(t, a, b)[0] for t, a, b in zip(sol.t, sol.y[0], sol.y[1],
                                                        strict=True)]
            rows.append(Row(f"scipy solve_ivp {method} (rtol=1e-6)", z.solver_horizon, sec,
                            sec * 10.0 / z.solver_horizon,
                            (float(sol.y[0, -1]), float(sol.y[1, -1])), _tv(us),
                            f"{sol.nfev} rhs calls; {solver_note}".strip("; ")))

    # -- initial-condition sweep ------------------------------------------------------------
    if sweep:
        xs = np.column_stack([rng.uniform(-1.2, 1.2, z.sweep), rng.uniform(-1.0, 1.0, z.sweep)])
        tracemalloc.start()
        t0, cpu0 = time.perf_counter(), _cpu()
        ss = sim(xs, dt=z.sweep_dt, t_final=z.sweep_horizon, record=False)
        t_sweep, cpu = time.perf_counter() - t0, _cpu() - cpu0
        memory["sweep (no record)"] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        note = f"{int(ss.ok.sum())}/{z.sweep} ok, dt = {z.sweep_dt:g}"
        rows.append(Row(f"ffntsm IC sweep {z.sweep} x {z.sweep_horizon:g} s", z.sweep_horizon,
                        t_sweep, math.nan, note=note))
        targets.append(information(f"IC sweep {z.sweep} x {z.sweep_horizon:g} s wall (s)",
                                   t_sweep, cpu_name))
        targets.append(information("  same, CPU time (s)", cpu, cpu_name))
        if control and pc_per_traj is not None:
            # python-control on one trajectory of the sweep's grid, times the sweep's size
            ts = np.arange(int(round(z.sweep_horizon / z.sweep_dt)) + 1) * z.sweep_dt
            t0 = time.perf_counter()
            ct.input_output_response(system, ts, 0.0, initial_state=list(X0))
            one = time.perf_counter() - t0
            rows.append(Row("python-control, the same sweep (one trajectory x N)",
                            z.sweep_horizon, one * z.sweep, math.nan,
                            note=f"{one:.2f} s per trajectory, extrapolated"))
            targets.append(target("IC sweep speed-up over python-control",
                                  one * z.sweep / t_sweep, ">=", 100))
    # -- the main job as a whole process, the figures, the evidence --------------------------
    config = find_config() if run_command else None
    if run_command and config is None:
        log("configs/sip_compare.yaml not found (run the bench from the repository): the "
            "`ffntsm run` timing is skipped")
    if config is not None:
        more, goals = process_part(config, z.repeat, sweep and z.sweep == 10_000, log,
                                   cpu_name)
        rows += more
        targets += goals
    if study:
        path = find_config("sip_robustness.yaml")
        if path is None:
            log("configs/sip_robustness.yaml not found: the study timing is skipped")
        else:
            more, goals = study_part(path, bare_rate, log, cpu_name)
            rows += more
            targets += goals
    if evidence:
        path = find_config("fixed_time_evidence.yaml")
        if path is None:
            log("configs/fixed_time_evidence.yaml not found: the evidence timing is skipped")
        else:
            more, goals = evidence_part(path, log=log)
            rows += more
            targets += goals
    memory["process peak RSS"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return {"load": (load0, os.getloadavg()), "machine": machine, "rows": rows,
            "targets": targets, "memory": memory, "single": single,
            "continuous_final": cont_final, "compile": (compile_note, first),
            "sampled": _states(tr), "continuous": _states(trc)}


def _states(tr):
    """``(t, x1, x2, u)`` of a one-trajectory record."""
    return tuple(np.asarray(v, dtype=float) for v in (tr.t, tr.column("x1"), tr.column("x2"),
                                                      tr.column("u")))


def at_horizon(states, horizon):
    """``((x1, x2), TV of u)`` of a record at time ``horizon`` (the last sample up to it)."""
    t, x1, x2, u = states
    j = int(np.searchsorted(t, horizon * (1 + 1e-12), side="right")) - 1
    return (float(x1[j]), float(x2[j])), _tv(u[:j + 1])
