"""The n-joint plants, the laws in vector form and the n-joint engine (issue 13, first slice).

Truths used: the n = 1 engine itself (a decoupled n = 2 plant is two n = 1 plants, so the
same operations in the same order give the same bits); the reaching law (17) written out here
by hand, against ``s_i'`` from the plant's own ``F + B u`` at each sample and the surface's
slope by central differences; numpy's LAPACK solve; the Feng-Yu-Man benchmark's convergence.
"""

from __future__ import annotations

import numpy as np
import pytest

from ffntsm_cli.engine.multi_joint import JointSimulationError, simulate_joints
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model.controllers.vector import joint_controllers, solve
from ffntsm_cli.model.errors import ConfigError
from ffntsm_cli.model.plants.base import PlantParams
from ffntsm_cli.model.plants.double_integrator import DoubleIntegrator
from ffntsm_cli.model.plants.joints import JointPlant
from ffntsm_cli.model.plants.pendulum import InvertedPendulum, pendulum_terms, pendulum_valid
from ffntsm_cli.model.plants.quadrotor_attitude import QuadrotorAttitude, QuadrotorAttitudeParams
from ffntsm_cli.model.plants.two_link_arm import TwoLinkArm, TwoLinkArmParams
from ffntsm_cli.model.registry import PLANTS, config_model
from ffntsm_cli.model.signals import Disturbance, Reference

# ---------------------------------------------------------------------------------------------
# plants written for the tests


class TwoPendulumsParams(PlantParams):
    """Two inverted pendulums of eq. (30), side by side (Table 1's, and a heavier one)."""

    first: tuple[float, float, float, float] = (9.8, 1.0, 0.1, 0.5)
    second: tuple[float, float, float, float] = (9.8, 2.0, 0.3, 0.8)


def two_pendulums_terms(p, t, q1, q2, dq1, dq2):
    """``F = (f(q1, dq1), f(q2, dq2))``, ``B = diag(b(q1), b(q2))`` with (30) per joint."""
    f1, b1 = pendulum_terms(p[:4], 0.0, q1, dq1)
    f2, b2 = pendulum_terms(p[4:], 0.0, q2, dq2)
    return f1, f2, b1, 0.0 * b1, 0.0 * b2, b2


def two_pendulums_valid(p, q1, q2, dq1, dq2):
    return pendulum_valid(p[:4], q1, dq1) & pendulum_valid(p[4:], q2, dq2)


class TwoPendulums(JointPlant):
    Params = TwoPendulumsParams
    dof = 2
    joints = ("a", "b")
    valid_region = "|a| < pi/2 and |b| < pi/2"
    joint_terms = staticmethod(two_pendulums_terms)
    joint_valid = staticmethod(two_pendulums_valid)

    def kernel_params(self):
        return [*self.params.first, *self.params.second]


class Pinched(JointPlant):
    """``F = 0``, ``B = diag(1, max(q1, 0))``: singular once ``q1 <= 0``."""

    Params = PlantParams
    dof = 2
    joints = ("q1", "q2")
    valid_region = "everywhere"

    @staticmethod
    def joint_terms(p, t, q1, q2, dq1, dq2):
        z = 0.0 * q1
        return z, z, 1.0 + z, z, z, np.maximum(q1, 0.0)

    @staticmethod
    def joint_valid(p, q1, q2, dq1, dq2):
        return np.isfinite(q1) & np.isfinite(q2) & np.isfinite(dq1) & np.isfinite(dq2)


def pendulum(values) -> InvertedPendulum:
    g, mc, m, l = values
    return InvertedPendulum(config_model(PLANTS, "inverted_pendulum")(
        type="inverted_pendulum", g=g, mc=mc, m=m, l=l))


def options(t_final, dt=1e-3, method="rk4"):
    return SimulationOptions(dt=dt, t_final=t_final, method=method, engine="numpy")


CONTROLLERS = {
    "proposed": {"type": "proposed", "label": "proposed", "alpha1": [1.0, 2.0], "k": [2.0, 1.5]},
    "proposed_exact": {"type": "proposed", "label": "exact", "derivative_term": "exact",
                       "beta2": [1.0, 3.0]},
    "polyakov": {"type": "polyakov", "label": "polyakov", "alpha2": [1.0, 2.0]},
    "zuo": {"type": "zuo", "label": "zuo", "gamma": [2.1, 2.5]},
    "li": {"type": "li", "label": "li", "k": [2.1, 3.0]},
}


