"""``parameters:`` in a config and in a Monte Carlo study (issue 12): named constants of the
expressions, drawn per sample without a kernel per sample; the sensor noise seed drawn per
sample; and the sensor fields that have no state to act on, refused."""

import math

import pytest
import yaml
from typer.testing import CliRunner

from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.cli.main import app
from ffntsm_cli.config import load_experiment
from ffntsm_cli.engine import kernels
from ffntsm_cli.report.tables import read_csv

from .conftest import write

runner = CliRunner()

#: sip_compare's pendulum and proposed law, the disturbance's amplitude named D, 1.5 s.
BASE = """\
name: dstudy
plant: {type: inverted_pendulum, g: 9.8, mc: 1.0, m: 0.1, l: 0.5}
parameters: {D: 1}
reference: "sin(0.5*pi*t)"
disturbance: "D*sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - {type: proposed, label: proposed, alpha1: 1, beta1: 1, alpha2: 1, beta2: 1, m1: 9/5,
     m2: 5/9, n1: 9/5, n2: 5/9, k: 2, h: 0.1, lambda: 100, switching: smooth,
     derivative_term: printed}
simulation: {integrator: rk4, dt: 0.002, t_final: 1.5}
metrics: {threshold: 0.01, mode: first_entry}
"""
STUDY = """\
uncertainty:
  samples: 6
  seed: 3
  vary:
    parameters.D: uniform(0.5, 1.5)
"""
NUMBERS = ("convergence_time", "tv", "effort_l2_samples", "max_abs_u", "steady_rms_e1", "iae",
           "ise", "itae")


def _close(a, b, rel: float) -> bool:
    x, y = float(a), float(b)
    return (math.isnan(x) and math.isnan(y)) or abs(x - y) <= rel * max(abs(x), abs(y), 1e-300)


def _literal(doc_text: str, name: str, value) -> str:
    """The config with ``name`` written as the literal ``value`` and no ``parameters:``."""
    doc = yaml.safe_load(doc_text)
    doc.pop("parameters")
    doc.pop("uncertainty", None)
    for key in ("reference", "disturbance"):
        doc[key] = doc[key].replace(name, f"({value!r})")
    return yaml.safe_dump(doc)


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_a_study_of_a_constant_equals_literal_runs(tmp_path, monkeypatch, engine):
    """Sample by sample, the study's row is the run with D written as a literal (1e-9
    relative: the batch accumulates its metrics, the single run computes them from its
    record), on the compiled kernel (one kernel load for the whole study) and on the numpy
    loop (FFNTSM_ENGINE=numpy)."""
    if engine == "numpy":
        monkeypatch.setenv("FFNTSM_ENGINE", "numpy")
    loads = []
    real = kernels.load

    def counting(*args, **kw):
        module, note = real(*args, **kw)
        loads.append((args[4], None if module is None else module.__name__))
        return module, note

    monkeypatch.setattr(kernels, "load", counting)
    cfg = write(tmp_path, BASE + STUDY)
    res = run_experiment(cfg, out=tmp_path / "run", executor="local", chunk_size=3)
    rows = read_csv(tmp_path / "run" / "robustness.csv")
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
    if engine == "kernel":
        # two batches of three values each (the nominal run is below the kernel's threshold),
        # each run once more with a coarse record for the envelope figure: four loads of one
        # module, since the printed disturbance keeps D a name and the module's name (its
        # source's hash) does not depend on the values
        assert len(loads) == 4 and len(set(loads)) == 1, loads
        assert loads[0][0] == "D*sin(10*x1) + cos(x2)" and loads[0][1] is not None
    else:
        assert all(name is None for _, name in loads)
    values = [float(r["parameters.D"]) for r in rows]
    assert len(set(values)) == 6 and all(0.5 <= v <= 1.5 for v in values)
    tvs = []
    for k in (0, 3, 5):
        lit = write(tmp_path, _literal(BASE, "D", values[k]), f"lit{k}.yaml")
        (want,) = run_experiment(lit, write=False).rows
        for c in NUMBERS:
            assert _close(rows[k][c], want[c], 1e-9), (k, c, rows[k][c], want[c])
        tvs.append(float(rows[k]["tv"]))
    assert max(tvs) - min(tvs) > 1e-3 * max(tvs)  # D matters
    assert res.robustness.info["vary"] == {"parameters.D": "uniform(0.5, 1.5)"}


