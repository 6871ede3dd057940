"""The realistic loop on n joints (issue 13, "the robustness study"): nominal model, control
period and delay, actuator per input, sensors.

Truths used: the one-joint realistic loop itself (a decoupled two-pendulum plant is two
one-joint plants, so the same operations in the same order give the same bits); the
saturation and delay identities (``|u_applied| <= limit``, ``u_applied(t_m) = u(t_{m-k})``);
the law of large numbers for the injected noise (the mean within 5 standard errors, the
sample variance within 5 of its standard errors).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ffntsm_cli.engine.joint_realistic import (
    JointSensor,
    actuator_columns,
    simulate_joints_realistic,
)
from ffntsm_cli.engine.multi_joint import JointSimulationError, simulate_joints
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model.actuator import actuator_vector
from ffntsm_cli.model.controllers.vector import joint_controllers
from ffntsm_cli.model.plants.base import PlantParams
from ffntsm_cli.model.plants.joints import JointPlant
from ffntsm_cli.model.signals import Disturbance, Reference
from tests.test_joint_runs import two_pendulums  # noqa: F401 (a fixture)
from tests.test_multi_joint import (
    CONTROLLERS,
    DECOUPLED_DISTS,
    DECOUPLED_REFS,
    DECOUPLED_X0,
    TwoPendulums,
    TwoPendulumsParams,
    assert_joint_by_joint,
    pendulum,
)

#: The model's pendulums: Table 1's with m and l off by 20 % and 10 % (the plant is
#: TwoPendulumsParams' defaults).
MODEL = TwoPendulumsParams(first=(9.8, 1.0, 0.12, 0.55), second=(9.8, 2.0, 0.25, 0.9))
#: Per-input actuators: input 0 saturated and rate-limited, input 1 lagged with a dead zone.
ACTUATORS = [{"limit": 5.0, "rate_limit": 300.0}, {"lag": 0.005, "dead_zone": 0.05,
                                                    "limit": 22.0}]


def opts(t_final=1.0, method="rk4", steps=1, delay=0, **kw):
    return SimulationOptions(dt=1e-3, t_final=t_final, method=method, engine="numpy",
                             control_steps=steps, control_delay=delay, **kw)


def dist_of(dists):
    def dist(t, q, dq):
        return np.stack([np.broadcast_to(d(t, q[:, i], dq[:, i]), q[:, i].shape)
                         for i, d in enumerate(dists)], axis=1)
    return dist


def realistic_runs(vlaw, o, model=None, actuators=None):
    """The decoupled plant on the n-joint realistic loop, and each pendulum alone on the
    one-joint realistic loop (numpy engine) with its joint's model and actuator."""
    plant = TwoPendulums(TwoPendulumsParams())
    refs = [Reference(r) for r in DECOUPLED_REFS]
    dists = [Disturbance(d) for d in DECOUPLED_DISTS]
    act = None if actuators is None else actuator_columns(actuators, 2)
    tr = simulate_joints_realistic(plant, vlaw, refs, DECOUPLED_X0, o, dist_of(dists),
                                   model=None if model is None else TwoPendulums(model),
                                   actuator=act)
    x0 = np.array(DECOUPLED_X0)
    ones = []
    for i, name in enumerate(("first", "second")):
        oi = o if actuators is None else dataclasses.replace(
            o, actuator=tuple(actuator_vector(**actuators[i])))
        mi = None if model is None else pendulum(getattr(model, name))
        ones.append(simulate(pendulum(getattr(plant.params, name)), vlaw.controllers[i],
                             refs[i], dists[i], x0[:, [i, 2 + i]], oi, model=mi))
    assert all(one.info["engine"] == "numpy" for one in ones)
    return tr, ones


def law(name):
    return joint_controllers(CONTROLLERS[name], TwoPendulums.joints)


@pytest.mark.parametrize("name", ["proposed", "zuo"])
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_model_mismatch_is_the_one_joint_run_joint_by_joint(name, method):
    tr, ones = realistic_runs(law(name), opts(method=method), model=MODEL)
    assert_joint_by_joint(tr, ones, what=name)
    ideal = simulate_joints(TwoPendulums(TwoPendulumsParams()), law(name),
                            [Reference(r) for r in DECOUPLED_REFS], DECOUPLED_X0,
                            opts(method=method), dist_of([Disturbance(d) for d in
                                                          DECOUPLED_DISTS]))
    assert not np.array_equal(ideal.u, tr.u)  # the model made a difference


