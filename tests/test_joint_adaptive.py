"""The adaptive integrator on n joints (ffntsm_cli.engine.adaptive.joints): against each joint
run alone, a fine fixed RK4 step, the arm's energy, the controllers' bounds, and its faults."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ffntsm_cli.engine.adaptive import Band, settling_batch
from ffntsm_cli.engine.adaptive.joints import (
    JointBand,
    joint_settling_batch,
    simulate_joints_adaptive,
)
from ffntsm_cli.engine.multi_joint import JointSimulationError, simulate_joints
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.model.controllers.vector import VectorLaw, joint_controllers
from ffntsm_cli.model.errors import FfntsmError
from ffntsm_cli.model.plants.two_link_arm import TwoLinkArm, TwoLinkArmParams
from ffntsm_cli.model.signals import Disturbance, Reference

from .conftest import one_config_error
from .test_multi_joint import (
    CONTROLLERS,
    DECOUPLED_X0,
    Pinched,
    TwoPendulums,
    TwoPendulumsParams,
    decoupled_signals,
    pendulum,
)

ARM = TwoLinkArm(TwoLinkArmParams(form="rigid_links"))
ZERO = [Reference("0"), Reference("0")]


def _off(p, t, x1, x2, e1, e2, r, dr, ddr, f, b):
    """A law that never acts: ``v = 0`` on every joint (so ``u = 0``)."""
    return 0.0 * x1, 0.0 * x1


def unforced(n=2):
    return VectorLaw("off", _off, np.zeros((n, 1)), ())


def adaptive(t_final, dt=1e-3, rtol=1e-8, atol=1e-10, **kw):
    return SimulationOptions(dt=dt, t_final=t_final, method="adaptive", engine="numpy",
                             control_update="continuous", rtol=rtol, atol=atol, **kw)


def joint_band(i, n, threshold):
    """The band on joint ``i`` alone (the others' thresholds infinite)."""
    th = np.full((n, 1), np.inf)
    th[i] = threshold
    return JointBand(th, th)


# ---------------------------------------------------------------------------------------------
# against independent runs


@pytest.mark.parametrize("name, rtol, tol", [("proposed", 1e-8, 1e-5),
                                             ("proposed_exact", 1e-8, 1e-5),
                                             ("polyakov", 1e-6, 1e-4), ("zuo", 1e-6, 1e-4)])
def test_decoupled_plant_settles_as_each_joint_alone(name, rtol, tol):
    """Two pendulums side by side (diagonal B, F per joint; test_multi_joint's
    ``decoupled_runs`` set-up): joint i's band entry equals the
    one-joint adaptive integrator's on pendulum i alone. Not bit for bit: the error norm is
    taken over all four states, so the joints share one step sequence and the two runs take
    different steps; each solution is within the tolerance, so the entries agree to the
    tolerance's order (measured at rtol 1e-8: 2e-7 s; at rtol 1e-6 with the sliding motion
    joint by joint, Polyakov and Zuo: 4e-6 s), asserted to ``tol``."""
    plant = TwoPendulums(TwoPendulumsParams())
    refs, dists, dist = decoupled_signals()
    vlaw = joint_controllers(CONTROLLERS[name], plant.joints)
    x0 = np.array(DECOUPLED_X0)
    for i, values in enumerate((plant.params.first, plant.params.second)):
        mine = joint_settling_batch(plant, vlaw, refs, dist, x0, t_max=5.0,
                                    band=joint_band(i, 2, 1e-3), rtol=rtol,
                                    atol=rtol * 1e-2)
        alone = settling_batch(pendulum(values), vlaw.controllers[i], refs[i], dists[i],
                               x0[:, [i, 2 + i]], t_max=5.0, band=Band(1e-3, 1e-3),
                               rtol=rtol, atol=rtol * 1e-2)
        assert list(mine.status) == ["settled"] * 2 == list(alone.status)
        assert np.all(mine.t_settle > 0.5)  # a real transient, not the initial state
        np.testing.assert_allclose(mine.t_settle, alone.t_settle, rtol=0, atol=tol)
        if name in ("polyakov", "zuo"):  # sign switching: joints slide, in few steps
            assert np.all(mine.sliding_steps > 10) and np.all(mine.steps < 200)


def test_adaptive_trajectory_agrees_with_rk4_at_a_small_step():
    """The arm tracking a moving reference under a disturbance, the proposed law at every
    stage: the adaptive record (rtol 1e-9) against fixed-step RK4 with continuous control at
    dt = 2e-4, on every sample of the common grid. The laws' exponents switch where
    ``|s_i| = 1`` and the ``tanh(lambda s_i / 2)`` is steep, kinks in the right-hand side where
    both integrators lose their order: the records agree to 1e-5 (measured 3.2e-6 at
    t = 1.66 s over 2 s; elsewhere below 1e-6)."""
    vlaw = joint_controllers({"type": "proposed", "label": "p", "k": [2.0, 1.5]}, ARM.joints)
    refs = [Reference("sin(0.5*pi*t)"), Reference("0.5*cos(0.5*pi*t)")]
    dist = _arm_disturbance()
    x0 = [[1.0, -0.5, 0.5, 0.0], [-0.3, 0.4, 0.0, 1.0]]
    dt = 2e-4
    fixed = simulate_joints(ARM, vlaw, refs, x0,
                            SimulationOptions(dt=dt, t_final=1.5, method="rk4",
                                              control_update="continuous", engine="numpy"),
                            dist)
    mine = simulate_joints_adaptive(ARM, vlaw, refs, x0, adaptive(1.5, dt, 1e-9, 1e-11), dist)
    assert mine.q.shape == fixed.q.shape == (7501, 2, 2)
    np.testing.assert_array_equal(mine.t, fixed.t)
    for a, b in ((mine.q, fixed.q), (mine.dq, fixed.dq), (mine.e1, fixed.e1)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-5)
    assert np.abs(mine.e1[0]).max() > 0.5  # a transient to agree on
    assert mine.info["steps"].max() < 5000  # error control, not a fixed fine step


def _arm_disturbance():
    d = [Disturbance("0.5*sin(2*t)"), Disturbance("0.5*cos(2*t)")]

    def dist(t, q, dq):
        return np.stack([np.broadcast_to(di(t, q[:, 0], dq[:, 0]), q[:, 0].shape)
                         for di in d], axis=1)

    return dist


def test_unforced_frictionless_arm_keeps_its_energy_to_the_tolerance():
    """``g = 0``, ``u = 0``, ``d = 0``: ``T = dq^T M dq / 2`` with ``M = B^-1`` is constant.
    The drift over 3 s is of the tolerance's order: below 100 rtol T at rtol 1e-9, and it
    grows when the tolerance is loosened (the check can fail)."""
    arm = TwoLinkArm(TwoLinkArmParams(form="rigid_links", g=0.0))

    def drift(rtol):
        tr = simulate_joints_adaptive(arm, unforced(), ZERO, [-0.5, 0.8, 0.6, -1.2],
                                      adaptive(3.0, 1e-2, rtol, rtol * 1e-2))
        q, dq = tr.q[:, 0], tr.dq[:, 0]
        _, B = arm.drift_gain(q, dq)
        T = 0.5 * np.einsum("ki,kij,kj->k", dq, np.linalg.inv(B), dq)
        return np.abs(T - T[0]).max() / T[0]

    tight, loose = drift(1e-9), drift(1e-5)
    assert tight < 100 * 1e-9, tight
    assert loose > 10 * tight, (loose, tight)


# ---------------------------------------------------------------------------------------------
# the controllers' bounds


EVIDENCE_LAWS = {
    "proposed": {"type": "proposed", "label": "proposed", "m1": 1.8, "m2": 5 / 9, "n1": 1.8,
                 "n2": 5 / 9, "k": 2, "h": 0.1, "lambda": 100, "switching": "smooth",
                 "derivative_term": "exact"},
    "li": {"type": "li", "label": "li", "k1": 1, "a1": 1.5, "k2": 1, "a2": 8, "alpha": 10,
           "beta": 10, "gamma1": 1.5, "gamma2": 2 / 3, "k": 2.1, "rho": 500},
}


@pytest.mark.parametrize("name", sorted(EVIDENCE_LAWS))
def test_settling_times_are_within_each_bound(name):
    """The arm of configs/arm_evidence.yaml regulated to 0 under ``|d_i| <= 0.5`` (below the
    switching gains): from states of size 0.1 to 30, every joint enters the band within the
    controller's overall bound (the largest of the joints' bounds)."""
    vlaw = joint_controllers(EVIDENCE_LAWS[name], ARM.joints)
    bound = max(c.bound().t_max for c in vlaw.controllers)
    u = np.random.default_rng(3).standard_normal((4, 4))
    x0 = np.array([0.1, 1.0, 5.0, 30.0])[:, None] * u / np.linalg.norm(u, axis=1)[:, None]
    x0 = x0[ARM.inside(x0[:, :2], x0[:, 2:])]
    res = joint_settling_batch(ARM, vlaw, ZERO, _arm_disturbance(), x0, t_max=10.0,
                               band=JointBand(0.01, 0.05), rtol=1e-4, atol=1e-7)
    assert list(res.status) == ["settled"] * len(x0), res.reason
    assert np.all(res.t_settle <= bound), (res.t_settle, bound)
    assert np.all(res.closest <= 1.0)


# ---------------------------------------------------------------------------------------------
# faults, per trajectory


def test_singular_gain_ends_only_its_trajectory_and_names_the_state():
    """``B = diag(1, max(q1, 0))``: the trajectory whose ``q1`` runs down to 0 faults there
    with the singular-B message; the other (``q1`` moving away from 0) reaches the horizon."""
    plant = Pinched(Pinched.Params())  # F = 0
    x0 = [[0.5, 0.0, -1.0, 0.0], [0.5, 0.0, 1.0, 0.0]]
    res = joint_settling_batch(plant, unforced(), ZERO, None, x0, t_max=1.0,
                               band=JointBand(1e-9, 1e-9))
    assert list(res.status) == ["gain", "horizon"]
    assert "B(q) singular" in res.reason[0] and "t = 0.5" in res.reason[0]
    assert res.x_end[0, 0] == pytest.approx(0.0, abs=1e-6)  # q1 at the singular set
    with pytest.raises(JointSimulationError) as info:
        simulate_joints_adaptive(plant, unforced(), ZERO, x0, adaptive(1.0))
    err = info.value
    assert err.controller == "off" and err.t == pytest.approx(0.5, abs=1e-6)
    assert set(err.joint_state) == {"q1", "q2", "dq1", "dq2"}
    assert "trajectory 0 of 2" in str(err) and "\n" not in str(err)


def test_leaving_the_valid_region_is_a_fault_of_that_trajectory():
    plant = TwoPendulums(TwoPendulumsParams())  # valid while |a|, |b| < pi/2
    x0 = [[0.0, 0.0, 0.1, 0.0], [0.0, 1.5, 0.0, 5.0]]
    res = joint_settling_batch(plant, unforced(), ZERO, None, x0, t_max=0.2,
                               band=JointBand(1e-9, 1e-9))
    assert list(res.status) == ["horizon", "region"]
    assert "|a| < pi/2 and |b| < pi/2" in res.reason[1]
    assert abs(res.x_end[1, 1]) >= np.pi / 2 - 1e-6


# ---------------------------------------------------------------------------------------------
# bad input, one line each


def test_a_law_with_states_is_refused():
    vlaw = joint_controllers({"type": "super_twisting", "label": "st"}, ARM.joints)
    with pytest.raises(FfntsmError, match=r"^controller 'st' carries a state \(v\).*rk4 or "
                                          r"euler$"):
        simulate_joints_adaptive(ARM, vlaw, ZERO, [0.1, 0, 0, 0], adaptive(0.1))


def test_sampled_control_is_refused():
    opts = replace(adaptive(0.1), control_update="sampled")
    with pytest.raises(FfntsmError, match="control_update must be continuous$"):
        simulate_joints_adaptive(ARM, unforced(), ZERO, [0.1, 0, 0, 0], opts)


def test_initial_states_of_the_wrong_width_are_refused():
    with pytest.raises(FfntsmError, match=r"x0 must have shape \(N, 4\), got \(1, 3\)"):
        simulate_joints_adaptive(ARM, unforced(), ZERO, [0.1, 0, 0], adaptive(0.1))


ARM_FILE = """\
name: arm_adaptive
plant: {type: two_link_arm}
reference: ["0", "0"]
disturbance: ["0", "0"]
initial_state: {x1: [0.5, -0.2], x2: [0.0, 0.0]}
controllers:
  - {type: %s, label: c}
simulation: {integrator: adaptive, dt: 0.001, t_final: 1, control_update: %s}
"""


@pytest.mark.parametrize("law, update, field, words", [
    ("proposed", "sampled", "simulation.control_update", "must be continuous with integrator "
                                                         "adaptive on n joints"),
    ("super_twisting", "continuous", "simulation.integrator",
     "controllers[0] (super_twisting 'c') carries a state ('v',): on n joints it runs on rk4 "
     "or euler, not adaptive"),
])
def test_an_unsupported_adaptive_combination_is_one_line(tmp_path, law, update, field, words):
    path = tmp_path / "arm.yaml"
    path.write_text(ARM_FILE % (law, update), encoding="utf-8")
    line = one_config_error(path)
    assert field in line and words in line, line


def test_an_adaptive_n_joint_file_runs(tmp_path):
    """``ffntsm run`` on an n-joint file with ``integrator: adaptive``: metrics from the
    adaptive record, the manifest naming the engine."""
    import json

    from ffntsm_cli.app.runner import run_experiment

    path = tmp_path / "arm.yaml"
    path.write_text(ARM_FILE % ("proposed", "continuous"), encoding="utf-8")
    out = run_experiment(path, out=tmp_path / "run").run_dir
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["engines"]["c"]["reason"].startswith("integrator: adaptive")
    assert "c,proposed" in (out / "metrics.csv").read_text(encoding="utf-8")


# ---------------------------------------------------------------------------------------------
# the evidence on the adaptive integrator


def test_adaptive_evidence_locates_the_entry_a_fine_rk4_record_brackets(tmp_path):
    """``evidence:`` with ``integrator: adaptive``: each state's settling time (the entry
    located on the dense output) lies within one sample of the first sample in the band of a
    fixed-step RK4 run with the law at every stage at dt = 2e-4 (an independent integration);
    EVIDENCE.md names the integrator and its tolerance."""
    import csv

    import yaml
    from typer.testing import CliRunner

    from ffntsm_cli.app.joint_evidence import initial_states
    from ffntsm_cli.app.joint_runner import build_joint
    from ffntsm_cli.cli.main import app
    from ffntsm_cli.config import load_experiment

    from .test_joint_runs import ARM as RUN

    doc = {**RUN, "reference": ["0", "0"], "disturbance": ["0.3*sin(2*t)", "0.3*cos(2*t)"],
           "controllers": RUN["controllers"][:1],
           "simulation": {"integrator": "adaptive", "control_update": "continuous",
                          "dt": 0.001, "t_final": 1.0, "rtol": 1e-6, "atol": 1e-9},
           "evidence": {"n": 4, "r_min": 0.05, "r_max": 20.0, "seed": 1, "threshold": 0.02,
                        "threshold2": 0.05, "t_max": 3.0}}
    cfg = tmp_path / "arm.yaml"
    cfg.write_text(yaml.safe_dump(doc), encoding="utf-8")
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(tmp_path / "run")])
    assert res.exit_code == 0, res.output
    text = (tmp_path / "run" / "EVIDENCE.md").read_text(encoding="utf-8")
    assert "**Adaptive**" in text and "`rtol = 1e-06`, `atol = 1e-09`" in text
    with open(tmp_path / "run" / "evidence.csv", newline="") as fh:
        row = next(csv.DictReader(fh))
    assert row["integrator"] == "adaptive" and row["settled"] == "4", row
    experiment = load_experiment(cfg)[0]
    built, ev = build_joint(experiment), experiment.evidence
    _, x0, _ = initial_states(ev, built.plant)
    vlaw = built.laws[0]
    dt = 2e-4
    fixed = simulate_joints(built.plant, vlaw, built.references, x0,
                            SimulationOptions(dt=dt, t_final=ev.t_max, method="rk4",
                                              control_update="continuous", engine="numpy"),
                            built.disturbance)
    inside = np.maximum(np.abs(fixed.e1) / ev.threshold,
                        np.abs(fixed.e2) / ev.threshold2).max(axis=2) <= 1.0
    first = fixed.t[np.argmax(inside, axis=0)]
    mine = joint_settling_batch(built.plant, vlaw, built.references, built.disturbance, x0,
                                t_max=ev.t_max, band=JointBand(ev.threshold, ev.threshold2),
                                rtol=1e-6, atol=1e-9)
    assert np.all(first - dt - 1e-6 <= mine.t_settle) and np.all(mine.t_settle <= first + 1e-6)
    assert float(row["worst_time"]) == pytest.approx(mine.t_settle.max(), rel=1e-12)


