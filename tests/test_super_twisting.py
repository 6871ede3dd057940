"""The super-twisting law with its integral state, on the double integrator ``x1'' = u + d``
integrated here by a small RK4 of its own (independent of the engine): s reaches 0 in finite
time, v is the integral of -k2 sign(s), v estimates -d; Levant's gain condition in closed form;
compiled law equals numpy law. Then the same claims on ffntsm's engine, which carries v as the
controller's state (both control updates, kernel and numpy paths), and a config with
``type: super_twisting`` run by the CLI."""

import csv
import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model import jit
from ffntsm_cli.model.controllers.base import ControlInput
from ffntsm_cli.model.controllers.super_twisting import (
    SuperTwisting,
    SuperTwistingParams,
    super_twisting_condition,
    super_twisting_law,
    super_twisting_rate_bound,
)
from ffntsm_cli.model.plants.double_integrator import DoubleIntegrator, DoubleIntegratorParams
from ffntsm_cli.model.signals import Disturbance, Reference

numba = pytest.importorskip("numba")

DT, T_FINAL = 1e-5, 3.0
PARAMS = SuperTwistingParams(label="st")
P = tuple(SuperTwisting(PARAMS).law_params())


@pytest.fixture(scope="module")
def closed_loop():
    """``x1'' = u + D sin(om t)`` tracking ``x1d = 0.5 sin t`` from ``(1, 0)``: RK4 with the
    input held over each step (sampled control, as the engine's default), the state ``v``
    advanced with its derivative held. Returns ``t, s, v, d`` where ``s`` is recomputed here
    from the errors, not taken from the law."""
    jit.register_all()
    law = numba.njit(**jit.JIT_OPTIONS)(super_twisting_law)

    @numba.njit(**jit.JIT_OPTIONS)
    def run(p, D, om):
        n = int(round(T_FINAL / DT))
        x1, x2, v = 1.0, 0.0, 0.0
        s_rec, v_rec, d_rec = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
        for k in range(n + 1):
            t = k * DT
            r, dr, ddr = 0.5 * np.sin(t), 0.5 * np.cos(t), -0.5 * np.sin(t)
            u, _, dz = law(p, t, x1, x2, x1 - r, x2 - dr, r, dr, ddr, 0.0, 1.0, (v,))
            s_rec[k] = (x2 - dr) + p[0] * (x1 - r)
            v_rec[k], d_rec[k] = v, D * np.sin(om * t)
            if k == n:
                break
            h = 0.5 * DT  # RK4 of (x1, x2)' = (x2, u + d(t))
            a1, b1 = x2, u + D * np.sin(om * t)
            a2, b2 = x2 + h * b1, u + D * np.sin(om * (t + h))
            a3, b3 = x2 + h * b2, b2
            a4, b4 = x2 + DT * b3, u + D * np.sin(om * (t + DT))
            x1 += DT / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            x2 += DT / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
            v += DT * dz[0]  # RK4 of a held derivative
        return s_rec, v_rec, d_rec

    def sim(D=0.0, om=1.0, p=P):
        s, v, d = run(p, D, om)
        return DT * np.arange(s.size), s, v, d

    return sim


def _last_exit(t, s, level):
    return t[np.flatnonzero(np.abs(s) > level)[-1]]


def test_s_reaches_zero_in_finite_time_without_disturbance(closed_loop):
    """``|s| < 1e-6`` from some instant on, well before the end. Finite time, not
    asymptotic: each further factor of 100 in ``|s|`` takes ten times less time (the
    super-twisting loop is homogeneous, ``s`` of degree 2 and time of degree 1), where an
    exponential convergence would take the same time per factor."""
    t, s, _, _ = closed_loop()
    t6 = _last_exit(t, s, 1e-6)
    assert t6 < 0.5 * T_FINAL and np.all(np.abs(s[t > t6]) < 1e-6)
    t2, t4 = _last_exit(t, s, 1e-2), _last_exit(t, s, 1e-4)
    assert (t6 - t4) < 0.3 * (t4 - t2), (t2, t4, t6)


def test_v_is_the_integral_of_minus_k2_sign_s(closed_loop):
    """The trapezoid of ``-k2 sign(s_k)`` (``s`` from the errors) equals ``v`` up to its end
    correction, at most ``k2 dt`` (``v`` holds each sample's derivative over the step)."""
    t, s, v, _ = closed_loop()
    g = -PARAMS.k2 * np.sign(s)
    trapezoid = np.concatenate([[0.0], np.cumsum(0.5 * DT * (g[1:] + g[:-1]))])
    assert np.max(np.abs(v - trapezoid)) <= PARAMS.k2 * DT * (1 + 1e-6)
    assert np.max(np.abs(v)) > 100 * PARAMS.k2 * DT  # v did move: the check has teeth


