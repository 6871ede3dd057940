"""The compiled engine: pure functions compiled vs on arrays, kernel vs numpy loop, batches vs
single runs, summaries vs full records, faults per trajectory, memory, fallback, cache."""

import os
import shutil
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

from ffntsm_cli.engine import kernels
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.engine.steps import SUMMARY_STATE, summary_start, summary_update
from ffntsm_cli.model import jit
from ffntsm_cli.model.controllers.base import Controller, ControllerParams
from ffntsm_cli.model.errors import FfntsmError, SimulationError
from ffntsm_cli.model.metrics import compute_metrics, convergence_time
from ffntsm_cli.model.plants.base import Plant, PlantParams
from ffntsm_cli.model.plants.double_integrator import DoubleIntegrator, DoubleIntegratorParams
from ffntsm_cli.model.plants.pendulum import InvertedPendulum, InvertedPendulumParams
from ffntsm_cli.model.plants.sliding import SlidingDynamics, SlidingDynamicsParams
from ffntsm_cli.model.registry import CONTROLLERS, config_model, create, plugins
from ffntsm_cli.model.signals import Disturbance, Reference

numba = pytest.importorskip("numba")

#: numba (glibc's libm) and numpy (possibly SIMD) evaluate pow/sin/tanh to within an ulp or
#: two; through the laws that is this relative difference at most.
RTOL = 1e-12

PEND = InvertedPendulum(InvertedPendulumParams())
DI = DoubleIntegrator(DoubleIntegratorParams())
SIN_REF, ZERO_REF = Reference("sin(0.5*pi*t)"), Reference("0")
DIST, ZERO_D = Disturbance("sin(10*x1) + cos(x2)"), Disturbance("0")


def controller(kind, **kw):
    model = config_model(CONTROLLERS, kind)
    return create(CONTROLLERS, model(type=kind, label=kw.pop("label", kind), **kw))


CONTROLLER_CASES = [
    ("proposed", {}), ("proposed", {"switching": "sign", "derivative_term": "exact"}),
    ("proposed", {"exponent_at_one": "midpoint", "h": 1e9}),
    ("polyakov", {}), ("zuo", {}), ("li", {}), ("open_loop", {}),
]


def _states(rng, n=400):
    """Random errors, with the singular and switching points (0, +-1) included exactly."""
    e1 = rng.uniform(-3, 3, n)
    e2 = rng.uniform(-3, 3, n)
    e1[:40] = np.repeat([0.0, 1.0, -1.0, 1e-300], 10)
    e2[::7] = 0.0
    x2 = e2 + rng.uniform(-1, 1, n)
    return e1, e2, x2


def _compiled(fn):
    jit.register_all()
    return numba.njit(fn)


def _scalar_apply(fn, p, columns):
    cfn = _compiled(fn)
    outs = [cfn(p, *(float(c[i]) for c in columns)) for i in range(len(columns[0]))]
    return [np.array(v) for v in zip(*outs, strict=True)]


@pytest.mark.parametrize(("kind", "kw"), CONTROLLER_CASES)
def test_compiled_law_equals_numpy_law(kind, kw):
    ctrl = controller(kind, **kw)
    k = ctrl.kernel()
    rng = np.random.default_rng(7)
    e1, e2, x2 = _states(rng)
    n = e1.size
    cols = [np.full(n, 0.3), e1 + 0.2, x2, e1, e2, np.full(n, 0.2), x2 - e2,
            rng.uniform(-2, 2, n), rng.uniform(-5, 5, n), rng.uniform(0.5, 2, n)]
    u_np, s_np = k.law(k.params, *cols)
    u_c, s_c = _scalar_apply(k.law, tuple(k.params), cols)
    for a, b in ((u_c, u_np), (s_c, s_np)):
        b = np.broadcast_to(b, a.shape)
        assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
        assert np.allclose(a, b, rtol=RTOL, atol=RTOL * np.max(np.abs(b))), kind


@pytest.mark.parametrize("plant", [PEND, DI, SlidingDynamics(SlidingDynamicsParams()),
                                   SlidingDynamics(SlidingDynamicsParams(
                                       exponent_at_one="midpoint"))])