# ---------------------------------------------------------------------------------------------
# the interface


def test_single_joint_plants_declare_one_joint():
    assert DoubleIntegrator.dof == 1 and DoubleIntegrator.joints == ("x1",)
    assert InvertedPendulum.dof == 1 and InvertedPendulum.joints == ("x1",)
    assert TwoLinkArm.dof == 2 and TwoLinkArm.joints == ("q1", "q2")
    assert QuadrotorAttitude.dof == 3 and QuadrotorAttitude.joints == ("phi", "theta", "psi")


def test_joint_plant_refuses_the_single_joint_interface():
    arm = TwoLinkArm(TwoLinkArmParams())
    assert arm.kernel() is None
    with pytest.raises(NotImplementedError, match="2 joints"):
        arm.fb(np.zeros(1), np.zeros(1))


def test_drift_gain_is_the_model():
    arm = TwoLinkArm(TwoLinkArmParams(form="point_masses"))
    q, dq = np.array([[0.3, -1.1], [1.0, 2.0]]), np.array([[0.5, 0.2], [-1.0, 0.7]])
    F, B = arm.drift_gain(q, dq)
    p = arm.parameter_vector()
    for n in range(2):
        c2 = np.cos(q[n, 1])
        M = np.array([[p[0] + 2 * p[1] * c2, p[2] + p[1] * c2], [p[2] + p[1] * c2, p[3]]])
        np.testing.assert_allclose(B[n] @ M, np.eye(2), atol=1e-13)
    assert F.shape == (2, 2)


def test_quadrotor_initial_state_outside_the_region():
    quad = QuadrotorAttitude(QuadrotorAttitudeParams())
    assert quad.validate_initial_state([0.0, 0.5, 0.0], [0.0, 0.0, 0.0]) is None
    assert "|theta| < pi/2" in quad.validate_initial_state([0.0, 1.6, 0.0], [0.0, 0.0, 0.0])
    assert "3 positions" in quad.validate_initial_state([0.0, 0.1], [0.0, 0.0])


# ---------------------------------------------------------------------------------------------
# gains per joint


def test_scalar_gain_applies_to_every_joint_and_a_list_sets_each():
    v = joint_controllers({"type": "proposed", "label": "p", "alpha1": [1.0, 3.0], "k": 5.0},
                          ("q1", "q2"))
    assert v.dof == 2
    assert [c.params.alpha1 for c in v.controllers] == [1.0, 3.0]
    assert [c.params.k for c in v.controllers] == [5.0, 5.0]
    np.testing.assert_array_equal(v.params[0], v.controllers[0].kernel().params)


@pytest.mark.parametrize("entry, message", [
    ({"alpha1": [1.0, 2.0, 3.0]},
     r"controllers.alpha1: a list of 3 for the 2 joints q1, q2: give one number, or one per"),
    ({"alpha1": [1.0, -2.0]}, r"controllers.alpha1\[1\] \(q2\): "),
    ({"switching": ["sign", "smooth"]}, r"controllers.switching: a list must hold numbers"),
    ({"type": "super_twisting", "k2": [10.0, -1.0]}, r"controllers.k2\[1\] \(q2\): "),
    ({"type": "nope"}, r"unknown controller"),
])
def test_bad_gains_name_the_field_and_joint(entry, message):
    with pytest.raises(ConfigError, match=message):
        joint_controllers({"type": "proposed", "label": "p", **entry}, ("q1", "q2"))


# ---------------------------------------------------------------------------------------------
# the solve


