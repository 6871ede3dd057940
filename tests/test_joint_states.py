"""Controller states on n joints: super-twisting's ``v`` in both n-joint engines (issue 13).

Truths used: the one-joint engine itself (a decoupled plant of two pendulums is two one-joint
plants, and the sampled super-twisting controller the same discrete-time integrator
``v_{k+1} = v_k - dt k2 sign(s_k)``, so the same operations in the same order give the same
bits); the numpy n-joint engine for the compiled one; the integral ``v(t) = -k2 int_0^t
sign(s_i)`` by the trapezoid rule on the record (it differs from the engine's left sum of the
held derivative by at most ``dt k2``: ``T_K - L_K = dt/2 (g_K - g_0)`` with ``|g| <= k2``);
super-twisting's fixed point ``s = 0, w = v + d = 0``: under a constant disturbance ``v -> -d``
on each joint (module docstring of ffntsm_cli/model/controllers/super_twisting.py).
"""

from __future__ import annotations

import csv
import os

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from ffntsm_cli.cli.main import app
from ffntsm_cli.engine.joint_kernels import simulate_joints_compiled
from ffntsm_cli.engine.multi_joint import JointSimulationError, simulate_joints
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.model.controllers.vector import joint_controllers
from ffntsm_cli.model.joint_signals import JointDisturbance
from ffntsm_cli.model.plants.quadrotor_attitude import QuadrotorAttitude, QuadrotorAttitudeParams
from ffntsm_cli.model.plants.two_link_arm import TwoLinkArm, TwoLinkArmParams
from ffntsm_cli.model.signals import Reference

from .test_joint_kernels import PINCHED
from .test_multi_joint import (
    TwoPendulums,
    TwoPendulumsParams,
    assert_joint_by_joint,
    decoupled_runs,
)

ST = {"type": "super_twisting", "label": "st", "c": [2.0, 3.0], "k1": [15.0, 12.0],
      "k2": [10.0, 8.0]}
ARM = TwoLinkArm(TwoLinkArmParams())
ARM_REFS = ["sin(0.5*pi*t)", "0.5*cos(0.5*pi*t)"]
ARM_DIST = ["0.5*sin(2*t) + 0.2*sin(q2)", "0.5*cos(2*t) + 0.1*dq1"]
compiled = pytest.mark.skipif(os.environ.get("FFNTSM_ENGINE") == "numpy",
                              reason="the compiled engine is off")


def options(t_final, dt=1e-3, method="rk4", engine="numpy"):
    return SimulationOptions(dt=dt, t_final=t_final, method=method, engine=engine)


def test_super_twisting_is_one_scalar_law_per_joint_with_a_state_each():
    vlaw = joint_controllers(ST, ARM.joints)
    assert vlaw.state_names == ("v",) and vlaw.nz == 1
    np.testing.assert_array_equal(vlaw.z0, [[0.0], [0.0]])
    assert [c.params.k2 for c in vlaw.controllers] == [10.0, 8.0]
    assert all(c.bound() is None for c in vlaw.controllers)  # finite-time, not fixed-time
    stateless = joint_controllers({"type": "proposed", "label": "p"}, ARM.joints)
    assert stateless.state_names == () and stateless.nz == 0


@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_decoupled_plant_is_the_single_joint_super_twisting_joint_by_joint(method):
    vlaw = joint_controllers(ST, TwoPendulums(TwoPendulumsParams()).joints)
    tr, ones = decoupled_runs(vlaw, options(2.0, method=method))
    assert set(tr.state) == {"v"} and tr.state["v"].shape == tr.q.shape
    assert_joint_by_joint(tr, ones, states=("v",))
    assert np.abs(tr.state["v"]).max() > 0.1  # the integrator was at work


def arm_setup(dist=ARM_DIST):
    vlaw = joint_controllers(ST, ARM.joints)
    return vlaw, [Reference(r) for r in ARM_REFS], JointDisturbance(dist, ARM.joints)