def test_compiled_plant_terms_equal_numpy_terms(plant):
    k = plant.kernel()
    rng = np.random.default_rng(3)
    x1 = np.concatenate([[0.0, 1.0, -1.0], rng.uniform(-1.5, 1.5, 200)])
    x2 = rng.uniform(-3, 3, x1.size)
    t = np.full(x1.size, 0.7)
    f_np, b_np = k.terms(k.params, t, x1, x2)
    f_c, b_c = _scalar_apply(k.terms, tuple(k.params), [t, x1, x2])
    assert np.allclose(f_c, np.broadcast_to(f_np, f_c.shape), rtol=RTOL, atol=1e-14)
    assert np.allclose(b_c, np.broadcast_to(b_np, b_c.shape), rtol=RTOL, atol=1e-14)
    cvalid = _compiled(k.valid)
    valid_c = np.array([cvalid(tuple(k.params), a, b) for a, b in zip(x1, x2, strict=True)])
    assert np.array_equal(valid_c, k.valid(k.params, x1, x2))


def test_every_builtin_plugin_has_a_kernel():
    for name in plugins(CONTROLLERS):
        assert controller(name).kernel() is not None, name
    for plant in (PEND, DI, SlidingDynamics(SlidingDynamicsParams())):
        assert plant.kernel() is not None


@pytest.mark.parametrize("kind", ["proposed", "polyakov", "zuo", "li"])
def test_kernel_and_numpy_agree_on_simulation2(kind):
    """The paper's Simulation 2 closed loop (3 s at dt = 1 ms): every recorded signal."""
    ctrl = controller(kind)
    runs = {e: simulate(PEND, ctrl, SIN_REF, DIST, [1.0, 0.5],
                        SimulationOptions(dt=1e-3, t_final=3.0, engine=e))
            for e in ("kernel", "numpy")}
    assert runs["kernel"].info["engine"] == "kernel"
    assert runs["numpy"].info["engine"] == "numpy"
    for name in ("x1", "x2", "e1", "e2", "s", "u"):
        a, b = runs["kernel"].column(name), runs["numpy"].column(name)
        assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(b)), (kind, name)


@pytest.mark.parametrize("scheme", [("rk4", "sampled"), ("rk4", "continuous"),
                                    ("euler", "sampled")])
def test_batch_and_single_kernel_runs_are_bit_identical(scheme):
    ctrl = controller("proposed")
    x0 = np.array([[1.0, 0.5], [-0.5, 0.0], [0.2, -1.0], [1.2, 2.0], [0.0, 0.0]])
    kw = dict(dt=2e-3, t_final=1.0, method=scheme[0], control_update=scheme[1],
              engine="kernel")
    batch = simulate(PEND, ctrl, SIN_REF, DIST, x0, SimulationOptions(threads=2, **kw))
    for i in range(len(x0)):
        one = simulate(PEND, ctrl, SIN_REF, DIST, x0[i], SimulationOptions(**kw))
        for name in ("x1", "x2", "e1", "e2", "s", "u"):
            assert np.array_equal(batch.column(name, i), one.column(name)), (i, name)


def test_first_order_plant_kernel_matches_numpy():
    plant = SlidingDynamics(SlidingDynamicsParams(m2=7 / 9))
    ctrl = controller("open_loop")
    x0 = np.array([[1.0, 0.0], [-2.5, 0.0]])
    a = simulate(plant, ctrl, ZERO_REF, ZERO_D, x0,
                 SimulationOptions(dt=1e-3, t_final=3.0, engine="kernel"))
    b = simulate(plant, ctrl, ZERO_REF, ZERO_D, x0,
                 SimulationOptions(dt=1e-3, t_final=3.0, engine="numpy"))
    for i in range(len(x0)):
        for name in ("x1", "x2", "e1", "e2", "s", "u"):
            assert np.allclose(a.column(name, i), b.column(name, i), rtol=RTOL, atol=1e-15)


