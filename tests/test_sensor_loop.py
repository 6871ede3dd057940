"""The realistic loop's sensors (issue 12, "Sensors"; docs/robustness.md#sensors-in-the-loop).

At each control sample the controller sees ``quantize(x + std w, q)`` per state
(:func:`ffntsm_cli.engine.realistic.measure`), the plant integrating the true ``x``. What is
checked here, against the definitions and not against the code's own numbers:

* the injected noise (measured minus true, at the samples, ``q = 0``) has its sample mean and
  variance inside their 99.9% confidence intervals, Gaussian and uniform (where it also stays
  inside ``[-sqrt(3) std, sqrt(3) std]``);
* the same seed gives bit-identical records, another seed other ones;
* a trajectory alone gives the same noise, and the same record, as in a batch of several
  (the draws are a pure function of ``(seed, trajectory, sample, channel)``);
* quantized measurements are whole multiples of ``q`` and within ``q/2`` of the truth;
* the metrics are on the true state (``x1, e1`` recorded are the truth's);
* kernel and numpy within a stated tolerance;
* bad input: one line naming the field and its allowed range.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from ffntsm_cli.config import load_experiment
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.realistic import sensor_vector
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model.errors import ConfigError
from tests.conftest import CONFIGS, one_config_error, write
from tests.test_kernels import DI, ZERO_D, ZERO_REF, controller

PROPOSED = controller("proposed")
X0 = np.array([[2.0, -1.0], [1.0, 0.5], [-0.5, 0.2], [0.3, -2.0]])
#: Two-sided 99.9% quantile of the standard normal.
Z999 = 3.2905267314919255


def _sim(engine, x0, seed=7, trajectories=None, noise="gaussian", std=(1e-3, 1e-2),
         q=(0.0, 0.0), t_final=2.0, control_steps=1):
    o = SimulationOptions(dt=1e-3, t_final=t_final, engine=engine, control_steps=control_steps,
                          sensor=tuple(sensor_vector(noise, std, q)), sensor_seed=seed)
    return simulate(DI, PROPOSED, ZERO_REF, ZERO_D, x0, o, trajectories=trajectories)


@pytest.mark.parametrize("noise", ["gaussian", "uniform"])
def test_the_injected_noise_has_the_mean_and_std_asked_for(noise):
    std = (1e-3, 1e-2)
    tr = _sim("numpy", X0, noise=noise, std=std)
    # kurtosis mu4 / sigma^4 of the noise: 3 (normal), 9/5 (uniform)
    kurt = 3.0 if noise == "gaussian" else 1.8
    for c, (true, meas) in enumerate(((tr.x1, tr.x1_measured), (tr.x2, tr.x2_measured))):
        d = (meas - true).ravel()
        n = d.size
        assert n == X0.shape[0] * 2001
        sigma = std[c]
        assert abs(d.mean()) < Z999 * sigma / math.sqrt(n)
        var = np.mean(d * d)  # the mean is known (0): the variance's estimator
        # Var(mean of w^2) = (mu4 - sigma^4) / n (central limit: n = 8004)
        assert abs(var - sigma ** 2) < Z999 * sigma ** 2 * math.sqrt((kurt - 1.0) / n)
        if noise == "uniform":
            assert np.max(np.abs(d)) <= math.sqrt(3.0) * sigma * (1 + 1e-9)
            assert np.max(np.abs(d)) > 0.99 * math.sqrt(3.0) * sigma  # the range is used
        else:
            assert np.max(np.abs(d)) > 3.0 * sigma  # tails exist (P(fail) ~ 1e-9)
    # the two channels are independent streams: correlation within its 99.9% interval
    r = np.corrcoef((tr.x1_measured - tr.x1).ravel(), (tr.x2_measured - tr.x2).ravel())[0, 1]
    assert abs(r) < Z999 / math.sqrt(X0.shape[0] * 2001)


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
def test_same_seed_same_bits_other_seed_other_noise(engine):
    a, b, c = (_sim(engine, X0, seed=s) for s in (7, 7, 8))
    for name in ("x1", "x2", "u", "s", "x1_measured", "x2_measured"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.x1_measured - a.x1, c.x1_measured - c.x1)
    assert not np.array_equal(a.u, c.u)


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
def test_a_trajectory_alone_sees_the_noise_it_sees_in_a_batch(engine):
    batch = _sim(engine, X0)
    for i in (0, 2, 3):
        alone = _sim(engine, X0[i], trajectories=[i])
        for name in ("x1", "x2", "u", "x1_measured", "x2_measured"):
            assert np.array_equal(getattr(alone, name)[:, 0], getattr(batch, name)[:, i]), name
    # numbered otherwise, it is another trajectory's noise
    other = _sim(engine, X0[2], trajectories=[0])
    assert not np.array_equal(other.x1_measured[:, 0] - other.x1[:, 0],
                              batch.x1_measured[:, 2] - batch.x1[:, 2])


@pytest.mark.parametrize("q", [2.0 ** -10, 1e-3])
def test_quantized_measurements_are_whole_multiples_of_q(q):
    tr = _sim("numpy", X0, std=(0.0, 0.0), q=(q, 4 * q))
    for true, meas, step in ((tr.x1, tr.x1_measured, q), (tr.x2, tr.x2_measured, 4 * q)):
        k = meas / step
        assert np.max(np.abs(k - np.rint(k))) < 1e-9  # exact for q a power of two
        if q == 2.0 ** -10:
            assert np.array_equal(k, np.rint(k))
        assert np.max(np.abs(meas - true)) <= step / 2 * (1 + 1e-9)
        assert np.max(np.abs(meas - true)) > 0.4 * step  # the quantizer acts
    # the recorded state and error are the truth's: x1 integrates x2 (not the measured one)
    assert not np.array_equal(tr.x1, tr.x1_measured)
    assert np.array_equal(tr.e1, tr.x1 - 0.0)


def test_held_between_samples_with_a_control_period():
    p = 5
    tr = _sim("numpy", X0[:1], control_steps=p)
    m = tr.x1_measured[:, 0]
    for k0 in range(0, 1995, p):  # constant over each period, measured at its first step
        assert np.all(m[k0:k0 + p] == m[k0])
    assert not np.all(m[0:p] == m[p:2 * p])


def test_kernel_and_numpy_agree():
    # the noise words are the same integers; log, cos, sin may differ by an ulp between numba
    # and numpy, and a sliding mode amplifies that: 1e-6 of each signal's range over 0.5 s
    a, b = _sim("numpy", X0, t_final=0.5), _sim("kernel", X0, t_final=0.5)
    assert b.info["engine"] == "kernel"
    for name in ("x1", "x2", "x1_measured", "x2_measured"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.max(np.abs(x - y)) <= 1e-6 * (np.ptp(x) + 1e-300), name
    na, nb = a.x1_measured[0] - a.x1[0], b.x1_measured[0] - b.x1[0]  # the first draws
    assert np.max(np.abs(na - nb)) <= 1e-15


def _doc(**changes):
    data = yaml.safe_load((CONFIGS / "double_integrator.yaml").read_text())
    data.update(changes)
    return data


def test_a_config_with_a_sensor_runs_it(tmp_path):
    cfg = write(tmp_path, yaml.safe_dump(_doc(sensor={
        "noise": "uniform", "std": [1e-3, 0.01], "quantization": {"x1": 1e-4}, "seed": 3})))
    exp, _ = load_experiment(cfg)
    o = exp.run_options()
    # [kind, std, q, tau, est, x2_index, p_0 .. p_7] (sensor_vector)
    assert o.sensor == (2.0, 1e-3, 0.01, 1e-4, 0.0, 0, 0, 0, 0, *[0] * 8) and o.sensor_seed == 3
    assert o.realistic
    cfg2 = write(tmp_path, yaml.safe_dump(_doc(sensor={"std": {"x2": 0.5}})), "y.yaml")
    o2 = load_experiment(cfg2)[0].run_options()
    assert o2.sensor == (1.0, 0.0, 0.5, 0.0, 0.0, 0, 0, 0, 0, *[0] * 8) and o2.sensor_seed == 0
    cfg3 = write(tmp_path, yaml.safe_dump(_doc(sensor={
        "measured": ["x1"], "estimator": {"type": "levant", "L": 50}})), "z.yaml")
    o3 = load_experiment(cfg3)[0].run_options()
    assert o3.sensor == (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 50.0, 1.5, 1.1, *[0] * 5)
    assert o3.estimator == "levant" and o.estimator is None
    plain, _ = load_experiment(CONFIGS / "double_integrator.yaml")
    assert plain.run_options().sensor is None and not plain.run_options().realistic
    assert "sensor" not in plain.model_dump()


@pytest.mark.parametrize(("sensor", "field", "words"), [
    ({"std": [-1e-3, 0.0]}, "sensor.std:", "must satisfy 0 <= x1"),
    ({"std": {"x2": -1}}, "sensor.std.x2 = -1", "0 <= x2"),
    ({"quantization": {"x1": -0.1}}, "sensor.quantization.x1 = -0.1", "0 <= x1"),
    ({"std": {"x3": 1}}, "sensor.std.x3", "unknown field"),
    ({"quantization": {"theta": 1}}, "sensor.quantization.theta", "unknown field"),
    ({"std": [1, 2, 3]}, "sensor.std", "one value per state, [x1, x2]"),
    ({"seed": -1}, "sensor.seed = -1", "0 <= seed"),
    ({"noise": "pink"}, "sensor.noise", "gaussian"),
    ({"measured": ["x1"]}, "sensor",
     "the controller needs x2: add sensor.estimator: levant or measure x2"),
    ({"measured": ["x2"]}, "sensor", "the controller needs x1"),
    ({"measured": ["x1", "x3"]}, "sensor.measured[1] = 'x3'", "'x1' or 'x2'"),
    ({"measured": ["x1"], "estimator": {"type": "levant", "L": 0}}, "sensor.estimator.L = 0",
     "0 < L"),
    ({"measured": ["x1"], "estimator": {"type": "levant", "L": 1, "lambda0": 0.5}},
     "sensor.estimator.lambda0 = 0.5", "1 < lambda0"),
    ({"estimator": {"type": "levant", "L": 1}}, "sensor", "drop x2 from measured"),
])
def test_bad_input_is_one_line_naming_the_field(tmp_path, sensor, field, words):
    path = write(tmp_path, yaml.safe_dump(_doc(sensor=sensor), sort_keys=False))
    line = one_config_error(path)
    assert f" {field}" in line and words in line, line


def _estimated(engine, L, std=0.0, x0=X0[:2], t_final=3.0):
    o = SimulationOptions(dt=1e-3, t_final=t_final, engine=engine, sensor=tuple(
        sensor_vector("gaussian", (std, 0.0), (0.0, 0.0), (L, 1.5, 1.1))), sensor_seed=1)
    return simulate(DI, PROPOSED, ZERO_REF, ZERO_D, x0, o)


def test_the_estimated_x2_is_levants_differentiator_on_the_measured_x1():
    from ffntsm_cli.model.differentiator import levant_update

    tr = _estimated("numpy", 20.0, std=1e-4)
    y1, x2hat = tr.x1_measured, tr.x2_measured
    p = np.array([20.0, 1.5, 1.1])
    d0, d1 = y1[0] + 0.0, 0.0 * y1[0]  # levant_start(y1, 0), then one step per sample
    assert np.array_equal(x2hat[0], d1)
    for m in range(1, y1.shape[0]):
        d0, d1 = levant_update(d0, d1, y1[m], 1e-3, p)
        assert np.array_equal(x2hat[m], d1), m
    assert not np.array_equal(x2hat, tr.x2)


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
def test_the_estimate_converges_to_the_sampled_accuracy(engine):
    # |x1''| = |u| <= 18.2 here (the ideal run): L = 20 and 100 bound it. After convergence
    # the sampled differentiator is accurate to mu2 L tau (Levant 1998, 2003); z1 moves by
    # lambda0 L tau per sample, and the error measured is 1.6-1.8 L tau: assert within
    # [0.5, 3] L tau, and that the controller still brings x1 to the origin
    for L in (20.0, 100.0):
        tr = _estimated(engine, L)
        err = np.max(np.abs(tr.x2_measured - tr.x2)[500:])
        assert 0.5 * L * 1e-3 < err < 3.0 * L * 1e-3, (L, err)
        assert np.max(np.abs(tr.x1[-1])) < 2e-3


def _band_limited_noise(monkeypatch, engine, bandwidth):
    import yaml

    from ffntsm_cli.app.runner import run_experiment

    from .conftest import ROOT

    if engine == "numpy":
        monkeypatch.setenv("FFNTSM_ENGINE", "numpy")
    doc = yaml.safe_load((ROOT / "configs" / "sip_compare.yaml").read_text())
    doc["controllers"] = doc["controllers"][:1]
    doc["output"] = {"figures": {}}
    doc["simulation"]["t_final"] = 20.0
    doc["metrics"]["window"] = [0, 20]
    doc["sensor"] = {"std": [0.01, 0.0], "seed": 4, "bandwidth": [bandwidth, 0.0]}
    doc["control"] = {"period": 0.002}
    tr = run_experiment(doc, write=False).trajectories["proposed"]
    # at each control sample (every 2nd step) the held measurement minus the truth is std * n
    return (np.asarray(tr.column("x1_measured")) - np.asarray(tr.column("x1")))[::2][1:]


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_band_limited_noise_keeps_its_variance_and_has_the_filters_correlation(monkeypatch,
                                                                              engine):
    """sensor.bandwidth: 5 Hz at a 2 ms period is the pole a = exp(-2 pi 5 0.002) = 0.9391 of
    a variance-keeping first-order filter (an Ornstein-Uhlenbeck process sampled exactly): the
    lag-1 autocorrelation of the noise is a, its std the std asked for. 10^4 samples: the
    autocorrelation's standard error is (1 - a^2)/sqrt(N) = 0.0012 (tolerance 0.01), the std's
    about 4 % for N (1 - a)/(1 + a) = 314 independent samples (tolerance 20 %)."""
    n = _band_limited_noise(monkeypatch, engine, 5.0)
    a = math.exp(-2 * math.pi * 5.0 * 0.002)
    assert abs(np.corrcoef(n[:-1], n[1:])[0, 1] - a) < 0.01
    assert abs(n.std() / 0.01 - 1) < 0.2
    white = _band_limited_noise(monkeypatch, engine, 0.0)
    assert abs(np.corrcoef(white[:-1], white[1:])[0, 1]) < 0.05  # 5 standard errors
    assert abs(white.std() / 0.01 - 1) < 0.05


def test_a_bandwidth_at_or_above_the_control_nyquist_frequency_is_refused():
    import yaml

    from ffntsm_cli.config import load_experiment

    from .conftest import ROOT

    doc = yaml.safe_load((ROOT / "configs" / "sip_compare.yaml").read_text())
    doc["sensor"] = {"std": [0.01, 0.0], "bandwidth": [250.0, 0.0]}
    doc["control"] = {"period": 0.002}
    with pytest.raises(ConfigError) as err:
        load_experiment(doc)
    line = "\n".join(err.value.lines)
    assert "sensor.bandwidth.x1" in line and "Nyquist frequency" in line and "250 Hz" in line


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
def test_the_plant_integrates_the_truth_whatever_the_sensor_reads(engine):
    """The pendulum's f, b depend on the state: the recorded true states are those of RK4 on
    the true plant with the recorded applied input held over each step (written out here),
    however noisy the measurements the law saw (large noise, so that f at the measured state
    would differ by far more than rounding)."""
    from tests.test_kernels import PEND

    o = SimulationOptions(dt=1e-3, t_final=0.5, engine=engine,
                          sensor=tuple(sensor_vector("gaussian", (0.05, 0.5), (0.0, 0.0))),
                          sensor_seed=3)
    tr = simulate(PEND, PROPOSED, ZERO_REF, ZERO_D, np.array([[0.4, -0.3]]), o)
    x1, x2, ua = tr.x1[:, 0], tr.x2[:, 0], tr.u_applied[:, 0]
    assert np.max(np.abs(tr.x2_measured[:, 0] - x2)) > 0.5  # the law saw far from the truth

    def rate(a, b, u):
        f, g = PEND.fb(a, b)
        return b, f + g * u

    worst = 0.0
    for k in range(len(x1) - 1):
        a, b, u = x1[k], x2[k], ua[k]
        k1 = rate(a, b, u)
        k2 = rate(a + 0.5e-3 * k1[0], b + 0.5e-3 * k1[1], u)
        k3 = rate(a + 0.5e-3 * k2[0], b + 0.5e-3 * k2[1], u)
        k4 = rate(a + 1e-3 * k3[0], b + 1e-3 * k3[1], u)
        n1 = a + 1e-3 / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        n2 = b + 1e-3 / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        worst = max(worst, abs(n1 - x1[k + 1]), abs(n2 - x2[k + 1]))
    assert worst < 1e-12
