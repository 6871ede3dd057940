"""The realistic loop's input path (issue 12, "Sampling and delay" and "Actuator").

With ``control.period`` of ``p`` steps, ``control.delay`` of ``n`` samples and an actuator,
the fixed-step loop evaluates the law every ``p`` steps, delays the command by ``n`` samples,
shapes it by the actuator and holds the result over the period
(:mod:`ffntsm_cli.engine.realistic`). What is checked here, against the definitions and not
against the code's own numbers:

* the applied input never exceeds ``limit``, nor ``rate_limit`` (``|du| / period``), and
  both bounds are reached (the test would pass trivially otherwise);
* with a delay of ``n`` samples the applied input is the command of ``n`` samples earlier,
  the same floats (zeros before the first one arrives);
* with a period of ``p`` steps the command and the applied input are constant over each
  period, and the double integrator ``x1'' = u`` integrates the applied input (``x2`` grows
  by ``dt u_applied`` per step, RK4 being exact there), not the command;
* the realistic loop with every part at its neutral value is the ideal loop, bit for bit
  (same operations), on both engines, stateless and stateful;
* kernel and numpy agree within 1e-9 of each signal's range;
* bad input: one line naming the field and its allowed range.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from ffntsm_cli.config import load_experiment
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model.signals import Disturbance
from ffntsm_cli.report.tables import write_timeseries
from tests.conftest import CONFIGS, one_config_error, write
from tests.test_kernels import DI, DIST, PEND, SIN_REF, ZERO_D, ZERO_REF, controller

INF = math.inf
#: The neutral actuator (every part off): the identity, bit for bit.
NEUTRAL = (INF, INF, 0.0, 0.0)
PROPOSED = controller("proposed")
ST = controller("super_twisting", label="st")


def _di(engine="numpy", t_final=2.0, **kw):
    o = SimulationOptions(dt=1e-3, t_final=t_final, engine=engine, **kw)
    return simulate(DI, PROPOSED, ZERO_REF, ZERO_D, [2.0, -1.0], o)


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
def test_the_applied_input_obeys_the_limit_and_the_rate_limit(engine):
    limit, rate, p = 3.0, 40.0, 4
    period = p * 1e-3
    tr = _di(engine, control_steps=p, control_delay=1, actuator=(limit, rate, 0.02, 0.05))
    ua, u = tr.u_applied[:, 0], tr.u[:, 0]
    assert np.max(np.abs(u)) > 2 * limit  # the command asks for more than the actuator gives
    assert np.max(np.abs(ua)) <= limit  # exactly: the rate limit moves between two values
    assert np.isclose(np.max(np.abs(ua)), limit)  # inside the limit, and one of them is it
    du = np.abs(np.diff(ua[::p])) / period
    assert np.max(du) <= rate * (1 + 1e-12)
    assert np.isclose(np.max(du), rate, rtol=1e-9)  # the rate limit is active
    assert set(np.flatnonzero(np.diff(ua)) + 1) <= set(range(0, ua.size, p))


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
@pytest.mark.parametrize(("p", "n"), [(1, 3), (3, 2), (5, 1)])
def test_the_applied_input_is_the_command_n_samples_earlier(engine, p, n):
    tr = _di(engine, t_final=1.0, control_steps=p, control_delay=n)
    u, ua = tr.u[::p, 0], tr.u_applied[::p, 0]  # at the sample instants
    assert np.array_equal(ua[n:], u[:-n])  # the same floats, copied
    assert np.all(ua[:n] == 0.0) and np.any(u[:n] != 0.0)


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
def test_over_a_period_the_input_is_held_and_the_plant_integrates_the_applied_one(engine):
    p = 7
    tr = _di(engine, control_steps=p, control_delay=2, actuator=(5.0, 200.0, 0.01, 0.0))
    u, ua, x2 = tr.u[:, 0], tr.u_applied[:, 0], tr.x2[:, 0]
    n = (u.size - 1) // p * p
    for sig in (u, ua):
        held = sig[:n].reshape(-1, p)
        assert np.array_equal(held, np.repeat(held[:, :1], p, axis=1))  # constant per period
        assert np.unique(held[:, 0]).size > 10  # and not constant overall
    # x1'' = u_applied, held over each step: RK4 gives x2 + dt u exactly (to rounding)
    step = np.diff(x2) - 1e-3 * ua[:-1]
    assert np.max(np.abs(step)) < 1e-12
    assert np.max(np.abs(np.diff(x2) - 1e-3 * u[:-1])) > 1e-3  # the command is not what acts


#: The super-twisting case runs on the double integrator with the chattering-columns tests'
#: disturbance: the property holds for any plant, and there both of its kernels (ideal and
#: realistic) are already compiled, where on the pendulum the ideal one was compiled for this
#: test alone (issue 15); the pendulum's realistic loop stays covered by the proposed case and
#: by test_kernel_and_numpy_agree[super_twisting] below.
NEUTRAL_CASES = {"proposed": (PROPOSED, PEND, DIST),
                 "super_twisting": (ST, DI, Disturbance("0.5*sin(2*t)"))}


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
@pytest.mark.parametrize("case", sorted(NEUTRAL_CASES))
def test_the_realistic_loop_with_neutral_parts_is_the_ideal_loop_bit_for_bit(engine, case):
    ctrl, plant, dist = NEUTRAL_CASES[case]
    o = SimulationOptions(dt=1e-3, t_final=1.0, engine=engine)
    ideal = simulate(plant, ctrl, SIN_REF, dist, [1.0, 0.5], o)
    neutral = simulate(plant, ctrl, SIN_REF, dist, [1.0, 0.5], o.replace(actuator=NEUTRAL))
    assert not o.realistic and o.replace(actuator=NEUTRAL).realistic
    assert ideal.u_applied is None
    for name in ("x1", "x2", "e1", "e2", "s", "u"):
        assert np.array_equal(getattr(ideal, name), getattr(neutral, name)), name
    assert np.array_equal(neutral.u_applied, neutral.u)
    assert ideal.state.keys() == neutral.state.keys()
    for name in ideal.state:
        assert np.array_equal(ideal.state[name], neutral.state[name]), name


@pytest.mark.parametrize("ctrl", [PROPOSED, ST], ids=["proposed", "super_twisting"])
def test_kernel_and_numpy_agree(ctrl):
    kw = dict(dt=1e-3, t_final=2.0, control_steps=5, control_delay=2,
              actuator=(60.0, 2e4, 0.004, 0.02))
    run = {e: simulate(PEND, ctrl, SIN_REF, DIST, [0.5, 0.2],
                       SimulationOptions(engine=e, **kw)) for e in ("numpy", "kernel")}
    assert run["kernel"].info["engine"] == "kernel"
    for name in ("x1", "x2", "e1", "s", "u", "u_applied"):
        a, b = getattr(run["numpy"], name), getattr(run["kernel"], name)
        scale = max(1.0, float(np.ptp(a)))
        assert np.max(np.abs(a - b)) <= 1e-9 * scale, name


def test_a_run_without_record_gives_the_metrics_of_the_record():
    from ffntsm_cli.model.metrics import compute_metrics

    kw = dict(control_steps=3, control_delay=1, actuator=(4.0, 100.0, 0.01, 0.0))
    tr = _di("numpy", **kw)
    summary = _di("numpy", record=False, threshold=1e-2, **kw)
    want = compute_metrics(tr.t, tr.e1[:, 0], tr.u[:, 0], tr.dt, threshold=1e-2,
                           mode="first_entry")
    got = summary.metrics(0, "first_entry")
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-12, abs=1e-15, nan_ok=True), key


def test_the_time_series_gets_u_applied_last_only_when_on(tmp_path):
    on, off = _di(control_steps=2), _di()
    write_timeseries(tmp_path / "on.csv", on)
    write_timeseries(tmp_path / "off.csv", off)
    head = [(tmp_path / f).read_text().splitlines()[0] for f in ("on.csv", "off.csv")]
    assert head == ["t,x1,x2,x1d,e1,e2,s,u,u_applied", "t,x1,x2,x1d,e1,e2,s,u"]


def _doc(**changes):
    data = yaml.safe_load((CONFIGS / "double_integrator.yaml").read_text())
    data.update(changes)
    return data


def test_a_config_with_control_and_actuator_runs_them(tmp_path):
    from ffntsm_cli.api import run

    cfg = write(tmp_path, yaml.safe_dump(_doc(control={"period": 0.004, "delay": 2},
                                              actuator={"limit": 3, "rate_limit": 100})))
    tr = run(cfg).trajectories["proposed"]
    assert np.max(np.abs(tr.u_applied)) <= 3.0 < np.max(np.abs(tr.u))
    exp, _ = load_experiment(cfg)
    o = exp.run_options()
    assert (o.control_steps, o.control_delay, o.actuator) == (4, 2, (3.0, 100.0, 0.0, 0.0))
    plain, _ = load_experiment(CONFIGS / "double_integrator.yaml")
    assert not plain.run_options().realistic
    assert "control" not in plain.model_dump() and "actuator" not in plain.model_dump()


@pytest.mark.parametrize(("changes", "field", "words"), [
    (dict(control={"period": 0.0025}), "control.period = 0.0025",
     "must be a whole multiple of simulation.dt = 0.001 s"),
    (dict(control={"period": 0.0005}), "control.period = 0.0005",
     "must be at least simulation.dt = 0.001 s"),
    (dict(control={"delay": -1}), "control.delay = -1", "0 <= delay <= 64"),
    (dict(control={"delay": 65}), "control.delay = 65", "0 <= delay <= 64"),
    (dict(control={"delay": 1.5}), "control.delay = 1.5", "whole number of samples"),
    (dict(control={"period": 0.1, "delay": 60}), "control.delay = 60",
     "must be less than simulation.t_final = 6 s: 0 <= delay < 60"),
    (dict(actuator={"limit": 0}), "actuator.limit = 0", "must satisfy 0 < limit"),
    (dict(actuator={"rate_limit": -1}), "actuator.rate_limit = -1",
     "must satisfy 0 < rate_limit"),
    (dict(actuator={"lag": 0}), "actuator.lag = 0", "must satisfy 0 < lag"),
    (dict(actuator={"dead_zone": -0.1}), "actuator.dead_zone = -0.1",
     "must satisfy 0 <= dead_zone"),
    (dict(actuator={"gain": 1}), "actuator.gain", "unknown field"),
    (dict(actuator={"limit": 1},
          simulation={"integrator": "adaptive", "dt": 0.01, "t_final": 1}), "actuator",
     "runs on simulation.integrator rk4 or euler, not adaptive"),
    (dict(control={"period": 0.02},
          simulation={"integrator": "adaptive", "dt": 0.01, "t_final": 1}), "control",
     "runs on simulation.integrator rk4 or euler, not adaptive"),
    (dict(control={"delay": 1}, simulation={"control_update": "continuous", "dt": 0.001,
                                            "t_final": 1}), "control",
     "needs simulation.control_update: sampled"),
])
def test_bad_input_is_one_line_naming_the_field(tmp_path, changes, field, words):
    path = write(tmp_path, yaml.safe_dump(_doc(**changes), sort_keys=False))
    line = one_config_error(path)
    assert f" {field}" in line and words in line, line


def test_the_cli_reports_bad_input_without_a_traceback(tmp_path):
    from typer.testing import CliRunner

    from ffntsm_cli.cli.main import app

    path = write(tmp_path, yaml.safe_dump(_doc(control={"period": 0.0015})))
    res = CliRunner().invoke(app, ["validate", str(path)])
    assert res.exit_code == 1 and "Traceback" not in res.output
    lines = [x for x in res.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "control.period" in lines[0], lines


def test_the_engine_refuses_the_realistic_loop_where_it_has_none():
    for kw in (dict(method="adaptive"), dict(control_update="continuous")):
        with pytest.raises(ValueError, match="fixed-step integrators"):
            SimulationOptions(dt=1e-3, t_final=1.0, control_steps=2, **kw)
    with pytest.raises(ValueError, match="control_delay"):
        SimulationOptions(dt=1e-3, t_final=1.0, control_delay=65)