def _assert_summary_is_metrics_of_record(summ, full, opts):
    """Every metric of the summary equals compute_metrics on the record, in both modes, to
    1e-12 relative (the running sums add in another order than numpy's)."""
    for mode in ("first_entry", "last_exit"):
        for i in range(full.x1.shape[1]):
            m = compute_metrics(full.t, full.column("e1", i), full.column("u", i), full.dt,
                                mode=mode, **opts)
            got = summ.metrics(i, mode)
            assert list(got) == list(m) == list(summ.METRICS)
            for key, want in m.items():
                assert (np.isnan(want) and np.isnan(got[key])) or got[key] == pytest.approx(
                    want, rel=1e-12, abs=0.0), (mode, i, key)
            assert np.isnan(m["steady_rms_e1"]) == np.isnan(m["convergence_time"])


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_summaries_equal_metrics_of_the_full_record(engine):
    ctrl = controller("proposed")
    rng = np.random.default_rng(11)
    x0 = np.column_stack([rng.uniform(-1.2, 1.2, 6), rng.uniform(-1, 1, 6)])
    x0[0] = [0.004, 0.0]  # inside the band from the start
    opts = dict(threshold=0.01, sample_step=4e-3, window=(0.5, 2.5))
    kw = dict(dt=1e-3, t_final=3.0, record_every=2, engine=engine)
    full = simulate(PEND, ctrl, SIN_REF, DIST, x0, SimulationOptions(**kw))
    summ = simulate(PEND, ctrl, SIN_REF, DIST, x0, SimulationOptions(record=False, **opts, **kw))
    assert summ.ok.all() and summ.info["engine"] == engine
    _assert_summary_is_metrics_of_record(summ, full, opts)
    assert summ.first_entry_time[0] == 0.0
    for i in range(len(x0)):
        assert summ.x1[i] == full.column("x1", i)[-1] and summ.x2[i] == full.column("x2", i)[-1]


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_summary_of_trajectories_that_leave_and_reenter_the_band(engine):
    """A damped oscillator (x'' = -x1 - 0.6 x2 as the disturbance of the open loop): |e1|
    passes the band many times before it stays; one state starts inside and never leaves,
    one starts on the edge of the band."""
    osc = Disturbance("-x1 - 0.6*x2")
    x0 = np.array([[1.0, 0.0], [0.004, 0.0], [0.05, 0.0], [20.0, 0.0], [-3.0, 2.0]])
    opts = dict(threshold=0.05)
    kw = dict(dt=1e-2, t_final=15.0, engine=engine)
    full = simulate(DI, controller("open_loop"), ZERO_REF, osc, x0, SimulationOptions(**kw))
    summ = simulate(DI, controller("open_loop"), ZERO_REF, osc, x0,
                    SimulationOptions(record=False, **opts, **kw))
    _assert_summary_is_metrics_of_record(summ, full, opts)
    first, last = summ.convergence_time("first_entry"), summ.convergence_time("last_exit")
    assert np.all(last[[0, 3, 4]] > first[[0, 3, 4]] + 5.0)  # re-entered after the first
    assert first[1] == last[1] == first[2] == last[2] == 0.0
    rms, peak = summ.steady["last_exit"]
    assert np.all(peak <= 0.05) and np.all(rms < summ.steady["first_entry"][0] + 1e-15)


def test_running_summary_gathers_the_samples_after_the_convergence_time():
    """summary_update on arrays and compiled on floats: the steady-state accumulators hold
    exactly the samples with t >= t_conv of metrics.steady_state, in both modes."""
    thr = 0.01
    t = 4.0 + np.arange(6.0)
    edge = np.nextafter(thr, 1.0)  # the crossing after it rounds onto its own time, t = 5
    cases = np.array([
        [0.001, 0.002, 0.02, 0.003, 0.001, 0.0],   # inside at the start, leaves, comes back
        [0.5, edge, 0.0, 0.0, 0.002, 0.001],       # that outside sample counts
        [0.5, 0.001, 0.5, 0.002, 0.5, 0.003],      # leaves and re-enters
        [0.5, 0.001, 0.002, 0.003, 0.004, 0.5],    # outside at the end: no last exit
        [0.001] * 6,                               # never outside
    ])
    assert convergence_time(t, cases[1], thr) == 5.0
    update = _compiled(summary_update)
    arrays = summary_start(np.zeros(len(cases)))
    floats = [summary_start(0.0) for _ in cases]
    for j in range(t.size):
        arrays = summary_update(arrays, j, t[j], cases[:, j], 0.0, thr, False, False)
        floats = [update(acc, j, t[j], e[j], 0.0, thr, False, False)
                  for acc, e in zip(floats, cases, strict=True)]
    col = {name: SUMMARY_STATE.index(name) for name in SUMMARY_STATE}
    for i, e in enumerate(cases):
        for mode, key in (("first_entry", "fe"), ("last_exit", "le")):
            t_conv = convergence_time(t, e, thr, mode)
            if np.isnan(t_conv):
                continue
            after = e[t >= t_conv]
            want = (np.sum(after * after), after.size, after.max())
            for acc in ([np.broadcast_to(v, (len(cases),))[i] for v in arrays], floats[i]):
                got = [acc[col[f"{key}_{f}"]] for f in ("sq", "n", "max")]
                assert got[1:] == list(want[1:]), (i, mode)
                assert got[0] == pytest.approx(want[0], rel=1e-15), (i, mode)


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_streaming_reports_each_failed_trajectory(engine):
    weak = controller("proposed", k=0.01, alpha2=0.01, beta2=0.01)
    x0 = np.array([[0.5, 0.0], [1.5, 3.0], [0.2, 0.1]])
    kw = dict(dt=2e-3, t_final=2.0, engine=engine)
    summ = simulate(PEND, weak, SIN_REF, DIST, x0, SimulationOptions(record=False, **kw))
    assert list(summ.ok) == [True, False, True]
    assert summ.reasons[1] == "state left the valid region |x1| < pi/2"
    assert 0.0 < summ.fault_time[1] < 2.0 and abs(summ.x1[1]) >= np.pi / 2
    assert np.isnan(summ.tv[1]) and np.isfinite(summ.tv[0])
    assert isinstance(summ.error(1), SimulationError) and summ.error(0) is None
    assert summ.row(1)["status"] == "failed"
    with pytest.raises(SimulationError, match=r"left the valid region.*\(trajectory 1\)") as info:
        simulate(PEND, weak, SIN_REF, DIST, x0, SimulationOptions(**kw))
    assert info.value.t == summ.fault_time[1]