def test_model_mismatch_continuous_control_joint_by_joint():
    o = dataclasses.replace(opts(), control_update="continuous")
    tr, ones = realistic_runs(law("proposed"), o, model=MODEL)
    assert_joint_by_joint(tr, ones, what="continuous")


@pytest.mark.parametrize("name", ["proposed", "super_twisting"])
def test_period_delay_actuator_is_the_one_joint_run_joint_by_joint(name):
    entry = CONTROLLERS.get(name, {"type": "super_twisting", "label": "st", "c": 2.0,
                                   "k1": 5.0, "k2": [3.0, 4.0]})
    vlaw = joint_controllers(entry, TwoPendulums.joints)
    tr, ones = realistic_runs(vlaw, opts(steps=5, delay=2), model=MODEL, actuators=ACTUATORS)
    assert_joint_by_joint(tr, ones, states=vlaw.state_names, what=name)
    for i, one in enumerate(ones):
        assert np.array_equal(tr.u_applied[:, :, i], one.u_applied), i
    assert np.abs(tr.u).max() > 22.0 and np.abs(tr.u_applied[:, :, 0]).max() == 5.0


def test_model_equal_to_the_plant_is_the_run_without_model():
    plant = TwoPendulums(TwoPendulumsParams())
    refs = [Reference(r) for r in DECOUPLED_REFS]
    d = dist_of([Disturbance(x) for x in DECOUPLED_DISTS])
    for o in (opts(), opts(steps=4, delay=1)):
        a = simulate_joints_realistic(plant, law("li"), refs, DECOUPLED_X0, o, d)
        b = simulate_joints_realistic(plant, law("li"), refs, DECOUPLED_X0, o, d,
                                      model=TwoPendulums(TwoPendulumsParams()))
        for k in ("q", "dq", "e1", "e2", "s", "u"):
            assert np.array_equal(getattr(a, k), getattr(b, k)), k


def arm_run(o, actuator=None, sensor=None, x0=((0.5, -0.4, 0.0, 0.0),)):
    from ffntsm_cli.model.plants.two_link_arm import TwoLinkArm, TwoLinkArmParams

    arm = TwoLinkArm(TwoLinkArmParams())
    vlaw = joint_controllers({"type": "proposed", "label": "p"}, arm.joints)
    refs = [Reference("0.2*sin(t)"), Reference("0")]
    return simulate_joints_realistic(arm, vlaw, refs, x0, o, actuator=actuator, sensor=sensor)


def test_saturation_holds_on_every_input():
    limits = [{"limit": 3.0}, {"limit": 1.5}]
    tr = arm_run(opts(t_final=2.0, steps=5), actuator_columns(limits, 2))
    for i, lim in enumerate((3.0, 1.5)):
        assert np.abs(tr.u_applied[:, 0, i]).max() <= lim
        assert np.abs(tr.u[:, 0, i]).max() > lim  # the command asked for more


def test_delay_of_k_samples_applies_the_command_k_periods_earlier():
    p, k = 5, 3
    tr = arm_run(opts(t_final=1.0, steps=p, delay=k))
    ua, u = tr.u_applied[:, 0, :], tr.u[:, 0, :]
    samples = np.arange(0, ua.shape[0], p)
    late = samples[samples >= k * p]
    assert np.array_equal(ua[late], u[late - k * p])
    assert np.all(ua[samples[samples < k * p]] == 0.0)  # nothing arrived yet
    for m in samples[:-1]:  # held over each period
        assert np.all(ua[m:m + p] == ua[m]) and np.all(u[m:m + p] == u[m])


STD = np.array([[1e-3, 1e-2], [2e-3, 5e-2]])


