"""The controllers' nominal model (``model:``) against the true plant (``plant:``), issue 12.

With a model the law gets the model's ``f^, b^`` and the plant is integrated with its own
``f, b``. On the double integrator ``x1'' = b u`` with the linear law
``u = -(f^ + k1 e1 + k2 e2) / b^`` and a model gain ``b^ = 2 b`` the algebra predicts the
closed loop ``x1'' = -(k1 x1 + k2 x2) / 2``, a linear system ``x' = A x`` solved in closed form
with ``scipy.linalg.expm``; the engine's loop is checked against it (and against the exact
sampled-data recursion), without a model it is the loop it was (to the bit), both engines agree
on a mismatched pendulum, and every bad ``model:`` is a one-line error naming its field.
"""

from __future__ import annotations

import filecmp
import math

import numpy as np
import pytest
import yaml
from scipy.linalg import expm

from ffntsm_cli.api import run
from ffntsm_cli.config import load_experiment
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model.controllers.base import Controller, ControllerParams
from ffntsm_cli.model.errors import ConfigError, FfntsmError
from ffntsm_cli.model.jit import jitable
from ffntsm_cli.model.params import Number
from ffntsm_cli.model.plants.double_integrator import DoubleIntegrator, DoubleIntegratorParams
from ffntsm_cli.model.plants.pendulum import InvertedPendulum, InvertedPendulumParams
from ffntsm_cli.model.plants.sliding import SlidingDynamics, SlidingDynamicsParams
from ffntsm_cli.model.signals import Disturbance, Reference
from tests.conftest import CONFIGS, ROOT, write
from tests.test_kernels import DIST, PEND, SIN_REF, controller

K1, K2 = 4.0, 4.0
B = 1.5  # the true input gain; the model's is 2 B
X0 = np.array([1.0, -0.5])
ZERO_REF, ZERO_D = Reference("0"), Disturbance("0")


class LinearParams(ControllerParams):
    """Gains of :class:`Linear`."""

    k1: Number = K1
    k2: Number = K2


@jitable
def linear_law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b):
    """``u = (x1d'' - f - k1 e1 - k2 e2) / b``, ``s = k1 e1 + k2 e2`` (``f, b``: the model's)."""
    s = p[0] * e1 + p[1] * e2
    return (ddx1d - f - s) / b, s


class Linear(Controller):
    """A linear feedback-linearising law, a plugin of this test (pure: both engines)."""

    Params = LinearParams
    law = staticmethod(linear_law)
    law_fields = ("k1", "k2")

    def surface(self, e1, e2):
        return self.params.k1 * e1 + self.params.k2 * e2


LAW = Linear(LinearParams(label="linear"))
TRUE = DoubleIntegrator(DoubleIntegratorParams(b=B))
MODEL = DoubleIntegrator(DoubleIntegratorParams(b=2 * B))
#: The closed loop the algebra predicts: x2' = B u = -(k1 x1 + k2 x2) B / (2 B).
A = np.array([[0.0, 1.0], [-K1 / 2, -K2 / 2]])


def _run(engine, control_update="continuous", dt=1e-2, t_final=5.0, model=MODEL, plant=TRUE):
    return simulate(plant, LAW, ZERO_REF, ZERO_D, X0,
                    SimulationOptions(dt=dt, t_final=t_final, engine=engine,
                                      control_update=control_update), model=model)