class VanishingParams(PlantParams):
    """No parameters."""


def vanishing_terms(q, t, x1, x2):
    """``f = 0``, ``b = x1``: the gain vanishes at ``x1 = 0``."""
    return 0.0 * x1, x1


jit.jitable(vanishing_terms)


class Vanishing(Plant):
    """A plant whose input gain vanishes at the origin (a test plugin with a kernel)."""

    Params = VanishingParams
    terms = staticmethod(vanishing_terms)


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_vanishing_gain_is_named_by_both_engines(engine):
    plant = Vanishing(VanishingParams())
    ctrl = controller("open_loop", label="free")
    with pytest.raises(SimulationError, match=r"controller 'free': input gain b = 0 vanished "
                                              r"\(\|b\| < 1e-09\) at t = 0 s"):
        simulate(plant, ctrl, ZERO_REF, ZERO_D, [0.0, 1.0],
                 SimulationOptions(dt=1e-3, t_final=5.0, engine=engine))


class Linear(Controller):
    """A plugin with ``control()`` only (no pure law): the numpy path."""

    Params = ControllerParams

    def control(self, c):
        return -c.x1 - c.x2, c.e1


def test_plugin_without_kernel_runs_on_numpy():
    ctrl = Linear(ControllerParams(label="linear"))
    tr = simulate(DI, ctrl, ZERO_REF, ZERO_D, [1.0, 0.0], SimulationOptions(dt=1e-3, t_final=10.0))
    assert tr.info["engine"] == "numpy" and "no pure law" in tr.info["engine_note"]
    with pytest.raises(FfntsmError, match="no compiled kernel"):
        simulate(DI, ctrl, ZERO_REF, ZERO_D, [1.0, 0.0],
                 SimulationOptions(dt=1e-3, t_final=10.0, engine="kernel"))


def test_small_runs_take_the_numpy_loop():
    tr = simulate(DI, controller("proposed"), ZERO_REF, ZERO_D, [1.0, 0.0],
                  SimulationOptions(dt=1e-2, t_final=1.0))
    assert tr.info["engine"] == "numpy" and "quicker" in tr.info["engine_note"]


def test_streaming_batch_does_not_allocate_histories():
    """10^4 initial states at dt = 1e-4: a record would take 10^4 x 501 x 6 x 8 B = 240 MB;
    without one, the memory is the per-trajectory output (27 floats each: 2.2 MB) and the
    Summary's arrays."""
    ctrl = controller("proposed")
    rng = np.random.default_rng(5)
    x0 = np.column_stack([rng.uniform(-1.2, 1.2, 10_000), rng.uniform(-1, 1, 10_000)])
    simulate(PEND, ctrl, SIN_REF, DIST, x0[:2],
             SimulationOptions(dt=1e-4, t_final=0.05, record=False,
                               engine="kernel"))  # compiled (or loaded) outside the measurement
    tracemalloc.start()
    try:
        summ = simulate(PEND, ctrl, SIN_REF, DIST, x0,
                        SimulationOptions(dt=1e-4, t_final=0.05, record=False, engine="kernel"))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert summ.x1.shape == (10_000,)
    assert peak < 5e6, peak