@pytest.mark.parametrize("kind", ["gaussian", "uniform"])
def test_sensor_noise_mean_and_std(kind):
    sensor = JointSensor(STD, np.zeros((2, 2)), kind, seed=7)
    x0 = np.tile([0.5, -0.4, 0.0, 0.0], (8, 1))
    tr = arm_run(opts(t_final=1.0, steps=2), sensor=sensor, x0=x0)
    samples = np.arange(0, tr.t.size, 2)
    for c, (mine, true) in enumerate(((tr.measured["q"], tr.q), (tr.measured["dq"], tr.dq))):
        for j in range(2):
            noise = (mine - true)[samples, :, j].ravel() / STD[j, c]
            n = noise.size  # 8 x 501 draws, independent (counter-based)
            assert abs(noise.mean()) < 5 / np.sqrt(n), (c, j)
            kurt = 3.0 if kind == "gaussian" else 1.8  # of the standard normal / uniform
            se_var = np.sqrt((kurt - 1) / n)
            assert abs(noise.var() - 1.0) < 5 * se_var, (c, j)


def test_sensor_same_seed_same_run_other_seed_other_run():
    def run(seed):
        return arm_run(opts(steps=2), sensor=JointSensor(STD, np.zeros((2, 2)), seed=seed))

    a, b, c = run(3), run(3), run(4)
    assert np.array_equal(a.u, b.u) and np.array_equal(a.q, b.q)
    assert not np.array_equal(a.u, c.u)


def test_sensor_quantization_steps():
    q = np.array([[1e-3, 1e-2], [1e-3, 1e-2]])
    tr = arm_run(opts(steps=2), sensor=JointSensor(np.zeros((2, 2)), q))
    for c, key in enumerate(("q", "dq")):
        for j in range(2):
            y = tr.measured[key][::2, 0, j] / q[j, c]
            np.testing.assert_allclose(y, np.rint(y), rtol=0, atol=1e-9)  # q rint(x/q) / q
            true = getattr(tr, key)[::2, 0, j]
            assert np.abs(tr.measured[key][::2, 0, j] - true).max() <= q[j, c] / 2 * (1 + 1e-9)


class ScaledParams(PlantParams):
    c: float = 1.0


class Scaled(JointPlant):
    """``F = 0``, ``B = diag(1, c)``: singular for ``c = 0``."""

    Params = ScaledParams
    dof = 2
    joints = ("q1", "q2")
    valid_region = "everywhere"

    def kernel_params(self):
        return [self.params.c]

    @staticmethod
    def joint_terms(p, t, q1, q2, dq1, dq2):
        z = 0.0 * q1
        return z, z, 1.0 + z, z, z, p[0] + z

    @staticmethod
    def joint_valid(p, q1, q2, dq1, dq2):
        return np.isfinite(q1) & np.isfinite(q2) & np.isfinite(dq1) & np.isfinite(dq2)


@pytest.mark.parametrize("steps", [1, 3])
def test_singular_model_gain_is_the_controllers_fault(steps):
    """A model whose ``B^`` is singular (``c = 0``) faults the controller at t = 0, naming
    the model's gain, while the true plant (``c = 1``) runs without it."""
    plant, model = Scaled(ScaledParams()), Scaled(ScaledParams(c=0.0))
    vlaw = joint_controllers({"type": "li", "label": "li"}, plant.joints)
    refs = [Reference("0"), Reference("0")]
    x0 = [[-0.5, 0.1, 0.0, 0.0]]
    simulate_joints_realistic(plant, vlaw, refs, x0, opts(steps=steps))
    with pytest.raises(JointSimulationError, match=r"'li': the model's input gain B\^\(q\) "
                                                   r"singular .* at t = 0 s"):
        simulate_joints_realistic(plant, vlaw, refs, x0, opts(steps=steps), model=model)


# ---------------------------------------------------------------------------------------------
# the experiment file: the sections through the runner, and bad input