def _states(tr):
    return np.vstack([tr.column("x1"), tr.column("x2")])


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_a_doubled_model_gain_halves_the_closed_loop_gains(engine):
    """RK4 with ``u`` re-evaluated at every stage integrates ``x' = A x`` exactly as RK4 does:
    its step matrix is ``R = sum_{j<=4} (h A)^j / j!``. Against the closed form
    ``expm(A t) x0`` the global error is bounded by
    ``n K ||exp(hA) - R|| max|x| <= n K (h ||A||)^5 / 5! e^(h ||A||) max|x|`` (``K``: the largest
    ``||R^m||`` over the run), and the measured error stays below it."""
    h, t_final = 1e-2, 5.0
    tr = _run(engine, dt=h, t_final=t_final)
    x = _states(tr)
    n = x.shape[1] - 1
    R = sum(np.linalg.matrix_power(h * A, j) / math.factorial(j) for j in range(5))
    rk4 = np.empty_like(x)
    rk4[:, 0] = X0
    for k in range(n):
        rk4[:, k + 1] = R @ rk4[:, k]
    # the engine's loop is RK4 of the predicted closed loop, to rounding
    assert np.max(np.abs(x - rk4)) < 1e-12
    exact = np.stack([expm(A * t) @ X0 for t in tr.t], axis=1)
    norm_a = np.linalg.norm(A, 2)
    powers = [np.linalg.norm(np.linalg.matrix_power(R, m), 2) for m in range(n + 1)]
    bound = (n * max(powers) * (h * norm_a) ** 5 / 120 * math.exp(h * norm_a)
             * np.max(np.linalg.norm(exact, axis=0)))
    err = np.max(np.abs(x - exact))
    assert err < bound
    # the law saw b^ = 2 B: with the true gain the loop would be x1'' = -(k1 x1 + k2 x2)
    full = np.stack([expm(np.array([[0.0, 1.0], [-K1, -K2]]) * t) @ X0 for t in tr.t], axis=1)
    assert np.max(np.abs(x - full)) > 1e4 * bound
    # fourth order: halving the step divides the error by about 2^4
    half = _run(engine, dt=h / 2, t_final=t_final)
    exact_half = np.stack([expm(A * t) @ X0 for t in half.t], axis=1)
    ratio = err / np.max(np.abs(_states(half) - exact_half))
    assert 12 < ratio < 20, ratio
    # the control is the law on the model's gain
    np.testing.assert_allclose(tr.column("u"), -(K1 * x[0] + K2 * x[1]) / (2 * B), rtol=1e-12,
                               atol=1e-14)


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_sampled_control_is_the_exact_zero_order_hold_recursion(engine):
    """With ``u`` held over a step the plant ``x1'' = B u`` is a polynomial of degree 2 in
    time, which RK4 integrates exactly: the loop is ``x_{k+1} = Phi x_k + Gamma u_k``, ``Phi =
    [[1, h], [0, 1]]``, ``Gamma = B [h^2/2, h]``, ``u_k = -(k1 x1 + k2 x2)_k / (2 B)``."""
    h = 2e-2
    tr = _run(engine, control_update="sampled", dt=h, t_final=4.0)
    x = _states(tr)
    phi, gamma = np.array([[1.0, h], [0.0, 1.0]]), B * np.array([h * h / 2, h])
    want = np.empty_like(x)
    want[:, 0] = X0
    for k in range(x.shape[1] - 1):
        u = -(K1 * want[0, k] + K2 * want[1, k]) / (2 * B)
        want[:, k + 1] = phi @ want[:, k] + gamma * u
    assert np.max(np.abs(x - want)) < 1e-12


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_a_model_of_another_plugin_gives_the_law_its_terms(engine):
    """The model may be another plugin of the same order: the recorded input is the law on the
    pendulum's ``f^(x), b^(x)`` at the recorded states, while the states follow the double
    integrator (``x2 = x1'``, ``x2' = B u`` with ``u`` held: sampled control)."""
    pend = InvertedPendulum(InvertedPendulumParams())
    tr = _run(engine, control_update="sampled", dt=1e-2, t_final=1.0, model=pend)
    x1, x2, u = tr.column("x1"), tr.column("x2"), tr.column("u")
    f, b = pend.fb(x1, x2)
    np.testing.assert_allclose(u, -(f + K1 * x1 + K2 * x2) / b, rtol=1e-12, atol=1e-12)
    h = 1e-2  # x1'' = B u exactly over each step
    np.testing.assert_allclose(x2[1:], x2[:-1] + h * B * u[:-1], rtol=1e-12, atol=1e-12)


def test_without_a_model_the_loop_is_the_one_without_mismatch_to_the_bit():
    """``model=None`` and ``model=plant`` run the same operations (the model's terms are
    never called): the records are equal bit for bit, on both engines."""
    for engine in ("kernel", "numpy"):
        runs = [_run(engine, model=m) for m in (None, TRUE)]
        for name in ("x1", "x2", "u", "s"):
            np.testing.assert_array_equal(runs[0].column(name), runs[1].column(name))
        # and a model equal in value (another object) gives the same numbers too
        same = _run(engine, model=DoubleIntegrator(DoubleIntegratorParams(b=B)))
        np.testing.assert_array_equal(same.column("u"), runs[0].column("u"))