def test_generated_module_binds_the_plugins_as_globals():
    body, needed = kernels.specialized_source()
    assert "def drive(P, Q, M, E, index, Z, x0," in body
    assert "dist(t, y1, v, w)" in body  # the named constants' row, read by the disturbance
    assert "law(p, t, y1, vl," in body and "point_at(p, q, qm, z, t" in body
    assert "mterms(qm, t, y1, y2)" in body  # the nominal model's call, pruned without one
    assert all(mod.startswith("ffntsm_cli.") for mod, _ in needed)


#: A new process's run of the pendulum on the compiled engine; ``s``: the kernel's numba
#: statistics (cache hits and misses) after it.
_KERNEL_RUN = ("from ffntsm_cli.engine.simulate import simulate, SimulationOptions;"
               "from tests.test_kernels import PEND, SIN_REF, DIST, controller;"
               "tr = simulate(PEND, controller('proposed'), SIN_REF, DIST, [1.0, 0.5],"
               " SimulationOptions(dt=1e-3, t_final=5.0, engine='kernel'));"
               "import sys; from ffntsm_cli.engine import kernels;"
               "s = next(iter(kernels._LOADED.values())).drive.stats;")


def test_warm_process_loads_the_kernel_from_the_cache(tmp_path):
    code = (_KERNEL_RUN + "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()),"
            " 'scipy.linalg' in sys.modules)")
    env = {**os.environ, kernels.CACHE_ENV: str(tmp_path)}
    root = os.path.dirname(os.path.dirname(__file__))
    runs = [subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True,
                           text=True, check=True).stdout.split() for _ in range(2)]
    assert runs[0] == ["0", "1", "False"]  # compiled
    assert runs[1] == ["1", "0", "False"]  # loaded; neither imported scipy.linalg (no BLAS)


def test_two_processes_that_need_one_kernel_compile_it_once(tmp_path):
    """Two processes started together on an empty cache (the workers of a sweep, say): the
    lock of ffntsm_cli.model.cache.building makes one compile while the other waits and loads
    what it wrote, so numba misses its cache once in all (without the lock both compile: two
    misses, and the same numbers)."""
    code = (_KERNEL_RUN + "print(sum(s.cache_misses.values()), repr(float(tr.x1.ravel()[-1])))")
    env = {**os.environ, kernels.CACHE_ENV: str(tmp_path)}
    root = os.path.dirname(os.path.dirname(__file__))
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, cwd=root, text=True,
                              stdout=subprocess.PIPE) for _ in range(2)]
    outs = [p.communicate(timeout=900)[0].split() for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    assert sorted(int(o[0]) for o in outs) == [0, 1]
    assert outs[0][1] == outs[1][1]  # the same machine code: the same final state
    assert sorted(p.name for p in (tmp_path / "__pycache__").glob("*.lock")) == [
        next(tmp_path.glob("ffntsm_kernel_*.py")).stem + ".lock"]


def test_numba_finds_blas_when_a_function_first_needs_it():
    """jit.defer_blas_probe: the array math is loaded without scipy.linalg, with BLAS chosen
    for np.dot as numba's own check would (scipy is installed), and numba's BLAS and LAPACK
    functions still work: the real check runs when the first of them is compiled."""
    code = ("import sys; import numpy as np; import numba; from ffntsm_cli.model import jit;"
            "print(jit.defer_blas_probe(), 'scipy.linalg' in sys.modules);"
            "import numba.np.arraymath as am; print(am._HAVE_BLAS, jit.defer_blas_probe());"
            "a = np.array([[3.0, 1.0], [1.0, 2.0]]); v = np.array([1.0, -2.0]);"
            "dot = numba.njit(lambda x, y: np.dot(x, y));"
            "solve = numba.njit(lambda m, y: np.linalg.solve(m, y));"
            "x = solve(a, v);"
            "print(dot(v, v) == 5.0, bool(np.allclose(a @ x, v)), 'scipy.linalg' in sys.modules)")
    root = os.path.dirname(os.path.dirname(__file__))
    lines = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                           text=True, check=True).stdout.split("\n")
    assert lines[:3] == ["True False", "True False", "True True True"]