def test_runner_decoupled_plant_with_model_control_actuator(two_pendulums):  # noqa: F811
    """The sections through the whole path: each joint's metrics are those of the one-joint
    file of that pendulum with its model, period, delay and actuator (the same numbers)."""
    from ffntsm_cli.app.runner import run_experiment

    refs, dists = list(DECOUPLED_REFS), ["0.3*sin(3*t)", "0.2*cos(t)"]
    ctrls = [{"type": "proposed", "label": "proposed", "alpha1": [1.0, 2.0], "k": [2.0, 1.5]}]
    x1, x2 = [0.3, -0.2], [0.1, 0.4]
    common = {"simulation": {"dt": 0.001, "t_final": 2.0}, "metrics": {"threshold": 0.05},
              "control": {"period": 0.004, "delay": 1}}
    acts = {"limit": [5.0, 22.0], "lag": [0.0001, 0.005]}
    res = run_experiment({
        "name": "two", "plant": {"type": "two_pendulums"}, "reference": refs,
        "disturbance": dists, "initial_state": {"x1": x1, "x2": x2}, "controllers": ctrls,
        "model": {"type": "two_pendulums", "first": list(MODEL.first),
                  "second": list(MODEL.second)},
        "actuator": acts, **common}, write=False)
    rows = res.rows
    params = TwoPendulumsParams()
    for i, name in enumerate(("first", "second")):
        g, mc, m, l = getattr(params, name)
        gm, mcm, mm, lm = getattr(MODEL, name)
        one = run_experiment({
            "name": "one", "plant": {"type": "inverted_pendulum", "g": g, "mc": mc, "m": m,
                                     "l": l},
            "model": {"type": "inverted_pendulum", "g": gm, "mc": mcm, "m": mm, "l": lm},
            "actuator": {k: v[i] for k, v in acts.items()},
            "reference": refs[i], "disturbance": dists[i],
            "initial_state": {"x1": x1[i], "x2": x2[i]},
            "controllers": [{k: (v[i] if isinstance(v, list) else v) for k, v in c.items()}
                            for c in ctrls], **common}, write=False).rows
        joint = TwoPendulums.joints[i]
        for mine, theirs in zip(rows, one, strict=True):
            for key in ("convergence_time", "iae", "steady_rms_e1"):
                assert mine[f"{key}_{joint}"] == theirs[key], (joint, key)
            for key in ("tv", "effort_l2_samples", "max_abs_u"):
                assert mine[f"{key}_u{i + 1}"] == theirs[key], (joint, key)
            assert np.isfinite(theirs["iae"])


@pytest.mark.parametrize("name, field", [
    ("joints_actuator_list_length", "actuator.limit"),
    ("joints_actuator_out_of_range", "actuator.rate_limit[1]"),
    ("joints_model_type", "model.type"),
    ("joints_sensor_list_length", "sensor.std.x1"),
    ("joints_control_period", "control.period"),
])
def test_bad_input_is_one_line_naming_the_field(name, field):
    from pathlib import Path

    from tests.conftest import one_config_error

    path = Path(__file__).parent / "bad_configs" / f"{name}.yaml"
    line = one_config_error(path)
    assert f" {field}" in line, line


def test_estimator_per_joint_is_the_estimator_run_on_the_measured_positions():
    """With ``measured: [x1]`` each joint's rate is Levant's differentiator on that joint's
    measured position: the recorded estimate equals the estimator run here on the recorded
    measurements (the same operations), and after its transient it tracks the true rate."""
    from ffntsm_cli.model.differentiator import LevantParams
    from ffntsm_cli.model.estimators.levant import (
        levant_estimator_start,
        levant_estimator_update,
    )

    p = LevantParams(L=50.0).vector()
    est = (levant_estimator_start, levant_estimator_update, 1, p)
    std = np.array([[1e-4, 0.0], [1e-4, 0.0]])
    period = 2
    tr = arm_run(opts(t_final=2.0, steps=period), sensor=JointSensor(std, np.zeros((2, 2)),
                                                                     seed=1, estimator=est))
    samples = np.arange(0, tr.t.size, period)
    h = period * 1e-3
    for j in range(2):
        y = tr.measured["q"][samples, 0, j]
        d = levant_estimator_start(y[0], p)
        mine = [d[1]]
        for m in range(1, y.size):
            d = levant_estimator_update(d, y[m], h, p)
            mine.append(d[1])
        assert np.array_equal(np.array(mine), tr.measured["dq"][samples, 0, j]), j
    # the loop on estimated rates still tracks: |e1_j| below 0.02 rad after 1 s (0.008 here;
    # the estimate itself chatters by up to about L h = 0.1 rad/s, Levant's sampled accuracy)
    assert np.abs(tr.e1[1000:, 0, :]).max() < 0.02