def test_kernel_and_numpy_agree_on_a_mismatched_pendulum():
    """The true pendulum 20 % heavier with a longer pole, the proposed controller on Table 1's
    model, Simulation 2's reference and disturbance: the two engines give the same numbers
    within 1e-9 of each signal's range (they run the same operations; numpy's array
    functions and the compiled scalar ones may round differently, and the switching law
    amplifies a last-bit difference over thousands of steps)."""
    heavy = InvertedPendulum(InvertedPendulumParams(m=0.12, l=0.55))
    ctrl = controller("proposed")
    opts = dict(dt=1e-3, t_final=2.0)
    runs = [simulate(heavy, ctrl, SIN_REF, DIST, [1.0, 0.5],
                     SimulationOptions(engine=e, **opts), model=PEND) for e in ("kernel", "numpy")]
    assert runs[0].info["engine"] == "kernel" and runs[1].info["engine"] == "numpy"
    for name in ("x1", "x2", "u"):
        a, b = runs[0].column(name), runs[1].column(name)
        assert np.max(np.abs(a - b)) <= 1e-9 * np.ptp(a)
    # the mismatch is not a no-op
    nominal = simulate(heavy, ctrl, SIN_REF, DIST, [1.0, 0.5],
                       SimulationOptions(engine="kernel", **opts))
    assert np.max(np.abs(nominal.column("u") - runs[0].column("u"))) > 1e-2


def test_the_engine_refuses_a_model_it_cannot_run():
    sliding = SlidingDynamics(SlidingDynamicsParams())
    with pytest.raises(FfntsmError, match="model must have the plant's order"):
        _run("numpy", model=sliding)
    with pytest.raises(FfntsmError, match="model: .*simulation.integrator rk4 or euler"):
        simulate(TRUE, LAW, ZERO_REF, ZERO_D, X0,
                 SimulationOptions(dt=1e-2, t_final=1.0, method="adaptive"), model=MODEL)


# -- experiment files ---------------------------------------------------------------------------


def _doc(path=CONFIGS / "double_integrator.yaml", **changes):
    data = yaml.safe_load(path.read_text())
    data.update(changes)
    return data


@pytest.mark.parametrize("name", ["double_integrator", "sip_compare"])
def test_run_without_model_and_with_the_plant_as_model_equal_the_committed_results(tmp_path,
                                                                                    name):
    """The config as committed, and with ``model:`` equal to its plant: every output file
    equal to ``results/<name>`` (tables, claims, REPRODUCTION.md, figures) but the manifest
    (and, with the model written out, config.resolved.yaml, which then holds it)."""
    committed = ROOT / "results" / name
    config = CONFIGS / f"{name}.yaml"
    plain = tmp_path / "plain"
    run(config, out=plain)
    with_model = tmp_path / "with_model"
    doc = _doc(config)
    doc["model"] = dict(doc["plant"])
    run(write(tmp_path, yaml.safe_dump(doc)), out=with_model)
    files = sorted(p.relative_to(committed) for p in committed.rglob("*") if p.is_file())
    assert len(files) > 3
    for rel in files:
        if rel.name == "manifest.json":
            continue
        assert filecmp.cmp(committed / rel, plain / rel, shallow=False), rel
        if rel.name != "config.resolved.yaml":
            assert filecmp.cmp(committed / rel, with_model / rel, shallow=False), rel
    resolved = yaml.safe_load((with_model / "config.resolved.yaml").read_text())
    assert resolved["model"] == resolved["plant"]
    assert "model" not in yaml.safe_load((plain / "config.resolved.yaml").read_text())


def test_a_model_in_the_file_changes_what_the_controller_sees(tmp_path):
    """The file's first 1.5 s (of 6 s): the model acts from the first sample, and below the
    engine's ``KERNEL_MIN_WORK`` both runs take the numpy loop instead of compiling a kernel
    of the mismatched double integrator for this test alone (issue 15); the compiled path of
    a model in the loop is test_kernel_and_numpy_agree_on_a_mismatched_pendulum's and the
    linear-law tests' above."""
    short = {"dt": 0.001, "t_final": 1.5}
    cfg = write(tmp_path, yaml.safe_dump(_doc(model={"type": "double_integrator", "b": 2},
                                              simulation=short)))
    res = run(cfg)
    base = run(write(tmp_path, yaml.safe_dump(_doc(simulation=short)), "base.yaml"))
    u, u0 = res.trajectories["proposed"].u, base.trajectories["proposed"].u
    assert np.max(np.abs(u - u0)) > 1e-2
    assert res.experiment.model.b == 2


def _error(tmp_path, **changes) -> list[str]:
    path = write(tmp_path, yaml.safe_dump(_doc(**changes), sort_keys=False))
    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    return info.value.lines