def test_zuos_underflow_at_a_large_state_is_the_laws_own_transient():
    """The one failed state of the adaptive arm evidence at ``|x0| <= 1000``
    (docs/multi_joint.md, ``tools/zuo_transient.py``, which finds it by sampling; written in
    here): Zuo's closed loop would bring a rate to zero within 1e-11 s, its Jacobian has an
    eigenvalue above 1e11 1/s, the others' are stable there; at rtol 1e-4 the step underflows,
    at 1e-3 the state settles."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / "zuo_transient.py"
    spec = importlib.util.spec_from_file_location("zuo_transient", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    exp, built = tool.experiment()
    x = np.array([-638.4202502404437, 655.3672016443859, -219.10851949419813,
                  90.21349218447163])
    found = tool.transient(exp, built, x)
    qdd, ttz, eig = found["zuo"]
    assert np.abs(qdd).min() > 1e13 and ttz < 1e-11 and eig > 1e11
    assert all(found[k][2] < 0 for k in ("proposed", "polyakov", "li"))
    sim = exp.simulation
    tight = tool.settle(exp, built, "zuo", x, sim.rtol, sim.atol)
    assert tight.status[0] == "underflow" and "step-size underflow" in tight.reason[0]
    assert tool.settle(exp, built, "zuo", x, 1e-3, 1e-5).status[0] == "settled"