@pytest.mark.parametrize("steps", [1, 3])
def test_a_failing_trajectory_leaves_the_others_of_its_batch_running(steps):
    """With ``faults`` a batch runs on past a fault: the failed trajectory's error is the one
    its run alone raises (same controller, time, state and reason), and every other
    trajectory is its run alone (compared to 1e-12 relative: numpy's vectorised functions
    need not round a batch's lanes as a lone value's). ``steps = 1`` without an actuator
    takes the ideal loop (``simulate_joints``), ``steps = 3`` the realistic one."""
    from ffntsm_cli.model.plants.quadrotor_attitude import QuadrotorAttitude

    plant = QuadrotorAttitude(QuadrotorAttitude.Params())
    vlaw = joint_controllers({"type": "proposed", "label": "p"}, plant.joints)
    refs = [Reference("0")] * 3
    x0 = np.array([[0.2, -0.1, 0.3, 0.0, 0.0, 0.0],
                   [0.1, 1.5, 0.0, 0.0, 40.0, 0.0],  # pitch leaves |theta| < pi/2
                   [-0.3, 0.2, 0.1, 0.5, 0.0, -0.2]])
    o = opts(t_final=0.3, steps=steps)
    kw = {} if steps == 1 else {"actuator": actuator_columns([{"limit": 0.5}] * 3, 3)}
    faults: dict = {}
    batch = simulate_joints_realistic(plant, vlaw, refs, x0, o, faults=faults, **kw)
    assert list(faults) == [1]
    with pytest.raises(JointSimulationError) as alone:
        simulate_joints_realistic(plant, vlaw, refs, x0[1:2], o, **kw)
    assert str(faults[1]) == str(alone.value) and "valid region" in str(alone.value)
    for i in (0, 2):
        one = simulate_joints_realistic(plant, vlaw, refs, x0[i:i + 1], o, **kw)
        np.testing.assert_allclose(batch.q[:, i], one.q[:, 0], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(batch.u[:, i], one.u[:, 0], rtol=1e-12, atol=1e-12)
    with pytest.raises(JointSimulationError, match=r"\(trajectory 1 of 3\)"):
        simulate_joints_realistic(plant, vlaw, refs, x0, o, **kw)  # without faults: raised


def _noise_run(sensor, N=4000, samples=40, h=2e-3):
    """``n`` of every sample of ``N`` trajectories at rest without quantization (the measured
    state is then ``std n`` exactly): ``(samples, 2, N, n)``, and the poles."""
    from ffntsm_cli.engine.joint_realistic import measure_joints

    q = np.zeros((N, 2))
    tid = np.arange(N)
    poles, prev, out = sensor.poles(h), None, []
    for m in range(samples):
        qm, dqm, prev = measure_joints(sensor, tid, m, q, q, poles, prev)
        assert np.array_equal(qm, sensor.std[:, 0] * prev[0])  # at rest: std n exactly
        assert np.array_equal(dqm, sensor.std[:, 1] * prev[1])
        out.append(prev)
    return np.array(out), poles


def test_band_limited_noise_per_channel_is_the_stationary_ou_sampling():
    """``tau > 0`` on a channel: its noise keeps unit variance at every sample (stationary from
    ``n_0 = w_0``) and its lag-1 correlation is the pole ``exp(-h/tau)``; a white channel
    (``tau = 0``) has none. Over 4000 trajectories the estimates' standard errors are about
    0.016 (variance) and 0.006 (correlation at a = 0.94); the bounds are 5 of them."""
    tau = np.array([[1 / (2 * np.pi * 5.0), 0.0], [0.0, 1 / (2 * np.pi * 20.0)]])
    sensor = JointSensor(np.ones((2, 2)), np.zeros((2, 2)), seed=11, tau=tau)
    n, poles = _noise_run(sensor)
    assert poles[0, 0] == pytest.approx(np.exp(-2e-3 * 2 * np.pi * 5.0), rel=1e-15)
    for j, c in ((0, 0), (1, 1), (0, 1), (1, 0)):
        x = n[:, c, :, j]  # (samples, N)
        assert np.all(np.abs(x.var(axis=1) - 1.0) < 0.08), (j, c)
        corr = np.mean(x[1:] * x[:-1]) / np.mean(x * x)
        assert abs(corr - poles[j, c]) < 0.03, (j, c, corr, poles[j, c])


def test_joint_0_band_limited_noise_is_the_one_joint_sensors():
    """Joint 0's channels are the one-joint sensor's (0 and 1): with the same pole its noise
    is that of :func:`ffntsm_cli.engine.realistic.measure`, the same operations in the same
    order, so equal to the bit; white channels (``tau`` 0) stay the draws themselves."""
    from ffntsm_cli.engine.realistic import measure, sensor_vector

    tau = np.array([[0.01, 0.004], [0.0, 0.0]])
    sensor = JointSensor(np.array([[1e-3, 1e-2], [1e-3, 1e-2]]), np.zeros((2, 2)), seed=3,
                         tau=tau)
    n, poles = _noise_run(sensor, N=5, samples=30)
    sen = np.array(sensor_vector("gaussian", (1e-3, 1e-2), (0.0, 0.0), None, (0.01, 0.004)))
    n1 = n2 = np.zeros(5)
    for m in range(30):
        _, _, n1, n2 = measure(sen, 3, np.arange(5), m, np.zeros(5), np.zeros(5), n1, n2,
                               poles[0, 0], poles[0, 1])
        assert np.array_equal(n[m, 0, :, 0], n1) and np.array_equal(n[m, 1, :, 0], n2)
    white = JointSensor(sensor.std, sensor.quantization, seed=3)
    assert white.poles(2e-3) is None
    w, _ = _noise_run(white, N=5, samples=30)
    assert np.array_equal(w[:, :, :, 1], n[:, :, :, 1])  # joint 1 is white in both


def test_bandwidth_in_a_file_reaches_the_loop_and_white_resolves_as_before(tmp_path):
    from ffntsm_cli.config import load_experiment
    from ffntsm_cli.config.joint_realism import run_arguments

    doc = {"name": "bw", "plant": {"type": "two_link_arm"}, "reference": ["0", "0"],
           "initial_state": {"x1": [0.1, 0.0], "x2": [0.0, 0.0]},
           "controllers": [{"type": "proposed", "label": "p"}],
           "simulation": {"dt": 1e-3, "t_final": 0.1},
           "control": {"period": 2e-3},
           "sensor": {"std": {"x1": 1e-3}, "bandwidth": {"x1": [5, 0], "x2": 20}}}
    exp, _ = load_experiment(doc)
    _, kw = run_arguments(exp, lambda cfg: None)
    f = np.array([[5.0, 20.0], [0.0, 20.0]])
    np.testing.assert_allclose(kw["sensor"].tau, np.where(f > 0, 1 / (2 * np.pi * np.maximum(
        f, 1e-300)), 0.0), rtol=1e-15)
    assert "bandwidth" in exp.model_dump(mode="json")["sensor"]
    del doc["sensor"]["bandwidth"]
    exp, _ = load_experiment(doc)
    assert "bandwidth" not in exp.model_dump(mode="json")["sensor"]


def test_the_loop_measures_with_band_limited_noise():
    """Through :func:`simulate_joints_realistic` (the noise is what the controller saw less
    the true state): lag-1 correlation the pole on the band-limited channel, about 0 on the
    white one (8 x 500 samples, standard error about 0.016)."""
    tau = np.array([[1 / (2 * np.pi * 5.0), 0.0], [0.0, 0.0]])
    sensor = JointSensor(STD, np.zeros((2, 2)), seed=7, tau=tau)
    x0 = np.tile([0.5, -0.4, 0.0, 0.0], (8, 1))
    tr = arm_run(opts(t_final=1.0, steps=2), sensor=sensor, x0=x0)
    samples = np.arange(0, tr.t.size, 2)
    pole = sensor.poles(2e-3)[0, 0]
    for j, expected in ((0, pole), (1, 0.0)):
        x = (tr.measured["q"] - tr.q)[samples, :, j] / STD[j, 0]
        corr = np.mean(x[1:] * x[:-1]) / np.mean(x * x)
        assert abs(corr - expected) < 0.08, (j, corr, expected)