@compiled
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_compiled_engine_carries_the_state_as_the_numpy_engine(method):
    vlaw, refs, dist = arm_setup()
    x0 = np.array([[1.0, -0.5, 0.5, 0.0], [0.2, 0.3, -0.1, 0.4]])
    # 2 s: before the sliding mode, where an ulp between numba's and numpy's libm flips a
    # sign(s) and moves v by dt k2 (tests/test_joint_kernels.py, HORIZON)
    a = simulate_joints_compiled(ARM, vlaw, refs, x0, options(2.0, method=method,
                                                              engine="kernel"), dist)
    b = simulate_joints(ARM, vlaw, refs, x0, options(2.0, method=method), dist)
    assert a.info["engine"] == "kernel"
    assert set(a.state) == set(b.state) == {"v"}
    for f in ("q", "dq", "e1", "e2", "s", "u"):
        x, y = getattr(a, f), getattr(b, f)
        assert np.max(np.abs(x - y)) <= 1e-9 * np.ptp(y), f
    assert a.state["v"].shape == b.state["v"].shape == (len(a.t), 2, 2)
    assert np.max(np.abs(a.state["v"] - b.state["v"])) <= 1e-9 * np.ptp(b.state["v"])
    assert np.ptp(b.state["v"]) > 0.1


def test_v_is_the_integral_of_minus_k2_sign_s_on_each_joint():
    vlaw, refs, dist = arm_setup()
    dt = 1e-3
    tr = simulate_joints(ARM, vlaw, refs, [1.0, -0.5, 0.5, 0.0], options(3.0, dt=dt), dist)
    for i, ctrl in enumerate(vlaw.controllers):
        k2 = ctrl.params.k2
        g = -k2 * np.sign(tr.s[:, 0, i])
        trapezoid = np.concatenate([[0.0], np.cumsum(dt * 0.5 * (g[1:] + g[:-1]))])
        v = tr.state["v"][:, 0, i]
        assert np.max(np.abs(v - trapezoid)) <= dt * k2 * (1 + 1e-12)  # module docstring
        left = np.concatenate([[0.0], np.cumsum(dt * g[:-1])])  # the held derivative
        np.testing.assert_allclose(v, left, rtol=0, atol=1e-12 * np.abs(left).max())
        assert np.abs(v).max() > 0.1


@pytest.mark.parametrize("plant, d, x0", [
    (ARM, [0.3, -0.2], [1.0, -0.5, 0.5, 0.0]),
    (QuadrotorAttitude(QuadrotorAttitudeParams(omega_r=30.0)), [0.2, -0.3, 0.1],
     [0.3, -0.2, 0.5, 0.0, 0.0, 0.0]),
])
def test_under_a_constant_disturbance_v_tends_to_minus_d_on_each_joint(plant, d, x0):
    n = plant.dof
    vlaw = joint_controllers({"type": "super_twisting", "label": "st"}, plant.joints)
    dist = JointDisturbance([repr(x) for x in d], plant.joints)
    tr = simulate_joints(plant, vlaw, [Reference("0")] * n, x0, options(6.0), dist)
    late = tr.t >= 5.0
    k2dt = vlaw.controllers[0].params.k2 * 1e-3
    for i in range(n):
        v = tr.state["v"][late, 0, i]
        # the sampled controller's limit cycle: v steps by dt k2 = 0.01 about -d, its mean off
        # -d by O(dt) (on the arm 0.5 and 1.5 dt k2 at dt = 1e-3, the same multiples of dt k2
        # at dt = 2.5e-4: a first-order effect of the sampling, not a bias of the state)
        assert np.max(np.abs(v + d[i])) <= 5 * k2dt, (i, v.min(), v.max())
        assert abs(v.mean() + d[i]) <= 2 * k2dt, (i, v.mean())
        assert np.max(np.abs(tr.e1[late, 0, i])) <= 1e-2


