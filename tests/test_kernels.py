"""The compiled engine: pure functions compiled vs on arrays, kernel vs numpy loop, batches vs
single runs, summaries vs full records, faults per trajectory, memory, fallback, cache."""

import os
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

from ffntsm_cli import jit, kernels
from ffntsm_cli.controllers.base import Controller, ControllerParams
from ffntsm_cli.errors import FfntsmError, SimulationError
from ffntsm_cli.metrics import compute_metrics
from ffntsm_cli.plants.base import Plant, PlantParams
from ffntsm_cli.plants.double_integrator import DoubleIntegrator, DoubleIntegratorParams
from ffntsm_cli.plants.pendulum import InvertedPendulum, InvertedPendulumParams
from ffntsm_cli.plants.sliding import SlidingDynamics, SlidingDynamicsParams
from ffntsm_cli.registry import CONTROLLERS, config_model, create, plugins
from ffntsm_cli.signals import Disturbance, Reference
from ffntsm_cli.simulate import simulate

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
    runs = {e: simulate(PEND, ctrl, SIN_REF, DIST, [1.0, 0.5], dt=1e-3, t_final=3.0, engine=e)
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
    kw = dict(dt=2e-3, t_final=1.0, integrator=scheme[0], control_update=scheme[1],
              engine="kernel")
    batch = simulate(PEND, ctrl, SIN_REF, DIST, x0, threads=2, **kw)
    for i in range(len(x0)):
        one = simulate(PEND, ctrl, SIN_REF, DIST, x0[i], **kw)
        for name in ("x1", "x2", "e1", "e2", "s", "u"):
            assert np.array_equal(batch.column(name, i), one.column(name)), (i, name)


def test_first_order_plant_kernel_matches_numpy():
    plant = SlidingDynamics(SlidingDynamicsParams(m2=7 / 9))
    ctrl = controller("open_loop")
    x0 = np.array([[1.0, 0.0], [-2.5, 0.0]])
    a = simulate(plant, ctrl, ZERO_REF, ZERO_D, x0, dt=1e-3, t_final=3.0, engine="kernel")
    b = simulate(plant, ctrl, ZERO_REF, ZERO_D, x0, dt=1e-3, t_final=3.0, engine="numpy")
    for name in ("x1", "x2", "e1", "e2", "s", "u"):
        assert np.allclose(a.column(name, 1), b.column(name, 1), rtol=RTOL, atol=1e-15)


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_summaries_equal_metrics_of_the_full_record(engine):
    ctrl = controller("proposed")
    rng = np.random.default_rng(11)
    x0 = np.column_stack([rng.uniform(-1.2, 1.2, 6), rng.uniform(-1, 1, 6)])
    x0[0] = [0.004, 0.0]  # inside the band from the start
    opts = dict(threshold=0.01, sample_step=4e-3, window=(0.5, 2.5))
    kw = dict(dt=1e-3, t_final=3.0, record_every=2, engine=engine)
    full = simulate(PEND, ctrl, SIN_REF, DIST, x0, **kw)
    summ = simulate(PEND, ctrl, SIN_REF, DIST, x0, record=False, **opts, **kw)
    assert summ.ok.all()
    for i in range(len(x0)):
        m = compute_metrics(full.t, full.column("e1", i), full.column("u", i), full.dt,
                            mode="first_entry", **opts)
        for key in summ.METRICS:
            want, got = m[key], getattr(summ, key)[i]
            assert (np.isnan(want) and np.isnan(got)) or got == pytest.approx(want, rel=1e-12), (
                i, key)
        assert summ.x1[i] == full.column("x1", i)[-1] and summ.x2[i] == full.column("x2", i)[-1]


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_streaming_reports_each_failed_trajectory(engine):
    weak = controller("proposed", k=0.01, alpha2=0.01, beta2=0.01)
    x0 = np.array([[0.5, 0.0], [1.5, 3.0], [0.2, 0.1]])
    kw = dict(dt=2e-3, t_final=2.0, engine=engine)
    summ = simulate(PEND, weak, SIN_REF, DIST, x0, record=False, **kw)
    assert list(summ.ok) == [True, False, True]
    assert summ.reasons[1] == "state left the valid region |x1| < pi/2"
    assert 0.0 < summ.fault_time[1] < 2.0 and abs(summ.x1[1]) >= np.pi / 2
    assert np.isnan(summ.tv[1]) and np.isfinite(summ.tv[0])
    assert isinstance(summ.error(1), SimulationError) and summ.error(0) is None
    assert summ.row(1)["status"] == "failed"
    with pytest.raises(SimulationError, match=r"left the valid region.*\(trajectory 1\)") as info:
        simulate(PEND, weak, SIN_REF, DIST, x0, **kw)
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
        simulate(plant, ctrl, ZERO_REF, ZERO_D, [0.0, 1.0], dt=1e-3, t_final=5.0, engine=engine)


class Linear(Controller):
    """A plugin with ``control()`` only (no pure law): the numpy path."""

    Params = ControllerParams

    def control(self, c):
        return -c.x1 - c.x2, c.e1


def test_plugin_without_kernel_runs_on_numpy():
    ctrl = Linear(ControllerParams(label="linear"))
    tr = simulate(DI, ctrl, ZERO_REF, ZERO_D, [1.0, 0.0], dt=1e-3, t_final=10.0)
    assert tr.info["engine"] == "numpy" and "no pure law" in tr.info["engine_note"]
    with pytest.raises(FfntsmError, match="no compiled kernel"):
        simulate(DI, ctrl, ZERO_REF, ZERO_D, [1.0, 0.0], dt=1e-3, t_final=10.0, engine="kernel")


def test_small_runs_take_the_numpy_loop():
    tr = simulate(DI, controller("proposed"), ZERO_REF, ZERO_D, [1.0, 0.0], dt=1e-2, t_final=1.0)
    assert tr.info["engine"] == "numpy" and "quicker" in tr.info["engine_note"]


def test_streaming_batch_does_not_allocate_histories():
    """10^4 initial states at dt = 1e-4: a record would take 10^4 x 501 x 6 x 8 B = 240 MB."""
    ctrl = controller("proposed")
    rng = np.random.default_rng(5)
    x0 = np.column_stack([rng.uniform(-1.2, 1.2, 10_000), rng.uniform(-1, 1, 10_000)])
    simulate(PEND, ctrl, SIN_REF, DIST, x0[:2], dt=1e-4, t_final=0.05, record=False,
             engine="kernel")  # compiled (or loaded) outside the measurement
    tracemalloc.start()
    try:
        summ = simulate(PEND, ctrl, SIN_REF, DIST, x0, dt=1e-4, t_final=0.05, record=False,
                        engine="kernel")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert summ.x1.shape == (10_000,)
    assert peak < 12e6, peak


def test_generated_module_binds_the_plugins_as_globals():
    body, needed = kernels.specialized_source()
    assert "def drive(p, q, x0," in body
    assert "law(p, t, y1, v," in body and "point_at(p, q, t" in body
    assert all(mod.startswith("ffntsm_cli.") for mod, _ in needed)


def test_warm_process_loads_the_kernel_from_the_cache(tmp_path):
    code = ("from ffntsm_cli.simulate import simulate;"
            "from tests.test_kernels import PEND, SIN_REF, DIST, controller;"
            "tr = simulate(PEND, controller('proposed'), SIN_REF, DIST, [1.0, 0.5], dt=1e-3,"
            " t_final=5.0, engine='kernel');"
            "import sys; from ffntsm_cli import kernels;"
            "m = next(iter(kernels._LOADED.values()));"
            "s = m.drive.stats;"
            "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))")
    env = {**os.environ, kernels.CACHE_ENV: str(tmp_path)}
    root = os.path.dirname(os.path.dirname(__file__))
    runs = [subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True,
                           text=True, check=True).stdout.split() for _ in range(2)]
    assert runs[0] == ["0", "1"]  # compiled
    assert runs[1] == ["1", "0"]  # loaded
