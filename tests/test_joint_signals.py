"""The n-joint disturbance (model/joint_signals.py): where it enters (``disturbance_enters``).

Truths used: the arm's Lagrangian equations derived by sympy from its kinematics
(``tests/test_two_link_arm.py``: ``M q'' + rest = Q``, ``Q`` the generalised forces), so an
input disturbance must come out as a torque, ``M q'' + rest = u + d``; the acceleration
disturbance as it was (``q'' = F + B u + d``); a diagonal ``B``, where ``B (u + d)`` is
``B u + (d1, q1 d2)`` written out by hand; the compiled engine against the numpy engine.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from ffntsm_cli.engine.joint_kernels import simulate_joints_compiled
from ffntsm_cli.engine.multi_joint import _rate, simulate_joints
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.model.controllers.vector import joint_controllers
from ffntsm_cli.model.joint_signals import JointDisturbance
from ffntsm_cli.model.plants.base import PlantParams
from ffntsm_cli.model.plants.two_link_arm import TwoLinkArm, TwoLinkArmParams
from ffntsm_cli.model.signals import Reference
from tests.test_multi_joint import Pinched
from tests.test_two_link_arm import PARAMS, truth

ARM_DIST = ("3*sin(2*t) + 2*sin(q2)", "2*cos(2*t) + 0.5*dq1")  # N m


def _states(rng, n=40):
    q = rng.uniform(-3, 3, (n, 2))
    dq = rng.uniform(-4, 4, (n, 2))
    return q, dq


@pytest.mark.parametrize("name", list(PARAMS))
def test_an_input_disturbance_is_a_generalised_force_on_the_arm(name):
    plant = TwoLinkArm(PARAMS[name])
    mass, rest, _ = truth(PARAMS[name])
    d_in = JointDisturbance(ARM_DIST, plant.joints)
    dist = JointDisturbance(ARM_DIST, plant.joints, "input")
    rng = np.random.default_rng(5)
    q, dq = _states(rng)
    u = rng.uniform(-20, 20, q.shape)
    for t in (0.0, 0.7):
        _, ddq = _rate(plant, dist, t, q, dq, u)
        torque = u + d_in(t, q, dq)
        for i in range(q.shape[0]):
            lhs = mass(tuple(q[i]), tuple(dq[i])) @ ddq[i] + np.ravel(rest(tuple(q[i]),
                                                                            tuple(dq[i])))
            np.testing.assert_allclose(lhs, torque[i], rtol=1e-10,
                                       atol=1e-10 * np.abs(torque[i]).max())
        # the same expressions as an acceleration are not a torque: the test can fail
        _, ddq_acc = _rate(plant, d_in, t, q, dq, u)
        assert np.max(np.abs(ddq_acc - ddq)) > 1e-3


def test_acceleration_is_the_default_and_input_keeps_the_expressions():
    """``enters`` says only where ``d`` acts: the values and the printed texts (the kernel's)
    are the same; another word is refused."""
    plant = TwoLinkArm(TwoLinkArmParams())
    d, i = (JointDisturbance(ARM_DIST, plant.joints, *e) for e in ((), ("input",)))
    assert (d.enters, i.enters) == ("acceleration", "input")
    assert i.kernel_sources() == d.kernel_sources() is not None
    q, dq = _states(np.random.default_rng(2))
    assert np.array_equal(i(0.3, q, dq), d(0.3, q, dq))
    with pytest.raises(ValueError, match="enters must be one of acceleration, input"):
        JointDisturbance(ARM_DIST, plant.joints, "torque")


def test_with_a_diagonal_gain_an_input_disturbance_is_b_times_d():
    """``F = 0``, ``B = diag(1, q1)`` (tests/test_multi_joint.py's ``Pinched``, kept at
    ``q1 > 0``): ``B (u + d)`` is the run whose acceleration disturbance is ``(d1, q1 d2)``,
    written out by hand."""
    plant = Pinched(PlantParams())
    texts = ("0.4*sin(3*t) + 0.2*q1", "0.3*cos(t)*dq2")
    by_hand = JointDisturbance([texts[0], f"q1*({texts[1]})"], plant.joints)
    vlaw = joint_controllers({"type": "proposed", "label": "p", "alpha1": [1.0, 2.0], "k": 2.0},
                             plant.joints)
    refs = [Reference("0.5 + 0.1*sin(2*t)"), Reference("0.2 - 0.1*cos(t)")]
    x0 = [[0.6, -0.2, 0.1, 0.4]]
    o = SimulationOptions(dt=1e-3, t_final=1.0, engine="numpy")
    a = simulate_joints(plant, vlaw, refs, x0, o,
                        JointDisturbance(texts, plant.joints, "input"))
    h = simulate_joints(plant, vlaw, refs, x0, o, by_hand)
    assert a.q[:, 0, 0].min() > 0.3  # B stayed regular
    span = np.ptp(h.q)
    assert np.max(np.abs(a.q - h.q)) <= 1e-12 * span and np.max(np.abs(a.u - h.u)) <= 1e-9
    plain = simulate_joints(plant, vlaw, refs, x0, o, JointDisturbance(texts, plant.joints))
    assert np.max(np.abs(plain.q[:, 0, 1] - a.q[:, 0, 1])) > 1e-4  # q1 d2 is not d2


@pytest.mark.skipif(os.environ.get("FFNTSM_ENGINE") == "numpy",
                    reason="the compiled engine is off")
def test_the_compiled_engine_takes_an_input_disturbance_as_the_numpy_engine():
    plant = TwoLinkArm(TwoLinkArmParams())
    vlaw = joint_controllers({"type": "proposed", "label": "p", "alpha1": [1.0, 2.0], "k": 2.0},
                             plant.joints)
    refs = [Reference("sin(0.5*pi*t)"), Reference("0.5*cos(0.5*pi*t)")]
    dist = JointDisturbance(ARM_DIST, plant.joints, "input")
    x0 = np.array([[1.0, -0.5, 0.5, 0.0], [0.2, 0.3, -0.1, 0.4]])
    o = SimulationOptions(dt=1e-3, t_final=2.0, engine="kernel")
    a = simulate_joints_compiled(plant, vlaw, refs, x0, o, dist)
    b = simulate_joints(plant, vlaw, refs, x0, o, dist)
    assert a.info["engine"] == "kernel"
    for f in ("q", "dq", "e1", "s", "u"):
        x, y = getattr(a, f), getattr(b, f)
        assert np.max(np.abs(x - y)) <= 1e-9 * np.ptp(y), f
    plain = simulate_joints(plant, vlaw, refs, x0, o, JointDisturbance(ARM_DIST, plant.joints))
    assert np.max(np.abs(plain.u - b.u)) > 1e-2  # the input disturbance made a difference