# -- a damaged or unwritable cache: the compiled engine still runs, and the note says why ----

def _fresh_kernel_tables(monkeypatch):
    for table in ("_LOADED", "_FAILED", "_NOTES"):
        monkeypatch.setattr(kernels, table, {}, raising=False)


def _pendulum_kernel_files(base):
    ck, pk = controller("proposed").kernel(), PEND.kernel()
    name, _ = kernels.module_source(ck.law, pk.terms, pk.valid, pk.first_order,
                                    DIST.kernel_source(), (ck.params.size, pk.params.size, 0))
    return name, sorted((base / "__pycache__").glob(f"{name}.*.nb[ic]"))


def _pendulum_run():
    """2 s of the proposed controller on the pendulum: enough work for the kernel (auto)."""
    return simulate(PEND, controller("proposed"), SIN_REF, DIST, [1.0, 0.5],
                    SimulationOptions(dt=1e-3, t_final=2.0))


def _damage(kind, files):
    nbi = next(f for f in files if f.suffix == ".nbi")
    nbc = next(f for f in files if f.suffix == ".nbc")
    if kind == "truncated .nbc":
        nbc.write_bytes(nbc.read_bytes()[:1000])
    else:
        nbi.write_bytes(b"garbage, not a pickle\n")


@pytest.mark.parametrize("kind", ["truncated .nbc", "garbage .nbi"])
def test_a_damaged_cache_entry_is_compiled_again_with_the_same_numbers(tmp_path, monkeypatch,
                                                                      kind):
    """A healthy run's numbers (compiled once, in the session's cache) are the reference; the
    same kernel copied into a fresh cache and damaged must give them again, bit for bit (the
    same machine code runs the same operations), on the compiled engine, and leave files that
    the next process loads."""
    healthy = _pendulum_run()
    assert healthy.info["engine"] == "kernel"
    base = tmp_path / "k"
    shutil.copytree(kernels.cache_dir(), base,
                    ignore=lambda d, names: [n for n in names if n == "expressions"])
    name, files = _pendulum_kernel_files(base)
    assert len(files) == 2
    _damage(kind, files)
    monkeypatch.setenv(kernels.CACHE_ENV, str(base))
    _fresh_kernel_tables(monkeypatch)
    repaired = _pendulum_run()
    assert repaired.info["engine"] == "kernel", repaired.info
    assert repaired.info["engine_note"].startswith("compiled again: the cached entry failed")
    for field in ("x1", "x2", "u", "s"):
        np.testing.assert_array_equal(getattr(repaired, field), getattr(healthy, field))
    _fresh_kernel_tables(monkeypatch)
    assert _pendulum_run().info["engine_note"] == "loaded from the kernel cache"


def test_a_cache_that_cannot_be_written_compiles_in_memory(tmp_path, monkeypatch):
    """A full disk (ENOSPC on every write into the cache, numba's included): the kernel is
    compiled in memory, the numbers are the healthy run's, and no file is left half-written."""
    import errno
    import pathlib

    from numba.core import caching

    healthy = _pendulum_run()
    base = tmp_path / "k"
    monkeypatch.setenv(kernels.CACHE_ENV, str(base))
    kernels.cache_dir()  # the directories exist; the disk is full from here on
    write_text = pathlib.Path.write_text

    def full(self, *args, **kwargs):
        if base in self.parents:
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return write_text(self, *args, **kwargs)

    def full_numba(self, filepath):
        raise OSError(errno.ENOSPC, "No space left on device", filepath)

    monkeypatch.setattr(pathlib.Path, "write_text", full)
    monkeypatch.setattr(caching.IndexDataCacheFile, "_open_for_write", full_numba)
    _fresh_kernel_tables(monkeypatch)
    tr = _pendulum_run()
    assert tr.info["engine"] == "kernel", tr.info
    assert tr.info["engine_note"].startswith(f"compiled in memory: the kernel cache {base} "
                                             "could not be written (OSError")
    for field in ("x1", "x2", "u", "s"):
        np.testing.assert_array_equal(getattr(tr, field), getattr(healthy, field))
    assert [p for p in base.rglob("*") if p.is_file()] == []