def test_with_a_disturbance_of_bounded_rate_v_estimates_minus_d(closed_loop):
    """``d = sin(5 t)``: ``|d'| <= 5``, inside Levant's condition for the default gains. ``s``
    still reaches 0 in finite time, and on ``s = 0`` the integral state cancels the
    disturbance, ``v = -d`` (to the order of ``k2 dt``)."""
    D, om = 1.0, 5.0
    assert super_twisting_condition(PARAMS.k1, PARAMS.k2, D * om)
    t, s, v, d = closed_loop(D, om)
    t6 = _last_exit(t, s, 1e-6)
    assert t6 < 0.5 * T_FINAL
    late = t > t6 + 0.1
    assert np.max(np.abs(v[late] + d[late])) < 10 * PARAMS.k2 * DT
    assert np.max(np.abs(d[late])) > 0.99  # the disturbance is not small there


def test_levant_condition_and_its_rate_bound():
    """The rate bound solves the condition's quadratic: the condition holds just below it and
    fails just above; it is below ``k2``; the defaults cover ``|d'|`` up to about 7.6."""
    for k1, k2 in ((15.0, 10.0), (1.5, 1.1), (3.0, 50.0), (100.0, 1.0)):
        c = super_twisting_rate_bound(k1, k2)
        assert 0 < c < k2
        assert super_twisting_condition(k1, k2, c * (1 - 1e-9))
        assert not super_twisting_condition(k1, k2, c * (1 + 1e-9))
        assert math.isclose(k1 * k1 * (k2 - c), 4 * c * (k2 + c), rel_tol=1e-9)
    assert round(super_twisting_rate_bound(PARAMS.k1, PARAMS.k2), 1) == 7.6
    assert super_twisting_condition(1e-3, 1e-3, 0.0)
    # Levant's recommended k1 = 1.5 sqrt(C), k2 = 1.1 C lies outside the 1998 set
    assert not super_twisting_condition(1.5 * math.sqrt(4.0), 1.1 * 4.0, 4.0)


def test_compiled_law_equals_numpy_law():
    rng = np.random.default_rng(5)
    n = 300
    e1, e2, v, f = rng.normal(size=(4, n))
    e2[:30] = -PARAMS.c * e1[:30]  # s = 0: no sign, no root
    b = rng.uniform(0.5, 2.0, n)
    cols = (np.full(n, 0.1), e1 + 0.3, e2 + 0.2, e1, e2, np.full(n, 0.3), np.full(n, 0.2),
            np.full(n, -0.1), f, b)
    u, s, (dv,) = super_twisting_law(P, *cols, (v,))
    assert np.all(dv[:30] == 0.0)
    assert np.allclose(u[:30], -(f[:30] + 0.1 + PARAMS.c * e2[:30] - v[:30]) / b[:30],
                       rtol=1e-15, atol=1e-15)
    jit.register_all()
    claw = numba.njit(**jit.JIT_OPTIONS)(super_twisting_law)
    got = [claw(P, *(float(c[i]) for c in cols), (float(v[i]),)) for i in range(n)]
    cu, cs, cdv = (np.array(col) for col in zip(*[(a, b_, dz[0]) for a, b_, dz in got],
                                                strict=True))
    np.testing.assert_array_max_ulp(cu, u, maxulp=4)
    assert np.array_equal(cs, s) and np.array_equal(cdv, dv)


def test_params_and_controller():
    with pytest.raises(ValidationError, match=r"0 < k2 \(super-twisting"):
        SuperTwistingParams(label="st", k2=-1)
    with pytest.raises(ValidationError, match="Extra inputs"):
        SuperTwistingParams(label="st", gamma=1)
    st = SuperTwisting(SuperTwistingParams(label="st", c=3.0, k1=2.0, k2="1/2"))
    assert st.law_params() == [3.0, 2.0, 0.5]
    assert st.state_names == ("v",) and st.initial_state() == [0.0]
    assert st.surface(1.0, 2.0) == 5.0 and st.bound() is None
    kernel = st.kernel()  # the pure law, called by the engine with the state it carries
    assert kernel.law is super_twisting_law and kernel.params.tolist() == [3.0, 2.0, 0.5]
    one = np.ones(1)
    with pytest.raises(NotImplementedError, match="internal state"):
        st.control(ControlInput(0.0, *(one,) * 9))