def test_solve_agrees_with_lapack_and_is_exact_on_a_diagonal():
    rng = np.random.default_rng(3)
    B = rng.normal(size=(50, 3, 3))
    v = rng.normal(size=(50, 3))
    u, pivot, det = solve(B, v)
    np.testing.assert_allclose(u, np.linalg.solve(B, v[..., None])[..., 0], rtol=1e-9,
                               atol=1e-11)
    np.testing.assert_allclose(det, np.linalg.det(B), rtol=1e-10)
    assert np.all(pivot > 0)
    D = np.zeros((50, 3, 3))
    D[:, range(3), range(3)] = rng.uniform(0.1, 3.0, size=(50, 3))
    u, _, _ = solve(D, v)
    assert np.array_equal(u, v / D[:, range(3), range(3)])
    _, pivot, det = solve(np.array([[[1.0, 2.0], [2.0, 4.0]]]), np.ones((1, 2)))
    assert pivot[0] == 0.0 and det[0] == 0.0


# ---------------------------------------------------------------------------------------------
# a decoupled plant is n = 1 plants joint by joint


#: The decoupled plant's references, disturbances (one per pendulum, in its own x1, x2) and
#: initial states (two trajectories), shared by the joint-by-joint tests.
DECOUPLED_REFS = ("0.1*sin(2*t)", "0.2 - 0.1*cos(t)")
DECOUPLED_DISTS = ("0.3*sin(3*t) + 0.1*x1", "0.2*cos(t)*x2")
DECOUPLED_X0 = [[0.3, -0.2, 0.1, 0.4], [-0.1, 0.5, -0.3, 0.0]]


def decoupled_signals():
    """``(refs, dists, dist)``: each pendulum's reference and disturbance, and the n-joint
    disturbance ``dist(t, q, q')`` made of them (joint i's reads only joint i's state)."""
    refs = [Reference(r) for r in DECOUPLED_REFS]
    dists = [Disturbance(d) for d in DECOUPLED_DISTS]

    def dist(t, q, dq):
        return np.stack([np.broadcast_to(d(t, q[:, i], dq[:, i]), q[:, i].shape)
                         for i, d in enumerate(dists)], axis=1)

    return refs, dists, dist


def decoupled_runs(vlaw, opts):
    """``(tr, ones)``: the decoupled two-pendulum plant under ``vlaw`` on the n-joint engine,
    and each pendulum alone under its joint's controller on the one-joint numpy engine, both
    with ``opts``."""
    plant = TwoPendulums(TwoPendulumsParams())
    refs, dists, dist = decoupled_signals()
    tr = simulate_joints(plant, vlaw, refs, DECOUPLED_X0, opts, dist)
    x0 = np.array(DECOUPLED_X0)
    ones = [simulate(pendulum(values), vlaw.controllers[i], refs[i], dists[i],
                     x0[:, [i, 2 + i]], opts)
            for i, values in enumerate((plant.params.first, plant.params.second))]
    assert all(one.info["engine"] == "numpy" for one in ones)
    return tr, ones


def assert_joint_by_joint(tr, ones, states=(), what=""):
    """Joint ``i`` of the n-joint run ``tr`` is the one-joint run ``ones[i]`` bit for bit:
    states, errors, surface, input and the controller states named in ``states``."""
    for i, one in enumerate(ones):
        pairs = [(tr.q, one.x1), (tr.dq, one.x2), (tr.e1, one.e1), (tr.e2, one.e2),
                 (tr.s, one.s), (tr.u, one.u)]
        pairs += [(tr.state[k], one.state[k]) for k in states]
        for mine, theirs in pairs:
            assert np.array_equal(mine[:, :, i], theirs), (what, i)
        assert np.array_equal(tr.qd[:, i], one.x1d), (what, i)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_decoupled_plant_is_the_single_joint_engine_joint_by_joint(name, method):
    vlaw = joint_controllers(CONTROLLERS[name], TwoPendulums(TwoPendulumsParams()).joints)
    tr, ones = decoupled_runs(vlaw, options(1.0, method=method))
    assert_joint_by_joint(tr, ones, what=name)
    assert np.abs(tr.u).max() > 0.1  # the laws were at work


# ---------------------------------------------------------------------------------------------
# the reaching law (17) on each joint of coupled plants