@pytest.mark.parametrize(("changes", "field", "words"), [
    (dict(model={"type": "pendulum"}), "model.type", "unknown type 'pendulum'"),
    (dict(model={"type": "sliding_dynamics"}), "model.type",
     "the model must have the plant's order"),
    (dict(model={"type": "double_integrator", "b": 0}), "model.b = 0", "must satisfy 0 < b"),
    (dict(model={"type": "inverted_pendulum", "m": -1}), "model.m = -1", "must satisfy 0 < m"),
    (dict(model={"type": "double_integrator", "gain": 2}), "model.gain",
     "unknown field"),
    (dict(model={"type": "double_integrator", "b": 2},
          simulation={"integrator": "adaptive", "dt": 0.01, "t_final": 1}), "model",
     "simulation.integrator rk4 or euler, not adaptive"),
    (dict(controllers=[{"type": "super_twisting", "label": "st"}],
          simulation={"integrator": "adaptive", "dt": 0.01, "t_final": 1}),
     "simulation.integrator = 'adaptive'", "controllers[0] (super_twisting 'st') carries a state"),
])
def test_bad_model_input_is_one_line_naming_the_field(tmp_path, changes, field, words):
    lines = _error(tmp_path, **changes)
    assert len(lines) == 1, lines
    line = lines[0]
    assert line.startswith(str(tmp_path / "x.yaml") + ":"), line  # file:line:col
    assert f" {field}" in line and words in line, line


def test_a_model_equal_to_the_plant_is_no_mismatch_and_runs_adaptive(tmp_path):
    data = _doc(model={"type": "double_integrator", "b": 1},
                simulation={"integrator": "adaptive", "dt": 0.01, "t_final": 1})
    exp, _ = load_experiment(write(tmp_path, yaml.safe_dump(data)))
    from ffntsm_cli.app.cases import nominal_model

    assert nominal_model(exp) is None


def test_the_cli_reports_a_bad_model_without_a_traceback(tmp_path):
    from typer.testing import CliRunner

    from ffntsm_cli.cli.main import app

    path = write(tmp_path, yaml.safe_dump(_doc(model={"type": "sliding_dynamics"})))
    res = CliRunner().invoke(app, ["validate", str(path)])
    assert res.exit_code == 1 and "Traceback" not in res.output
    lines = [x for x in res.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "model.type" in lines[0], lines


def test_a_sweep_over_the_plant_holds_the_model_at_the_file_plant():
    from ffntsm_cli.app.sweep_points import hold_model
    from ffntsm_cli.config.sweep_grammar import Axis

    doc = _doc(plant={"type": "double_integrator", "b": 1})
    hold_model(doc, [Axis(key="plant.b", path=("plant", "b"), values=(1, 2))])
    assert doc["model"] == {"type": "double_integrator", "b": 1}
    doc["plant"]["b"] = 2  # the axis varies the truth only
    assert doc["model"]["b"] == 1
    other = _doc()
    hold_model(other, [Axis(key="initial_state.x1", path=("initial_state", "x1"), values=(1,))])
    assert "model" not in other


def test_a_sweep_over_the_plant_varies_the_truth_only(tmp_path):
    """``ffntsm sweep`` over ``plant.b`` without ``model:``: each point equals ``ffntsm run``
    with that true gain and the model at the file's plant (``--set model...``), not the run
    where the controller knows the new gain; the point at the file's value is today's run."""
    from ffntsm_cli.app.runner import run_experiment
    from ffntsm_cli.app.sweep import run_sweep

    cfg = write(tmp_path, yaml.safe_dump(_doc(simulation={"dt": 0.002, "t_final": 2})))
    res = run_sweep(cfg, over=["plant.b=[1, 2]"], out=tmp_path / "s", executor="local",
                    plot=False)
    rows = {int(r["point"]): r for r in res.rows}
    assert res.points == 2 and all(r["status"] == "ok" for r in rows.values())

    def tv(overrides, name):
        run = run_experiment(cfg, overrides=overrides, out=tmp_path / name)
        return run.rows[0]["tv"]

    assert rows[0]["tv"] == pytest.approx(tv([], "today"), rel=1e-12)
    held = tv(["plant.b=2", "model.type=double_integrator"], "held")
    known = tv(["plant.b=2"], "known")
    assert rows[1]["tv"] == pytest.approx(held, rel=1e-12)
    assert abs(held - known) > 1e-3 * abs(known)