# ------------------------------------------------------------------------------------------
# The registered controller on the engine: ffntsm's fixed-step loop carries v (engine/loop.py)

DI = DoubleIntegrator(DoubleIntegratorParams())
ST = SuperTwisting(PARAMS)


def _engine(dt, t_final, d="0", control_update="sampled", engine="kernel"):
    """The engine's closed loop ``x1'' = u + d`` from ``(1, 0)`` to ``x1d = 0``: ``t``, the
    recorded ``s`` and ``v`` (1-D) and the trajectory."""
    opts = SimulationOptions(dt=dt, t_final=t_final, control_update=control_update,
                             engine=engine)
    tr = simulate(DI, ST, Reference("0"), Disturbance(d), [1.0, 0.0], opts)
    assert tr.info["engine"] == engine and set(tr.state) == {"v"}
    return tr.t, tr.s[:, 0], tr.state["v"][:, 0], tr


def _cycle_level(dt):
    """Twice the amplitude ``(k1 dt)^2 / 4`` of the sampled loop's two-sample cycle: with
    ``s_(k+1) = s_k + dt (-k1 |s_k|^(1/2) sign(s_k) + w)`` and ``s_(k+1) = -s_k``,
    ``2 |s| = k1 dt |s|^(1/2)``."""
    return (PARAMS.k1 * dt) ** 2 / 2


@pytest.mark.parametrize("control_update", ["sampled", "continuous"])
def test_engine_brings_s_to_zero_in_finite_time_and_keeps_it(control_update):
    """``|s|`` falls below the sampling level ``(k1 dt)^2 / 2`` well before the end and stays
    there. Finite time: the time from ``|s| = 10^-2`` to ``10^-3``, ``10^-4``, ``10^-5`` shrinks
    by about ``10^(1/2)`` per decade (homogeneity: ``s`` of degree 2, time of degree 1), where
    an exponential convergence would take the same time per decade."""
    dt, t_final = 1e-4, 2.0
    t, s, _, _ = _engine(dt, t_final, control_update=control_update)
    level = _cycle_level(dt)
    t_in = _last_exit(t, s, level)
    assert t_in < 0.5 * t_final and np.all(np.abs(s[t > t_in]) <= level)
    t2, t3, t4, t5 = (_last_exit(t, s, 10.0**-k) for k in (2, 3, 4, 5))
    assert t2 < t3 < t4 < t5 <= t_in
    assert (t4 - t3) < 0.5 * (t3 - t2) and (t5 - t4) < 0.5 * (t4 - t3), (t2, t3, t4, t5)


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_engine_v_is_the_sum_of_the_held_minus_k2_sign_s(engine):
    """Sampled control: ``v`` is a discrete-time integrator on the sample clock,
    ``v_(k+1) = v_k + dt (-k2 sign(s_k))`` with ``s_k`` the recorded surface. The cumulative
    sum of ``dt (-k2 sign(s_k))`` performs the same floating-point operations in the same
    order, so the two are equal to the bit."""
    dt = 1e-3
    t, s, v, _ = _engine(dt, 2.0, engine=engine)
    held = dt * (-PARAMS.k2 * np.sign(s[:-1]))
    np.testing.assert_array_equal(v, np.concatenate([[0.0], np.cumsum(held)]))
    assert np.max(np.abs(v)) > 100 * PARAMS.k2 * dt  # v did move: the check has teeth
    assert np.count_nonzero(np.diff(np.sign(s))) > 100  # and s switched (sliding)


def test_engine_continuous_v_steps_are_rk4_sums_of_plus_minus_k2():
    """Continuous control: ``v`` is one more RK4 state, ``v_(k+1) = v_k + dt/6 (a + 2 b + 2 c +
    d)`` with each stage derivative ``-k2 sign(s)`` in ``{-k2, 0, k2}``: every step is an
    integer multiple ``m`` of ``k2 dt / 6`` with ``|m| <= 6`` (to the rounding of ``v``), and
    ``m = -6 sign(s_k)`` where ``s`` keeps its sign through the step (``|s|`` above the most
    it moves in one step)."""
    dt = 1e-4
    _, s, v, _ = _engine(dt, 1.0, control_update="continuous")
    m = np.diff(v) / (PARAMS.k2 * dt / 6)
    tol = 8 * np.finfo(float).eps * np.max(np.abs(v)) / (PARAMS.k2 * dt / 6)
    assert np.max(np.abs(m - np.round(m))) <= tol and np.max(np.abs(m)) <= 6 + tol
    reach = np.abs(s[:-1]) > 2 * np.max(np.abs(np.diff(s)))
    assert np.count_nonzero(reach) > 1000
    np.testing.assert_allclose(m[reach], -6 * np.sign(s[:-1][reach]), rtol=0, atol=tol)