def reaching(s, alpha2, beta2, n1, n2, k, lam):
    """The right-hand side of (17) plus the switching term (29), written out:
    ``-(alpha2 sig^{g1}(s) + beta2 sig^{g2}(s) + k tanh(lambda s/2))``, ``g1 = n1, g2 = 1``
    for ``|s| > 1`` and ``g1 = 1, g2 = n2`` inside."""
    a = np.abs(s)
    g1, g2 = np.where(a > 1, n1, 1.0), np.where(a > 1, 1.0, n2)
    return -(alpha2 * np.sign(s) * a**g1 + beta2 * np.sign(s) * a**g2
             + k * np.tanh(lam * s / 2))


SCENARIOS = {
    "arm": (TwoLinkArm(TwoLinkArmParams()), ["sin(0.5*pi*t)", "0.5*cos(0.5*pi*t)"],
            [1.0, -0.5, 0.5, 0.0]),
    "quadrotor": (QuadrotorAttitude(QuadrotorAttitudeParams(omega_r=30.0)),
                  ["0.1", "-0.1 + 0.05*sin(t)", "0.2"], [0.3, -0.2, 0.5, 0.0, 0.1, -0.2]),
}


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_each_joint_obeys_the_reaching_law(scenario):
    plant, refs, x0 = SCENARIOS[scenario]
    n = plant.dof
    gains = {"alpha2": [1.0, 2.0, 0.5][:n], "k": [2.0, 1.0, 3.0][:n]}
    vlaw = joint_controllers({"type": "proposed", "label": "p", "derivative_term": "exact",
                              "h": 1e6, **gains}, plant.joints)  # h: saturation inactive
    references = [Reference(r) for r in refs]
    tr = simulate_joints(plant, vlaw, references, x0, options(1.0))
    q, dq, u, e1, e2, s = (a[:, 0, :] for a in (tr.q, tr.dq, tr.u, tr.e1, tr.e2, tr.s))
    F, B = plant.drift_gain(q, dq)
    acc = F + np.einsum("kij,kj->ki", B, u)  # the closed loop's q''
    checked = 0
    for i in range(n):
        ctrl = vlaw.controllers[i]
        ddr = np.broadcast_to(references[i](tr.t)[2], tr.t.shape)
        eps = 1e-6
        slope = (ctrl.surface(e1[:, i] + eps, e2[:, i])
                 - ctrl.surface(e1[:, i] - eps, e2[:, i])) / (2 * eps)
        ds = slope * e2[:, i] + (acc[:, i] - ddr)
        p = ctrl.params
        want = reaching(s[:, i], p.alpha2, p.beta2, p.n1, p.n2, p.k, p.lam)
        a, b = np.abs(e1[:, i]), np.abs(s[:, i])
        ok = (a > 1e-3) & (np.abs(a - 1) > 1e-3) & (np.abs(b - 1) > 1e-6)
        assert ok.sum() > 100
        np.testing.assert_allclose(ds[ok], want[ok], rtol=1e-5, atol=1e-5 * np.abs(want).max())
        checked += ok.sum()
    assert checked > 100 * n


# ---------------------------------------------------------------------------------------------
# the Feng-Yu-Man benchmark


def test_feng_yu_man_arm_is_tracked_by_the_proposed_controller():
    # Feng, Yu & Man (2002): r1 = 1, r2 = 0.8, J1 = J2 = 5, m1 = 0.5, m2 = 1.5, g = 9.8
    arm = TwoLinkArm(TwoLinkArmParams(form="point_masses", m1=0.5, m2=1.5, r1=1.0, r2=0.8,
                                      J1=5.0, J2=5.0, g=9.8))
    refs = [Reference("1.25 - (7/5)*exp(-t) + (7/20)*exp(-4*t)"),
            Reference("1.25 + exp(-t) - (1/4)*exp(-4*t)")]
    vlaw = joint_controllers({"type": "proposed", "label": "proposed",
                              "derivative_term": "exact"}, arm.joints)
    tr = simulate_joints(arm, vlaw, refs, [1.0, 1.5, 0.0, 0.0], options(4.0))
    norm = np.linalg.norm(tr.e1[:, 0, :], axis=1)
    np.testing.assert_allclose(tr.e1[0, 0], [0.8, -0.5], atol=1e-12)  # it starts off the path
    assert np.all(norm[tr.t >= 3.0] < 1e-6)
    assert np.all(np.abs(tr.e2[tr.t >= 3.0, 0, :]) < 1e-3)  # 6e-5: the sampled smooth switch


