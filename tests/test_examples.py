"""Every example under examples/ runs, and what it shows holds.

The plugin example is made importable the way ``pip install`` would make it: a ``.dist-info``
directory with the entry points declared in its own pyproject.toml, on ``PYTHONPATH``.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from .conftest import ROOT

EXAMPLES = ROOT / "examples"
PLUGIN = EXAMPLES / "custom_controller"


PLANT = EXAMPLES / "custom_plant"


def _install(site, package):
    """What ``pip install`` leaves for ``package``: a dist-info with its entry points."""
    project = tomllib.loads((package / "pyproject.toml").read_text())["project"]
    dist = site / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\n"
                                   f"Version: {project['version']}\n")
    lines = []
    for group, eps in project["entry-points"].items():
        lines.append(f"[{group}]")
        lines += [f"{name} = {value}" for name, value in eps.items()]
    (dist / "entry_points.txt").write_text("\n".join(lines) + "\n")


@pytest.fixture
def plugin_env(tmp_path):
    """Environment in which both example plugins are installed (entry points included)."""
    for package in (PLUGIN, PLANT):
        _install(tmp_path / "site", package)
    path = os.pathsep.join([str(tmp_path / "site"), str(PLUGIN), str(PLANT), str(ROOT)])
    return {**os.environ, "PYTHONPATH": path}


def _ffntsm(env, *args):
    return subprocess.run([sys.executable, "-m", "ffntsm_cli", *map(str, args)], env=env,
                          capture_output=True, text=True, cwd=ROOT)


def test_plugin_is_listed_and_its_compare_config_runs(plugin_env, tmp_path):
    listed = _ffntsm(plugin_env, "list")
    assert listed.returncode == 0 and "linear_smc" in listed.stdout
    res = _ffntsm(plugin_env, "run", PLUGIN / "compare.yaml", "--out", tmp_path / "r")
    assert res.returncode == 0, res.stderr
    rows = {r["label"]: r for r in csv.DictReader(open(tmp_path / "r" / "metrics.csv"))}
    assert [rows[k]["status"] for k in ("proposed", "linear_smc")] == ["ok", "ok"]
    assert float(rows["linear_smc"]["convergence_time"]) < 5.0
    assert rows["linear_smc"]["t_max"] == "nan"  # an asymptotic law: no settling-time bound
    assert math.isfinite(float(rows["proposed"]["t_max"]))
    assert (tmp_path / "r" / "figures" / "control.png").stat().st_size > 0


def test_plugin_law_gives_the_exponential_decay_of_its_surface(plugin_env, tmp_path):
    """Started on s = 0 without disturbance, e1(t) = e1(0) exp(-c t) (the surface's ODE)."""
    c, e10 = 1.5, 0.8
    cfg = tmp_path / "decay.yaml"
    cfg.write_text(f"""\
name: decay
plant: {{type: double_integrator}}
reference: "0"
disturbance: "0"
initial_state: {{x1: {e10}, x2: {-c * e10}}}
controllers:
  - {{type: linear_smc, label: smc, c: {c}, k: 2, phi: 0.05}}
simulation: {{dt: 0.001, t_final: 4, control_update: continuous}}
output: {{figures: {{}}}}
""")
    # the numpy loop: the closed form does not depend on the engine, and the plugin's
    # compiled path is test_plugin_is_listed_and_its_compare_config_runs's (a kernel of
    # this law on this plant would be compiled for this test alone, issue 15)
    res = _ffntsm({**plugin_env, "FFNTSM_ENGINE": "numpy"}, "run", cfg, "--out", tmp_path / "d")
    assert res.returncode == 0, res.stderr
    data = np.genfromtxt(tmp_path / "d" / "timeseries" / "smc.csv", delimiter=",", names=True)
    np.testing.assert_allclose(data["e1"], e10 * np.exp(-c * data["t"]), rtol=1e-9, atol=1e-14)
    assert np.max(np.abs(data["s"])) < 1e-12


def _design_for_budget(tmp_path, budget):
    res = subprocess.run([sys.executable, str(EXAMPLES / "design_for_budget.py"), budget],
                         capture_output=True, text=True, cwd=tmp_path,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert res.returncode == 0, res.stderr
    return res.stdout.strip().splitlines()[-1]


def _seconds(line: str, before: str) -> float:
    """The number of seconds that follows ``before`` in ``line``."""
    return float(line.split(before)[1].split(" s")[0])


def test_design_for_budget_meets_a_budget_the_error_stays_within(tmp_path):
    """Budget 5 s: the error enters |e1| <= 0.01 and stays in it from before the bound."""
    line = _design_for_budget(tmp_path, "5")
    bound = _seconds(line, "Theorem 2 bound ")
    first, last = _seconds(line, "first entry "), _seconds(line, "stays in the band from ")
    assert math.isclose(bound, 5.0, rel_tol=1e-6)
    assert 0.0 < first <= last <= bound
    assert line.endswith("(within the bound)")


def test_design_for_budget_says_when_the_band_is_never_held(tmp_path):
    """Budget 2 s: the error first enters the band at 0.45 s but never stays in it (max |e1|
    after 1 s is 0.024); the example printed "within the bound" from the first entry."""
    line = _design_for_budget(tmp_path, "2")
    assert "within" not in line
    assert "never stays in the band up to 10 s" in line and "NOT met" in line
    assert _seconds(line, "first entry ") <= _seconds(line, "Theorem 2 bound ")
    assert float(line.split("after 1 s is ")[1].split(")")[0]) > 0.01


def test_plant_plugin_free_response_is_the_damped_oscillator(plugin_env, tmp_path):
    """Open loop, no disturbance: x1(t) = e^(-zeta w t)(x0 cos(wd t) + (v0 + zeta w x0)/wd sin)."""
    m, k, c, x0, v0 = 2.0, 8.0, 0.5, 1.5, -0.5
    cfg = tmp_path / "free.yaml"
    cfg.write_text(f"""\
name: free
plant: {{type: mass_spring_damper, m: {m}, k: {k}, c: {c}, x_max: 5}}
initial_state: {{x1: {x0}, x2: {v0}}}
controllers: [{{type: open_loop, label: free}}]
simulation: {{dt: 0.001, t_final: 6}}
output: {{figures: {{}}}}
""")
    # the numpy loop, as in the decay test above; the plant plugin's compiled path is
    # test_plant_plugin_regulate_config_runs_and_leaving_the_stroke_is_reported's
    res = _ffntsm({**plugin_env, "FFNTSM_ENGINE": "numpy"}, "run", cfg, "--out", tmp_path / "f")
    assert res.returncode == 0, res.stderr
    data = np.genfromtxt(tmp_path / "f" / "timeseries" / "free.csv", delimiter=",", names=True)
    w = math.sqrt(k / m)
    zeta = c / (2 * math.sqrt(k * m))
    wd = w * math.sqrt(1 - zeta**2)
    t = data["t"]
    exact = np.exp(-zeta * w * t) * (x0 * np.cos(wd * t)
                                     + (v0 + zeta * w * x0) / wd * np.sin(wd * t))
    np.testing.assert_allclose(data["x1"], exact, rtol=0, atol=1e-10)


def test_plant_plugin_regulate_config_runs_and_leaving_the_stroke_is_reported(plugin_env,
                                                                              tmp_path):
    res = _ffntsm(plugin_env, "run", PLANT / "regulate.yaml", "--out", tmp_path / "r")
    assert res.returncode == 0, res.stderr
    rows = {r["label"]: r for r in csv.DictReader(open(tmp_path / "r" / "metrics.csv"))}
    assert all(r["status"] == "ok" for r in rows.values())
    assert float(rows["proposed"]["convergence_time"]) < 8.0
    outside = _ffntsm(plugin_env, "validate", PLANT / "regulate.yaml", "--set",
                      "initial_state.x1=6")
    assert outside.returncode == 1
    assert outside.stderr.splitlines()[0] == (
        "error: command line --set initial_state.x1=6: initial_state.x1 = 6: initial state "
        "must lie in the valid region |x1| < x_max (the stroke)")
    # a reference beyond the stroke drives the mass out of it: the run stops and says when
    away = _ffntsm(plugin_env, "run", PLANT / "regulate.yaml", "--out", tmp_path / "a",
                   "--set", "reference=6*sin(t)")
    assert away.returncode == 1
    errors = [line for line in away.stderr.splitlines() if line.startswith("error: ")]
    for label in ("proposed", "polyakov"):
        line = next(x for x in errors if f"controller {label!r}" in x)
        assert "state left the valid region |x1| < x_max (the stroke) at t = " in line
        t_fail = float(line.split(" at t = ")[1].split(" s")[0])
        assert 0.0 < t_fail < 8.0
        x1 = float(line.split("(x1 = ")[1].split(",")[0])
        assert abs(x1) >= 5.0  # the first state found outside the stroke
    rows = list(csv.DictReader(open(tmp_path / "a" / "metrics.csv")))
    assert [r["status"] for r in rows] == ["failed", "failed"]