def test_engine_v_converges_to_minus_a_constant_disturbance():
    """``d`` constant: on the sampled sliding cycle ``|s| <= S = (k1 dt)^2 / 2``, and the loop
    ``s_(k+1) - s_k = dt (-k1 |s_k|^(1/2) sign(s_k) + v_k + d) + O(c dt^2)`` (the double
    integrator with ``u`` held) bounds ``|v + d|`` by ``2 S / dt + k1 S^(1/2) < 2 k1^2 dt``:
    ``v`` converges to ``-d`` at first order in ``dt`` (the error shrinks tenfold with
    ``dt``). Measured: ``|v + d| <= k2 dt``. On the numpy loop: each constant would be a
    kernel compiled for this test alone (issue 15); test_kernel_and_numpy_paths_agree checks
    that the kernel runs the same loop."""
    for d in (0.7, -2.0):
        err = {}
        for dt in (1e-3, 1e-4):
            t, s, v, _ = _engine(dt, 2.0, d=str(d), engine="numpy")
            late = t > 1.0
            assert np.max(np.abs(s[late])) <= _cycle_level(dt)
            err[dt] = np.max(np.abs(v[late] + d))
            assert err[dt] < 2 * PARAMS.k1**2 * dt and err[dt] < 0.1 * abs(d), (d, dt, err)
        assert err[1e-3] > 5 * err[1e-4], err


@pytest.mark.parametrize("control_update", ["sampled", "continuous"])
def test_kernel_and_numpy_paths_agree(control_update):
    """The compiled kernel and the numpy loop run the same law and steps, but numba's and
    numpy's ``sin``, ``pow`` may differ in the last bit: every signal and ``v`` agree within
    ``1e-9`` of the signal's range (a sign decision taken differently near ``s = 0`` would move
    ``v`` by ``2 k2 dt = 0.02``)."""
    runs = {e: _engine(1e-3, 3.0, d="0.5*sin(2*t)", control_update=control_update, engine=e)[3]
            for e in ("kernel", "numpy")}
    for name in ("x1", "x2", "s", "u"):
        a, b = runs["kernel"].column(name), runs["numpy"].column(name)
        assert np.max(np.abs(a - b)) <= 1e-9 * np.ptp(b), name
    a, b = runs["kernel"].state["v"], runs["numpy"].state["v"]
    assert np.max(np.abs(a - b)) <= 1e-9 * np.ptp(b)


ST_CONFIG = """\
name: st
plant: {type: double_integrator}
reference: "0"
disturbance: "0.5*sin(2*t)"
initial_state: {x1: 2.0, x2: -1.0}
controllers:
  - {type: super_twisting, label: st, k1: 12}
simulation: {dt: 0.001, t_final: 3}
"""


def test_a_config_with_type_super_twisting_runs_on_both_engines(tmp_path, monkeypatch):
    """``ffntsm run`` on the registered type: the numba kernel, and the numpy loop with
    ``FFNTSM_ENGINE=numpy``, give the same metrics (within the paths' rounding)."""
    from typer.testing import CliRunner

    from ffntsm_cli.cli.main import app

    from .conftest import same_number, write

    cfg, rows = write(tmp_path, ST_CONFIG), {}
    for engine, env in (("numba", ""), ("numpy", "numpy")):
        monkeypatch.setenv("FFNTSM_ENGINE", env)
        out = tmp_path / engine
        res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
        assert res.exit_code == 0, res.output
        manifest = json.loads((out / "manifest.json").read_text())
        assert manifest["engines"]["st"]["engine"] == engine
        with (out / "metrics.csv").open() as fh:
            rows[engine] = next(csv.DictReader(fh))
    assert rows["numba"]["status"] == "ok" and rows["numba"]["controller"] == "super_twisting"
    assert float(rows["numba"]["convergence_time"]) < 3.0
    for key, value in rows["numba"].items():
        assert same_number(value, rows["numpy"][key]), key