def test_parameters_are_recorded_in_the_resolved_config(tmp_path):
    cfg = write(tmp_path, BASE.replace("{D: 1}", "{D: 1, A: 3/5}"))
    run_experiment(cfg, out=tmp_path / "run")
    resolved = yaml.safe_load((tmp_path / "run" / "config.resolved.yaml").read_text())
    assert resolved["parameters"] == {"D": 1.0, "A": 0.6}
    assert resolved["disturbance"] == "D*sin(10*x1) + cos(x2)"


def test_a_config_without_parameters_resolves_without_them(tmp_path):
    exp, _ = load_experiment(write(tmp_path, _literal(BASE, "D", 1.0)))
    assert exp.parameters is None and "parameters" not in exp.model_dump(mode="json")


#: A study of the sensor noise's seed: integer draws, each sample its own noise.
SEEDED = BASE + """\
sensor: {std: [0.001, 0.01], seed: 0}
uncertainty:
  samples: 5
  seed: 11
  vary:
    sensor.seed: uniform(0, 1000000)
"""


def test_a_study_of_the_sensor_seed_gives_each_sample_its_drawn_seed(tmp_path):
    """The drawn seeds are whole numbers, and sample k's row is the single run with
    ``sensor.seed`` = its drawn seed and trajectory index k (its noise is the draw
    ``(seed_k, k, sample, channel)``, docs/robustness.md); with chunks of 2, so that the index
    is the sample's in the study, not in its chunk."""
    from ffntsm_cli.app.batches import batch_rows, signals_of
    from ffntsm_cli.app.cases import nominal_model
    from ffntsm_cli.model import registry

    cfg = write(tmp_path, SEEDED)
    run_experiment(cfg, out=tmp_path / "run", executor="local", chunk_size=2)
    rows = read_csv(tmp_path / "run" / "robustness.csv")
    seeds = [r["sensor.seed"] for r in rows]
    assert all(s == str(int(s)) for s in seeds) and len(set(seeds)) == 5
    for k in (0, 3, 4):
        one = SEEDED.split("uncertainty:")[0].replace("seed: 0}", f"seed: {seeds[k]}}}")
        exp, _ = load_experiment(write(tmp_path, one, f"one{k}.yaml"))
        ref, dist = signals_of(exp)
        (want,) = batch_rows(exp, registry.create(registry.PLANTS, exp.plant), ref, dist,
                             registry.create(registry.CONTROLLERS, exp.controllers[0]),
                             [[1.0, 0.5]], nominal_model(exp), trajectories=[k])
        for c in NUMBERS:
            assert _close(rows[k][c], want[c], 1e-9), (k, c, rows[k][c], want[c])
        # and another index gives other noise: the key holds the index
        (other,) = batch_rows(exp, registry.create(registry.PLANTS, exp.plant), ref, dist,
                              registry.create(registry.CONTROLLERS, exp.controllers[0]),
                              [[1.0, 0.5]], nominal_model(exp), trajectories=[k + 1])
        assert not _close(rows[k]["tv"], other["tv"], 1e-6)
    tv = [float(r["tv"]) for r in rows]
    assert max(tv) - min(tv) > 1e-4 * max(tv)  # the seeds give different noise


@pytest.mark.parametrize(("parameters", "path", "message"), [
    ("{x1: 1}", "parameters.x1", "is a variable, constant or function of the expressions"),
    ("{sin: 1}", "parameters.sin", "is a variable, constant or function of the expressions"),
    ("{pi: 3}", "parameters.pi", "is a variable, constant or function of the expressions"),
    ("{m: 1}", "parameters.m", "is a name of the plant"),
    ("{_D: 1}", "parameters._D", "a name is an identifier"),
    ("{lambda: 1}", "parameters.lambda", "not a Python keyword"),
    ("{D: .inf}", "parameters.D", "must be a finite number"),
    ("{D: abc}", "parameters.D", "must be a number"),
])
def test_bad_parameters_are_one_line_naming_the_field(tmp_path, parameters, path, message):
    text = BASE.replace("parameters: {D: 1}", f"parameters: {parameters}").replace(
        "D*sin", "1*sin")
    res = runner.invoke(app, ["validate", str(write(tmp_path, text))])
    assert res.exit_code == 1 and "Traceback" not in res.output
    lines = [ln for ln in res.output.splitlines() if path in ln]
    assert len(lines) == 1 and message in lines[0], res.output
    assert ":3:" in lines[0], lines[0]  # the line of parameters:


