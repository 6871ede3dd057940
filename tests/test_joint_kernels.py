"""The compiled n-joint engine (engine/joint_kernels.py) against the numpy n-joint engine.

Truths used: the numpy engine (tests/test_multi_joint.py checks it against the n = 1 engine,
the reaching law (17) and a hand-written LAPACK loop); the metrics of the record
(:func:`ffntsm_cli.model.metrics.compute_metrics`, ``numpy.linalg.norm``); the elimination of
:func:`ffntsm_cli.model.controllers.vector.solve`; a batch is its trajectories run alone.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from ffntsm_cli.engine.joint_kernels import load, simulate_joints_compiled
from ffntsm_cli.engine.multi_joint import JointSimulationError, simulate_joints
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.steps import B_MIN, GAIN_VANISHED, LEFT_REGION, OK
from ffntsm_cli.model.cache import CACHE_ENV, KERNEL_PREFIX
from ffntsm_cli.model.controllers.vector import joint_controllers, solve
from ffntsm_cli.model.errors import ExpressionError, FfntsmError
from ffntsm_cli.model.joint_signals import JointDisturbance
from ffntsm_cli.model.metrics import compute_metrics, convergence_time, integral_errors
from ffntsm_cli.model.plants.base import PlantParams
from ffntsm_cli.model.plants.joints import JointPlant
from ffntsm_cli.model.plants.quadrotor_attitude import QuadrotorAttitude, QuadrotorAttitudeParams
from ffntsm_cli.model.plants.two_link_arm import TwoLinkArm, TwoLinkArmParams
from ffntsm_cli.model.signals import Reference

pytestmark = pytest.mark.skipif(os.environ.get("FFNTSM_ENGINE") == "numpy",
                                reason="the compiled engine is off")

ARM = TwoLinkArm(TwoLinkArmParams())
QUAD = QuadrotorAttitude(QuadrotorAttitudeParams(omega_r=30.0))
CASES = {
    "arm": (ARM, ["sin(0.5*pi*t)", "0.5*cos(0.5*pi*t)"],
            ["0.5*sin(2*t) + 0.2*sin(q2)", "0.5*cos(2*t) + 0.1*dq1"],
            [[1.0, -0.5, 0.5, 0.0], [0.2, 0.3, -0.1, 0.4], [-1.0, 2.0, 0.0, -1.0]]),
    "quadrotor": (QUAD, ["0.1*sin(t)", "-0.1", "0.3*t"],
                  ["0.3*sin(3*t)", "0.2*theta*dpsi", "0.1*dphi"],
                  [[0.3, -0.2, 0.5, 0.0, 0.1, -0.2], [-0.2, 0.4, 0.0, 1.0, 0.0, 0.5]]),
}
GAINS = {"type": "proposed", "label": "proposed", "alpha1": [1.0, 2.0, 1.5], "k": 2.0}


def setup(name, disturbed=True):
    plant, refs, dists, x0 = CASES[name]
    gains = {k: (v[:plant.dof] if isinstance(v, list) else v) for k, v in GAINS.items()}
    vlaw = joint_controllers(gains, plant.joints)
    dist = JointDisturbance(dists, plant.joints) if disturbed else None
    return plant, vlaw, [Reference(r) for r in refs], dist, np.array(x0)


def opts(t_final=1.0, dt=1e-3, **kw):
    return SimulationOptions(**{"dt": dt, "t_final": t_final, "engine": "kernel", **kw})


FIELDS = ("q", "dq", "e1", "e2", "s", "u")
#: Horizons of the comparison. numba (glibc's libm) and numpy evaluate pow, sin and cos to
#: within an ulp, so the engines' inputs differ by an ulp from the first steps on; once a
#: joint's error is in the sampled sliding mode's chattering (the disturbed quadrotor's pitch,
#: |e1| ~ 1e-8, from about 0.9 s with Euler and 1.25 s with RK4 here) such a difference grows
#: tenfold every few steps in either engine (with RK4 its u differs by 1e-16 at 1.25 s and by
#: 1e-3 at 1.5 s), so the comparison stops before it.
HORIZON = {"arm": 2.0, "quadrotor": 0.8}


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("method", ["rk4", "euler"])
@pytest.mark.parametrize("disturbed", [True, False])
def test_compiled_engine_agrees_with_numpy_engine(name, method, disturbed):
    plant, vlaw, refs, dist, x0 = setup(name, disturbed)
    o = opts(HORIZON[name], method=method)
    a = simulate_joints_compiled(plant, vlaw, refs, x0, o, dist)
    b = simulate_joints(plant, vlaw, refs, x0, o, dist)
    assert a.info["engine"] == "kernel"
    assert np.array_equal(a.t, b.t) and np.array_equal(a.qd, b.qd) and a.joints == b.joints
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape == (len(a.t), len(x0), plant.dof)
        span = np.ptp(y)
        assert span > 0.0
        assert np.max(np.abs(x - y)) <= 1e-9 * span, f
    assert np.abs(b.u).max() > 0.1


def test_a_batch_equals_its_trajectories_run_alone_on_any_number_of_threads():
    plant, vlaw, refs, dist, x0 = setup("arm")
    x0 = np.vstack([x0] * 3) + np.linspace(0, 0.3, 9)[:, None]
    batch = simulate_joints_compiled(plant, vlaw, refs, x0, opts(threads=2), dist)
    for i in range(len(x0)):
        one = simulate_joints_compiled(plant, vlaw, refs, x0[i], opts(threads=1), dist)
        for f in FIELDS:
            assert np.array_equal(getattr(batch, f)[:, i], getattr(one, f)[:, 0]), (i, f)
    summ = simulate_joints_compiled(plant, vlaw, refs, x0, opts(record=False, threads=2), dist)
    for i in range(len(x0)):
        one = simulate_joints_compiled(plant, vlaw, refs, x0[i], opts(record=False), dist)
        for j in range(plant.dof):
            for mode in ("first_entry", "last_exit"):
                mine, alone = summ.per_joint[j].metrics(i, mode), one.per_joint[j].metrics(0, mode)
                assert list(mine) == list(alone)
                np.testing.assert_array_equal(list(mine.values()), list(alone.values()))
            np.testing.assert_array_equal(summ.norm.iae[i], one.norm.iae[0])
        assert np.array_equal(summ.q[i], one.q[0]) and np.array_equal(summ.dq[i], one.dq[0])


@pytest.mark.parametrize("name", sorted(CASES))
def test_summary_mode_equals_the_statistics_of_the_record(name):
    plant, vlaw, refs, dist, x0 = setup(name)
    kw = dict(threshold=0.02, sample_step=4e-3, window=(0.5, 2.5))
    full = simulate_joints_compiled(plant, vlaw, refs, x0, opts(3.0), dist)
    summ = simulate_joints_compiled(plant, vlaw, refs, x0, opts(3.0, record=False, **kw), dist)
    assert summ.ok.all() and summ.info["engine"] == "kernel" and summ.reasons == ["ok"] * len(x0)
    checked = 0
    for i in range(len(x0)):
        for j in range(plant.dof):
            e1, u = full.e1[:, i, j], full.u[:, i, j]
            for mode in ("first_entry", "last_exit"):
                want = compute_metrics(full.t, e1, u, 1e-3, mode=mode, **kw)
                got = summ.per_joint[j].metrics(i, mode)
                for key, value in want.items():
                    assert (np.isnan(value) and np.isnan(got[key])) or \
                        got[key] == pytest.approx(value, rel=1e-12, abs=1e-300), (i, j, key)
                    checked += not np.isnan(value)
        norm = np.linalg.norm(full.e1[:, i, :], axis=1)
        for mode in ("first_entry", "last_exit"):
            assert summ.norm.convergence_time(mode)[i] == pytest.approx(
                convergence_time(full.t, norm, 0.02, mode), rel=1e-12)
        for key, value in integral_errors(full.t, norm).items():
            assert getattr(summ.norm, key)[i] == pytest.approx(value, rel=1e-12)
        assert np.array_equal(summ.q[i], full.q[-1, i]) and np.array_equal(summ.dq[i],
                                                                             full.dq[-1, i])
    assert checked > 20 * len(x0)
    assert np.all(np.isfinite(summ.norm.first_entry_time))  # the loops converged


@pytest.mark.parametrize("every", [3, 7])
def test_record_every_keeps_every_kth_sample_of_the_full_record(every):
    """``record_every``: the record is the full record's samples ``0, k, 2k, ...`` bit for bit
    (the integration still steps by ``dt``; 7 does not divide the 2000 steps), on the
    compiled and on the numpy engine; the summaries are the statistics of that record, their
    last state its last sample."""
    plant, vlaw, refs, dist, x0 = setup("arm")
    full = simulate_joints_compiled(plant, vlaw, refs, x0, opts(2.0), dist)
    kw = dict(threshold=0.02, sample_step=every * 2e-3, window=(0.5, 1.9))
    for engine in ("kernel", "numpy"):
        cut = simulate_joints_compiled(plant, vlaw, refs, x0,
                                       opts(2.0, record_every=every, engine=engine), dist)
        assert np.array_equal(cut.t, full.t[::every]) and np.array_equal(cut.qd, full.qd[::every])
        for f in FIELDS:
            x, y = getattr(cut, f), getattr(full, f)[::every]
            assert x.shape == y.shape
            if engine == "kernel":
                assert np.array_equal(x, y), f
            else:
                assert np.max(np.abs(x - y)) <= 1e-9 * np.ptp(y), f
    summ = simulate_joints_compiled(plant, vlaw, refs, x0,
                                    opts(2.0, record_every=every, record=False, **kw), dist)
    t, k = full.t[::every], len(full.t[::every]) - 1
    for i in range(len(x0)):
        for j in range(plant.dof):
            want = compute_metrics(t, full.e1[::every, i, j], full.u[::every, i, j],
                                   every * 1e-3, mode="first_entry", **kw)
            got = summ.per_joint[j].metrics(i, "first_entry")
            for key, value in want.items():
                assert (np.isnan(value) and np.isnan(got[key])) or \
                    got[key] == pytest.approx(value, rel=1e-12, abs=1e-300), (i, j, key)
        assert np.array_equal(summ.q[i], full.q[k * every, i])


# ---------------------------------------------------------------------------------------------
# faults


def pinched_terms(p, t, q1, q2, dq1, dq2):
    """``F = 0``, ``B = diag(1, max(q1, 0))``: singular once ``q1 <= 0``."""
    z = 0.0 * q1
    return z, z, 1.0 + z, z, z, np.maximum(q1, 0.0)


def pinched_valid(p, q1, q2, dq1, dq2):
    return np.isfinite(q1) & np.isfinite(q2) & np.isfinite(dq1) & np.isfinite(dq2)


class Pinched(JointPlant):
    Params = PlantParams
    dof = 2
    joints = ("q1", "q2")
    valid_region = "everywhere"
    joint_terms = staticmethod(pinched_terms)
    joint_valid = staticmethod(pinched_valid)

    def kernel_params(self):
        return [0.0]


PINCHED = Pinched(PlantParams())
FAULTS = {
    "singular B": (PINCHED, ["0.5 - t", "0"], None, [0.5, 0.0, -1.0, 0.0], GAIN_VANISHED),
    "left the region": (QuadrotorAttitude(QuadrotorAttitudeParams()), ["0", "0", "0"], None,
                        [0.0, 1.5, 0.0, 0.0, 5.0, 0.0], LEFT_REGION),
    "NaN state": (ARM, ["0", "0"], ["sqrt(0.3 - t)", "0"], [0.1, 0.0, 0.0, 0.0], 1),
    "blow-up": (ARM, ["0", "0"], ["exp(40*t)", "0"], [0.1, 0.0, 0.0, 0.0], 3),
}


@pytest.mark.parametrize("case", sorted(FAULTS))
def test_faults_match_the_numpy_engine(case):
    plant, refs, dists, x0, code = FAULTS[case]
    vlaw = joint_controllers({"type": "proposed", "label": "pinch", "derivative_term": "exact"},
                             plant.joints)
    dist = None if dists is None else JointDisturbance(dists, plant.joints)
    references = [Reference(r) for r in refs]
    o = opts(1.0)
    errors = []
    for run in (simulate_joints, simulate_joints_compiled):
        with pytest.raises(JointSimulationError) as info:
            run(plant, vlaw, references, x0, o, dist)
        errors.append(info.value)
    numpy_err, kernel_err = errors
    assert abs(kernel_err.t - numpy_err.t) <= 1e-3 + 1e-12
    assert kernel_err.controller == numpy_err.controller == "pinch"
    reason = numpy_err.reason.split(" (det B")[0]
    assert kernel_err.reason.startswith(reason) and kernel_err.joint_state.keys() == \
        numpy_err.joint_state.keys()
    if case in ("singular B", "left the region"):  # no growth of ulps: the same state, words
        assert str(kernel_err) == str(numpy_err)
    # the summary mode: the same fault for this trajectory; at rest, the quadrotor runs on
    summ = simulate_joints_compiled(plant, vlaw, references, np.array([x0, np.zeros(len(x0))]),
                                    opts(1.0, record=False), dist)
    assert summ.status[0] == code and summ.fault_time[0] == kernel_err.t
    assert summ.reasons[0].startswith(kernel_err.reason.split(" (trajectory")[0])
    assert f"at t = {kernel_err.t:.6g} s" in summ.reasons[0]
    assert np.isnan(summ.per_joint[0].tv[0]) and np.isnan(summ.norm.first_entry_time[0])
    if case == "left the region":
        assert summ.status[1] == OK and np.isfinite(summ.per_joint[0].tv[1])


def test_the_singular_fault_names_the_pivot_and_the_first_trajectory():
    vlaw = joint_controllers({"type": "proposed", "label": "pinch", "derivative_term": "exact"},
                             PINCHED.joints)
    refs = [Reference("0.5 - t"), Reference("0")]
    x0 = [[2.0, 0.0, -1.0, 0.0], [0.5, 0.0, -1.0, 0.0], [0.5, 0.0, -1.0, 0.0]]
    with pytest.raises(JointSimulationError) as info:
        simulate_joints_compiled(PINCHED, vlaw, refs, x0, opts(2.0))
    err = info.value
    assert f"< {B_MIN:g} max(1, max|B_ij|))" in err.reason
    assert err.reason.endswith("(trajectory 1 of 3)")  # the earliest; the lowest index on a tie


# ---------------------------------------------------------------------------------------------
# the solve, the disturbance, the engine switch, the cache


def test_compiled_solve_is_the_numpy_elimination_bit_for_bit():
    plant, vlaw, _, dist, _ = setup("quadrotor")
    module, _ = load(plant, vlaw, dist)
    rng = np.random.default_rng(7)
    B = rng.normal(size=(200, 3, 3))
    B[:50] = np.triu(B[:50])  # no swap needed
    B[50:60, 0, 0] = 0.0  # a swap forced
    v = rng.normal(size=(200, 3))
    u, pivot, det = solve(B, v)
    A, x, w = np.empty((3, 3)), np.empty(3), np.empty(3)
    for i in range(len(B)):
        p, d = module.joint_solve(B[i], v[i], A, x, w)
        assert np.array_equal(w, u[i]) and p == pivot[i], i
        assert d == pytest.approx(det[i], rel=1e-14)
    assert np.isnan(module.joint_solve(np.full((3, 3), np.nan), v[0], A, x, w)[0])


def test_a_joint_disturbance_checks_its_expressions_and_evaluates_on_a_batch():
    d = JointDisturbance(["0.5*sin(2*t) + q2", "dq1*dq2"], ("q1", "q2"))
    q, dq = np.array([[0.1, 0.2], [0.3, 0.4]]), np.array([[1.0, 2.0], [3.0, 4.0]])
    got = d(0.25, q, dq)
    np.testing.assert_allclose(got, [[0.5 * np.sin(0.5) + 0.2, 2.0], [0.5 * np.sin(0.5) + 0.4,
                                                                     12.0]], rtol=1e-15)
    assert d.kernel_sources() is not None and len(d.kernel_sources()) == 2
    with pytest.raises(ExpressionError, match="3 expressions for the 2 joints"):
        JointDisturbance(["0", "0", "0"], ("q1", "q2"))
    with pytest.raises(ExpressionError):
        JointDisturbance(["q3", "0"], ("q1", "q2"))
    with pytest.raises(ExpressionError, match="joint name 'pi'"):
        JointDisturbance(["0", "0"], ("pi", "q2"))


def test_a_plain_callable_disturbance_runs_on_numpy_unless_the_kernel_is_required():
    plant, vlaw, refs, dist, x0 = setup("arm")

    def plain(t, q, dq):
        return dist(t, q, dq)

    tr = simulate_joints_compiled(plant, vlaw, refs, x0, opts(engine="auto"), plain)
    assert tr.info["engine"] == "numpy" and "printed expression" in tr.info["engine_note"]
    want = simulate_joints(plant, vlaw, refs, x0, opts(), plain)
    assert np.array_equal(tr.u, want.u)
    with pytest.raises(FfntsmError, match="no compiled n-joint kernel"):
        simulate_joints_compiled(plant, vlaw, refs, x0, opts(), plain)
    with pytest.raises(FfntsmError, match="no compiled n-joint kernel"):
        simulate_joints_compiled(plant, vlaw, refs, x0, opts(engine="auto", record=False), plain)
    tr = simulate_joints_compiled(plant, vlaw, refs, x0, opts(engine="numpy"), dist)
    assert tr.info["engine"] == "numpy" and np.array_equal(tr.u, want.u)


def test_a_warm_process_loads_the_joint_kernel_from_the_cache(tmp_path):
    code = ("from tests.test_joint_kernels import setup, opts;"
            "from ffntsm_cli.engine.joint_kernels import simulate_joints_compiled;"
            "plant, vlaw, refs, dist, x0 = setup('arm');"
            "tr = simulate_joints_compiled(plant, vlaw, refs, x0, opts(0.1), dist);"
            "print(tr.info['engine_note'])")
    env = {**os.environ, CACHE_ENV: str(tmp_path)}
    root = os.path.dirname(os.path.dirname(__file__))
    notes = [subprocess.run([sys.executable, "-c", code], env=env, cwd=root, check=True,
                            capture_output=True, text=True).stdout.strip() for _ in range(2)]
    assert notes == ["compiled into the kernel cache", "loaded from the kernel cache"]
    files = [p.name for p in tmp_path.glob("*.py")]
    assert len(files) == 1 and files[0].startswith(f"{KERNEL_PREFIX}joints_")
