"""Estimator plugins (issue 12, "let plugins add other estimators"; docs/robustness.md).

Checked against independent truth, not the code's own numbers:

* the linear high-gain observer (Khalil 2002, sec. 14.5) on a ramp ``y = a t``: zero steady
  error in ``x2`` (its error dynamics are unforced when ``x1'' = 0``), alone and in the loop
  on both engines;
* on a sine: the amplitude and phase of ``z1/y`` at the frequency are those of the
  closed-form transfer function ``G(s) = (a2/eps^2) s / (s^2 + (a1/eps) s + a2/eps^2)``
  within the sampling error ``O(h/eps + omega h)`` (stated below), and those of the sampled
  observer's own closed form ``zeta C (zeta I - A)^-1 B`` to 1e-9;
* the explicit step's stability condition against the eigenvalues of its matrix;
* a third-party estimator (examples/custom_estimator, three states) installed the way
  ``pip install`` installs one, found through its entry point, runs on both engines with
  results equal to 1e-12 relative, and from a file;
* the kernel's name hashes the estimator's module; bad input is one line each.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from ffntsm_cli.config import load_experiment
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.realistic import sensor_vector
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model import registry
from ffntsm_cli.model.estimators.base import Estimator
from ffntsm_cli.model.estimators.high_gain import (
    HighGain,
    euler_stable,
    high_gain_start,
    high_gain_update,
)
from ffntsm_cli.model.estimators.levant import Levant
from tests.conftest import CONFIGS, ROOT, one_config_error, write
from tests.test_examples import _install
from tests.test_kernels import DI, ZERO_D, ZERO_REF, controller

OPEN = controller("open_loop")
PROPOSED = controller("proposed")
EXAMPLE = ROOT / "examples" / "custom_estimator"


def _observe(y, h, p):
    """The sampled observer on the samples ``y`` (start, then one update per sample)."""
    z = high_gain_start(y[0], p)
    out = [z]
    for m in range(1, len(y)):
        z = high_gain_update(z, y[m], h, p)
        out.append(z)
    return np.array(out)


def test_the_high_gain_observer_has_no_steady_error_on_a_ramp():
    a, h, p = 2.5, 1e-3, np.array([0.01, 2.0, 1.0])  # h/eps = 0.1: poles 1 - 0.1 = 0.9
    t = np.arange(3001) * h
    z = _observe(a * t, h, p)
    # the error decays like 0.9^m (m samples): after 3000 of them only rounding is left
    assert abs(z[-1, 1] - a) < 1e-12 * a
    assert abs(z[20, 1] - a) > 1e-2 * a  # and it did start away from it (z1 = 0 at t = 0)


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
def test_the_loop_s_estimate_of_a_ramp_is_its_slope(engine):
    # the double integrator without input: x1 = x1(0) + x2(0) t exactly (RK4 is exact on it)
    x0 = np.array([[0.5, 2.0], [-1.0, -0.75]])
    sen = sensor_vector("gaussian", (0.0, 0.0), (0.0, 0.0),
                        estimator=(HighGain.x2_index, [0.02, 2.0, 1.0]))
    o = SimulationOptions(dt=1e-3, t_final=2.0, engine=engine, sensor=tuple(sen),
                          estimator="high_gain")
    tr = simulate(DI, OPEN, ZERO_REF, ZERO_D, x0, o)
    assert tr.info["engine"] == engine
    # records are (samples, trajectories)
    assert np.max(np.abs(tr.x2_measured[-1] - x0[:, 1])) < 1e-10 * np.max(np.abs(x0[:, 1]))
    assert np.max(np.abs(tr.x2_measured[0])) == 0.0  # started at z1 = 0
    assert np.min(np.abs(tr.x2_measured[10] - x0[:, 1])) > 0.1  # and moved to the slope


def test_the_high_gain_observer_on_a_sine_follows_its_transfer_function():
    eps, a1, a2, h, w = 0.05, 2.0, 1.0, 1e-4, 5.0  # h/eps = 2e-3, omega h = 5e-4
    p = np.array([eps, a1, a2])
    t = np.arange(int(round(4.0 / h)) + 1) * h
    z1 = _observe(np.sin(w * t), h, p)[:, 1]
    keep = t > 2.0  # the transient decays like exp(-t/eps): e^-40 by then
    basis = np.column_stack([np.sin(w * t[keep]), np.cos(w * t[keep])])
    (cs, cc), *_ = np.linalg.lstsq(basis, z1[keep], rcond=None)
    gain = complex(cs, cc)  # z1 = Im(gain e^{j w t}) for y = Im(e^{j w t})
    s = 1j * w
    g = (a2 / eps**2) * s / (s * s + (a1 / eps) * s + a2 / eps**2)
    # the sampled observer differs from G by O(h/eps) in gain and O(omega h) in phase (it
    # sees y_m at sample m): 1e-2 relative and 1e-2 rad cover both with margin
    assert abs(abs(gain) / abs(g) - 1.0) < 1e-2
    assert abs(np.angle(gain / g)) < 1e-2
    # and exactly (to rounding) the closed form of the sampled system z_m = A z_m-1 + B y_m
    A = np.eye(2) + h * np.array([[-a1 / eps, 1.0], [-a2 / eps**2, 0.0]])
    B = h * np.array([a1 / eps, a2 / eps**2])
    zeta = np.exp(1j * w * h)
    gd = (zeta * np.linalg.solve(zeta * np.eye(2) - A, B))[1]
    assert abs(gain - gd) < 1e-9 * abs(gd)


def test_the_explicit_step_is_stable_exactly_where_its_eigenvalues_are_inside_the_circle():
    for a1, a2 in ((2.0, 1.0), (1.0, 3.0), (5.0, 0.5)):
        for r in np.linspace(0.01, 6.0, 600):
            lam = np.linalg.eigvals(np.eye(2) + r * np.array([[-a1, 1.0], [-a2, 0.0]]))
            inside = bool(np.max(np.abs(lam)) < 1.0)
            if abs(np.max(np.abs(lam)) - 1.0) > 1e-9:  # off the boundary itself
                assert euler_stable(r, a1, a2) == inside, (a1, a2, r)
    assert euler_stable(1.99, 2.0, 1.0) and not euler_stable(2.01, 2.0, 1.0)


def test_both_builtins_are_registered_as_entry_points():
    found = registry.plugins(registry.ESTIMATORS)
    assert found["levant"] is Levant and found["high_gain"] is HighGain
    for cls in found.values():
        assert cls.declaration_problems() == []


def test_kernel_and_numpy_agree_on_the_high_gain_observer():
    x0 = np.array([[2.0, -1.0], [1.0, 0.5]])
    sen = sensor_vector("gaussian", (1e-4, 0.0), (0.0, 0.0),
                        estimator=(HighGain.x2_index, [0.02, 2.0, 1.0]))
    runs = [simulate(DI, OPEN, ZERO_REF, ZERO_D, x0, SimulationOptions(
        dt=1e-3, t_final=1.0, engine=e, sensor=tuple(sen), sensor_seed=3,
        estimator="high_gain")) for e in ("numpy", "kernel")]
    assert [r.info["engine"] for r in runs] == ["numpy", "kernel"]
    a, b = runs
    for name in ("x1", "x2", "x1_measured", "x2_measured"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.max(np.abs(x - y)) <= 1e-12 * np.max(np.abs(x)), name


def test_the_kernel_name_hashes_the_estimator_module():
    from ffntsm_cli.engine import kernels

    ck, pk = PROPOSED.kernel(), DI.kernel()
    args = (ck.law, pk.terms, pk.valid, False, "0", (ck.params.size, 1, 0))
    lev = kernels.module_source(*args, realistic=True, estimator=Levant.functions())
    hg = kernels.module_source(*args, realistic=True, estimator=HighGain.functions())
    assert lev[0] != hg[0] and "high_gain_update as _est_update" in hg[1]
    assert kernels.module_source(*args, realistic=True)[0] == lev[0]  # Levant by default
    mods = kernels.source_modules(ck.law, pk.terms, pk.valid, *HighGain.functions())
    assert "ffntsm_cli.model.estimators.high_gain" in mods


def test_a_declaration_out_of_bounds_is_refused():
    class Wide(Estimator):
        n_states = 5
        x2_index = 5

    assert len(Wide.declaration_problems()) == 4  # states, index, start, update
    with pytest.raises(ValueError, match="at most 8 parameters"):
        sensor_vector(estimator=(1, [1.0] * 9))
    with pytest.raises(ValueError, match="estimator: names the estimator"):
        SimulationOptions(dt=1e-3, t_final=1.0, estimator="high_gain")


def _doc(sensor, **changes):
    data = yaml.safe_load((CONFIGS / "double_integrator.yaml").read_text())
    data.update(sensor=sensor, **changes)
    return data


def test_a_high_gain_file_runs_with_its_options(tmp_path):
    path = write(tmp_path, yaml.safe_dump(_doc({"measured": ["x1"], "estimator": {
        "type": "high_gain", "eps": 0.05}})))
    exp, _ = load_experiment(path)
    o = exp.run_options()
    assert o.estimator == "high_gain" and o.sensor[7:12] == (1.0, 1.0, 0.05, 2.0, 1.0)
    assert exp.model_dump()["sensor"]["estimator"] == {"eps": 0.05, "a1": 2.0, "a2": 1.0,
                                                       "type": "high_gain"}


@pytest.mark.parametrize(("estimator", "extra", "field", "words"), [
    ({"type": "kalman"}, {}, "sensor.estimator.type = 'kalman'",
     "unknown type 'kalman' (known: high_gain, levant)"),
    ({"L": 3}, {}, "sensor.estimator.type", "required field is missing (one of high_gain"),
    ({"type": "high_gain", "eps": 0}, {}, "sensor.estimator.eps = 0", "0 < eps"),
    ({"type": "high_gain", "eps": 0.1, "a2": -1}, {}, "sensor.estimator.a2 = -1", "0 < a2"),
    ({"type": "high_gain"}, {}, "sensor.estimator.eps", "required field is missing"),
    ({"type": "high_gain", "eps": 0.1, "L": 3}, {}, "sensor.estimator.L", "unknown field"),
    ({"type": "high_gain", "eps": 4e-4}, {}, "sensor.estimator.eps",
     "h/eps = 2.5 breaks h/eps < a1/a2"),
    ({"type": "high_gain", "eps": 4e-3}, {"control": {"period": 0.01}}, "sensor.estimator.eps",
     "control period h = 0.01 s"),
    ("levant", {}, "sensor.estimator = 'levant'", "give {type: NAME, ...}"),
])
def test_bad_estimators_are_one_line(tmp_path, estimator, extra, field, words):
    path = write(tmp_path, yaml.safe_dump(_doc({"measured": ["x1"], "estimator": estimator},
                                               **extra), sort_keys=False))
    line = one_config_error(path)
    assert f" {field}" in line and words in line, line


@pytest.fixture
def plugin_env(tmp_path):
    """An environment where examples/custom_estimator is installed (its entry point too)."""
    import os

    _install(tmp_path / "site", EXAMPLE)
    path = os.pathsep.join([str(tmp_path / "site"), str(EXAMPLE), str(ROOT)])
    return {**os.environ, "PYTHONPATH": path}


def _python(env, *args):
    return subprocess.run([sys.executable, *map(str, args)], env=env, capture_output=True,
                          text=True, cwd=ROOT)


def test_a_third_party_estimator_runs_on_both_engines_alike(plugin_env):
    res = _python(plugin_env, EXAMPLE / "compare_engines.py")
    assert res.returncode == 0, res.stderr
    got = json.loads(res.stdout)
    assert got["engines"] == ["numpy", "kernel"]
    for name in ("x2_estimate", "x1", "u"):
        assert got[name] <= 1e-12, (name, got)
    assert got["estimate_error_end"] < 1e-2  # a noisy x1 (std 1e-5): the estimate holds


def test_a_third_party_estimator_is_listed_and_its_file_runs(plugin_env, tmp_path):
    import csv

    listed = _python(plugin_env, "-m", "ffntsm_cli", "list")
    assert listed.returncode == 0 and "eso" in listed.stdout, listed.stderr
    # the file runs on the numpy loop: its kernel (the proposed law with the plugin's
    # estimator) would be compiled for this test alone (issue 15); the plugin's estimator on
    # the compiled path, equal to the numpy one, is test_a_third_party_estimator_runs_on_
    # both_engines_alike's (examples/custom_estimator/compare_engines.py)
    res = _python({**plugin_env, "FFNTSM_ENGINE": "numpy"}, "-m", "ffntsm_cli", "run",
                  EXAMPLE / "observe.yaml", "--out", tmp_path / "r")
    assert res.returncode == 0, res.stderr
    row = next(csv.DictReader(open(tmp_path / "r" / "metrics.csv")))
    assert row["status"] == "ok" and float(row["convergence_time"]) < 6.0
    bad = _python(plugin_env, "-m", "ffntsm_cli", "validate", EXAMPLE / "observe.yaml", "--set",
                  "sensor.estimator.omega=2500")
    assert bad.returncode != 0 and "h omega < 2" in bad.stdout + bad.stderr
    assert "Traceback" not in bad.stdout + bad.stderr