def test_an_unknown_name_lists_the_allowed_ones_with_the_parameters(tmp_path):
    text = BASE.replace('"D*sin(10*x1) + cos(x2)"', '"B*sin(10*x1)"')
    res = runner.invoke(app, ["validate", str(write(tmp_path, text))])
    assert res.exit_code == 1 and "Traceback" not in res.output
    (line,) = [ln for ln in res.output.splitlines() if "disturbance" in ln]
    assert "name 'B' is not allowed" in line and "D, e, pi, t, x1, x2" in line, line


@pytest.mark.parametrize(("sensor", "plant", "path"), [
    ("{std: [0.001, 0.01], measured: [x1], estimator: {type: levant, L: 20}}", None,
     "sensor.std.x2"),
    ("{quantization: [0, 0.01], measured: [x1], estimator: {type: levant, L: 20}}", None,
     "sensor.quantization.x2"),
    ("{std: [0.001, 0.01]}", "{type: sliding_dynamics}", "sensor.std.x2"),
])
def test_sensor_fields_for_an_unmeasured_x2_are_refused(tmp_path, sensor, plant, path):
    text = BASE + f"sensor: {sensor}\n"
    if plant is not None:
        text = text.replace("plant: {type: inverted_pendulum, g: 9.8, mc: 1.0, m: 0.1, l: 0.5}",
                            f"plant: {plant}")
    res = runner.invoke(app, ["validate", str(write(tmp_path, text))])
    assert res.exit_code == 1 and "Traceback" not in res.output
    lines = [ln for ln in res.output.splitlines() if path in ln]
    assert len(lines) == 1, res.output
    # without the x2 value the same sensor is accepted
    fixed = text.replace(", 0.01]", ", 0]")
    ok = runner.invoke(app, ["validate", str(write(tmp_path, fixed, "ok.yaml"))])
    assert ok.exit_code == 0, ok.output


def test_the_documented_example_runs(tmp_path):
    """docs/robustness.md's example of a study of a constant and the sensor seed is a complete
    experiment: it runs, each sample with its own D and seed."""
    import re

    from .conftest import ROOT

    doc = (ROOT / "docs" / "robustness.md").read_text()
    section = doc[doc.index("## Named constants and their studies"):]
    block = re.search(r"^```yaml\n(.*?)^```", section, re.S | re.M).group(1)
    run_experiment(write(tmp_path, block), out=tmp_path / "run", executor="local")
    rows = read_csv(tmp_path / "run" / "robustness.csv")
    assert len(rows) == 8 and all(r["status"] == "ok" for r in rows)
    assert len({r["parameters.D"] for r in rows}) == len({r["sensor.seed"] for r in rows}) == 8


def test_a_sweep_over_a_constant_runs_each_value(tmp_path):
    """``ffntsm sweep --over parameters.D=[...]``: each point is the run with ``--set
    parameters.D`` (points that differ only in a constant are separate runs, not one)."""
    cfg = write(tmp_path, BASE)
    res = runner.invoke(app, ["sweep", str(cfg), "--over", "parameters.D=[0.5, 2]", "--out",
                              str(tmp_path / "sw"), "--executor", "local"])
    assert res.exit_code == 0, res.output
    rows = read_csv(tmp_path / "sw" / "sweep.csv")
    assert [r["parameters.D"] for r in rows] == ["0.5", "2"]
    for r in rows:
        (want,) = run_experiment(cfg, overrides=[f"parameters.D={r['parameters.D']}"],
                                 write=False).rows
        for c in NUMBERS:
            assert _close(r[c], want[c], 1e-9), (c, r[c], want[c])
    assert not _close(rows[0]["tv"], rows[1]["tv"], 1e-6)