def test_an_arm_file_runs_super_twisting_and_writes_v_per_joint(tmp_path):
    doc = {"name": "arm_st", "plant": {"type": "two_link_arm"}, "reference": ARM_REFS,
           "disturbance": ARM_DIST, "initial_state": {"x1": [1.0, -0.5], "x2": [0.5, 0.0]},
           "controllers": [{"type": "super_twisting", "label": "st", "k2": [10, 12]}],
           "simulation": {"dt": 0.001, "t_final": 1.0}, "metrics": {"threshold": 0.05}}
    cfg = tmp_path / "arm.yaml"
    cfg.write_text(yaml.safe_dump(doc), encoding="utf-8")
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(tmp_path / "run")])
    assert res.exit_code == 0, res.output
    run = tmp_path / "run"
    head = (run / "timeseries" / "st.csv").read_text().splitlines()[0].split(",")
    assert head[-2:] == ["v_q1", "v_q2"]
    data = np.loadtxt(run / "timeseries" / "st.csv", delimiter=",", skiprows=1)
    s1 = data[:, head.index("s_q1")]
    v1 = data[:, head.index("v_q1")]
    np.testing.assert_allclose(v1[1:], np.cumsum(1e-3 * -10.0 * np.sign(s1[:-1])), atol=1e-12)
    text = (run / "tables.md").read_text()
    assert "No bound (t_max nan) for st" in text and "finite-time, not fixed-time" in text
    with open(run / "metrics.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["t_max"] == "nan" and row["t_max_q1"] == "nan" and row["bound_formula"] == ""
    assert row["status"] == "ok"


@pytest.mark.parametrize("name", ["super_twisting", "proposed"])
def test_continuous_control_is_the_single_joint_continuous_engine_joint_by_joint(name):
    # control_update: continuous: u and dz at every RK4 stage, z one more RK4 state, as the
    # one-joint engine (steps.advance_continuous)
    plant = TwoPendulums(TwoPendulumsParams())
    entry = ST if name == "super_twisting" else {"type": "proposed", "label": "p",
                                                 "alpha1": [1.0, 2.0]}
    vlaw = joint_controllers(entry, plant.joints)
    opts = SimulationOptions(dt=1e-3, t_final=1.5, method="rk4", control_update="continuous",
                             engine="numpy")
    tr, ones = decoupled_runs(vlaw, opts)
    sampled, _ = decoupled_runs(vlaw, options(1.5))
    assert not np.array_equal(sampled.q, tr.q)  # a different scheme
    assert_joint_by_joint(tr, ones, states=vlaw.state_names, what=name)


@compiled
def test_compiled_continuous_control_agrees_with_the_numpy_engine():
    vlaw, refs, dist = arm_setup()
    x0 = np.array([[1.0, -0.5, 0.5, 0.0], [0.2, 0.3, -0.1, 0.4]])
    o = SimulationOptions(dt=1e-3, t_final=2.0, method="rk4", control_update="continuous",
                          engine="kernel")
    a = simulate_joints_compiled(ARM, vlaw, refs, x0, o, dist)
    b = simulate_joints(ARM, vlaw, refs, x0, o.replace(engine="numpy"), dist)
    assert a.info["engine"] == "kernel"
    for f in ("q", "dq", "e1", "e2", "s", "u"):
        x, y = getattr(a, f), getattr(b, f)
        assert np.max(np.abs(x - y)) <= 1e-9 * np.ptp(y), f
    assert np.max(np.abs(a.state["v"] - b.state["v"])) <= 1e-9 * np.ptp(b.state["v"])
    held = simulate_joints(ARM, vlaw, refs, x0, options(2.0), dist)
    assert np.max(np.abs(held.state["v"] - b.state["v"])) > 1e-6  # not the sampled scheme


@compiled
def test_a_singular_gain_at_a_continuous_stage_is_the_same_fault_in_both_engines():
    # B = diag(1, max(q1, 0)): q1 is driven through 0, so B turns singular; with continuous
    # control the law meets it at an inner RK4 stage or at a sample, the same one in both
    plant = PINCHED
    vlaw = joint_controllers({"type": "super_twisting", "label": "pinch"}, plant.joints)
    refs = [Reference("0.5 - t"), Reference("0")]
    o = SimulationOptions(dt=1e-3, t_final=1.0, method="rk4", control_update="continuous",
                          engine="numpy")
    with pytest.raises(JointSimulationError) as numpy_err:
        simulate_joints(plant, vlaw, refs, [0.5, 0.0, -1.0, 0.0], o)
    with pytest.raises(JointSimulationError) as kernel_err:
        simulate_joints_compiled(plant, vlaw, refs, [0.5, 0.0, -1.0, 0.0],
                                 o.replace(engine="kernel"))
    a, b = numpy_err.value, kernel_err.value
    assert "input gain B(q) singular" in str(a) and "input gain B(q) singular" in str(b)
    assert a.t == b.t and 0.0 < a.t < 1.0
    assert str(a) == str(b)  # the same stage, state and words


# ---------------------------------------------------------------------------------------------
# discrete controller states (super_twisting_discrete): v on the control sample clock

STD = {**ST, "type": "super_twisting_discrete", "label": "std"}


@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_decoupled_plant_is_the_single_joint_discrete_super_twisting_joint_by_joint(method):
    vlaw = joint_controllers(STD, TwoPendulums(TwoPendulumsParams()).joints)
    assert vlaw.discrete_names == ("v",) and vlaw.nz == 0 and vlaw.nzd == 1
    tr, ones = decoupled_runs(vlaw, options(2.0, method=method))
    assert set(tr.state) == {"v"} and tr.state["v"].shape == tr.q.shape
    assert_joint_by_joint(tr, ones, states=("v",))
    assert np.abs(tr.state["v"]).max() > 0.1


def test_discrete_super_twisting_is_the_sampled_one_on_the_arm():
    """Every step a sample: ``v_{k+1} = v_k + dt (-k2 sign s_k)`` is the sampled
    super-twisting's held derivative, the same operations (bit for bit); with a control period
    of five steps the sampled one adds ``dt (-k2 sign s_m)`` five times where the discrete one
    adds ``5 dt (-k2 sign s_m)`` once: equal to rounding. The compiled engine, which does not
    carry discrete states, leaves them to the numpy loop and says so."""
    from dataclasses import replace

    from ffntsm_cli.engine.joint_realistic import simulate_joints_realistic

    _, refs, dist = arm_setup()
    x0 = [[1.0, -0.5, 0.5, 0.0], [0.2, 0.3, -0.1, 0.4]]
    cont, disc = (joint_controllers(c, ARM.joints) for c in (ST, STD))
    o = options(2.0)
    a, b = (simulate_joints(ARM, v, refs, x0, o, dist) for v in (cont, disc))
    for f in ("q", "dq", "u", "s"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert np.array_equal(a.state["v"], b.state["v"])
    o5 = replace(o, control_steps=5)
    a, b = (simulate_joints_realistic(ARM, v, refs, x0, o5, dist) for v in (cont, disc))
    assert np.max(np.abs(a.q - b.q)) <= 1e-9 * np.ptp(a.q)
    samples = slice(0, None, 5)  # v at the samples (the sampled one's moves between them)
    assert np.max(np.abs(a.state["v"][samples] - b.state["v"][samples])) <= 1e-9
    assert not np.array_equal(a.state["v"], b.state["v"])  # held between samples
    k = simulate_joints_compiled(ARM, disc, refs, x0, replace(o, engine="auto",
                                                                record=True), dist)
    assert k.info["engine"] == "numpy" and "discrete" in k.info["engine_note"]