# ---------------------------------------------------------------------------------------------
# faults


def test_singular_input_gain_is_a_fault_naming_the_controller_and_time():
    plant = Pinched(PlantParams())
    vlaw = joint_controllers({"type": "proposed", "label": "pinch", "derivative_term": "exact"},
                             plant.joints)
    with pytest.raises(JointSimulationError) as info:
        simulate_joints(plant, vlaw, [Reference("0.5 - t"), Reference("0")],
                        [0.5, 0.0, -1.0, 0.0], options(1.0))
    err = info.value
    assert err.controller == "pinch"
    assert 0.49 <= err.t <= 0.51
    assert abs(err.joint_state["q1"]) < 1e-2
    text = str(err)
    assert text.startswith("controller 'pinch': input gain B(q) singular")
    assert f"at t = {err.t:.6g} s (q1 = " in text


def test_leaving_the_valid_region_is_a_fault():
    quad = QuadrotorAttitude(QuadrotorAttitudeParams())
    vlaw = joint_controllers({"type": "proposed", "label": "p"}, quad.joints)
    with pytest.raises(JointSimulationError, match=r"left the valid region \|theta\| < pi/2"):
        simulate_joints(quad, vlaw, [Reference("0")] * 3, [0.0, 1.5, 0.0, 0.0, 5.0, 0.0],
                        options(1.0))


# ---------------------------------------------------------------------------------------------
# a coupled plant against a hand-written loop


def hand_loop(plant, vlaw, refs, dist, x0, dt, steps):
    """RK4 with u held, numpy's LAPACK solve, written out here: ``(q, u)`` at each sample."""
    n = plant.dof
    p = plant.parameter_vector()
    x = np.array(x0, dtype=float)

    def terms(y):
        out = type(plant).joint_terms(p, 0.0, *y)
        return np.array(out[:n], dtype=float), np.array(out[n:], dtype=float).reshape(n, n)

    qs, us = [], []
    for k in range(steps + 1):
        t = k * dt
        F, B = terms(x)
        v = []
        for i in range(n):
            r, dr, ddr = (float(np.asarray(c)) for c in refs[i](np.array(t)))
            v.append(vlaw.law(vlaw.params[i], t, x[i], x[n + i], x[i] - r, x[n + i] - dr, r,
                              dr, ddr, F[i], 1.0)[0])
        u = np.linalg.solve(B, np.array(v))
        qs.append(x[:n].copy())
        us.append(u)

        def rate(s, y, u=u):
            Fy, By = terms(y)
            return np.concatenate([y[n:], Fy + By @ u + dist(s, y[:n], y[n:])])

        k1 = rate(t, x)
        k2 = rate(t + dt / 2, x + dt / 2 * k1)
        k3 = rate(t + dt / 2, x + dt / 2 * k2)
        k4 = rate(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(qs), np.array(us)


def test_coupled_plant_equals_a_hand_written_loop():
    quad = QuadrotorAttitude(QuadrotorAttitudeParams(omega_r=30.0))
    vlaw = joint_controllers({"type": "proposed", "label": "p", "derivative_term": "exact",
                              "alpha1": [1.0, 2.0, 1.5]}, quad.joints)
    refs = [Reference("0.1*sin(t)"), Reference("-0.1"), Reference("0.3*t")]

    def dist(t, q, dq):
        return np.stack(np.broadcast_arrays(0.3 * np.sin(3 * t) + 0 * q[..., 0],
                                            0.2 * q[..., 1] * dq[..., 2], 0.1 * dq[..., 0]),
                        axis=-1)

    x0 = [0.3, -0.2, 0.5, 0.0, 0.1, -0.2]
    tr = simulate_joints(quad, vlaw, refs, x0, options(0.5), dist)
    q, u = hand_loop(quad, vlaw, refs, dist, x0, 1e-3, 500)
    np.testing.assert_allclose(tr.q[:, 0, :], q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(tr.u[:, 0, :], u, rtol=1e-9, atol=1e-9 * np.abs(u).max())
    assert np.abs(u).max() > 0.1
