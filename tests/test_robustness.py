"""The Monte Carlo study of ``uncertainty:`` (ffntsm run): the drawn values are the sampler's,
each sample's metrics are those of a separate ``ffntsm run --set`` with the controllers' model
held at the file's plant, the summary's statistics are numpy's of the rows, the study spreads
(the issue's min = median = max was the model following the plant), the files do not depend on
workers or chunks, and bad input is one line naming the field."""

import math

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from ffntsm_cli.app.robustness_summary import STATS, statistics
from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.cli.main import app
from ffntsm_cli.config import load_experiment
from ffntsm_cli.config.uncertainty import draw_samples
from ffntsm_cli.config.uncertainty_paths import study_paths
from ffntsm_cli.report.tables import read_csv

from .conftest import write

runner = CliRunner()

#: sip_compare's proposed and Polyakov laws on its pendulum, reference and disturbance, 2 s at
#: 2 ms; the true pole mass m within +-50% of Table 1's 0.1 kg.
BASE = """\
name: mc
plant: {type: inverted_pendulum, g: 9.8, mc: 1.0, m: 0.1, l: 0.5}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - {type: proposed, label: proposed, alpha1: 1, beta1: 1, alpha2: 1, beta2: 1, m1: 9/5,
     m2: 5/9, n1: 9/5, n2: 5/9, k: 2, h: 0.1, lambda: 100, switching: smooth,
     derivative_term: printed}
  - {type: polyakov, label: polyakov, alpha1: 2, beta1: 2, alpha2: 1, beta2: 1, gamma: 2.1}
simulation: {integrator: rk4, dt: 0.002, t_final: 2}
metrics: {threshold: 0.01, mode: first_entry}
"""
STUDY = """\
uncertainty:
  samples: 24
  seed: 7
  vary:
    plant.m: relative(0.5)
"""
#: The model written out: the plant as in the file (what a study holds the laws at).
MODEL = "model: {type: inverted_pendulum, g: 9.8, mc: 1.0, m: 0.1, l: 0.5}\n"
NUMBERS = ("convergence_time", "first_entry_time", "last_exit_time", "tv", "effort_l2_samples",
           "effort_l2_integral", "max_abs_u", "steady_rms_e1", "steady_max_e1", "iae", "ise",
           "itae")


def _num(text: str) -> float:
    return float(text)


def _close(a: str, b: str, rel: float) -> bool:
    x, y = _num(a), _num(b)
    return (math.isnan(x) and math.isnan(y)) or abs(x - y) <= rel * max(abs(x), abs(y), 1e-300)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The study on the config with ``model:`` written out, run in this process."""
    tmp = tmp_path_factory.mktemp("mc")
    cfg = write(tmp, BASE + MODEL + STUDY)
    res = run_experiment(cfg, out=tmp / "run", executor="local")
    return cfg, tmp, res


def test_files_and_drawn_values_are_the_samplers(study):
    cfg, tmp, res = study
    rows = read_csv(tmp / "run" / "robustness.csv")
    assert len(rows) == 2 * 24 and (tmp / "run" / "metrics.csv").exists()
    assert [r["label"] for r in rows[:4]] == ["proposed", "polyakov"] * 2
    exp, _ = load_experiment(cfg)
    paths = study_paths(exp)
    want = draw_samples(exp.uncertainty, {k: r for k, (r, _) in paths.items()},
                        {k: x for k, (_, x) in paths.items()}).values["plant.m"]
    got = np.array([float(r["plant.m"]) for r in rows if r["label"] == "proposed"])
    assert np.array_equal(got, want)  # repr round-trips: bit for bit
    assert [int(r["sample"]) for r in rows[::2]] == list(range(24))
    assert got.min() >= 0.05 and got.max() <= 0.15 and np.unique(got).size == 24
    assert all(r["status"] == "ok" for r in rows)


def test_each_sample_is_a_run_with_that_plant_and_the_nominal_model(study):
    """A sample's row equals `ffntsm run --set plant.m=<drawn>` on the config whose model is
    the file's plant (the batch accumulates its metrics while running, the run computes them
    from its record: the same terms in another order, and the kernel against the numpy loop);
    and differs from the run where the controllers know the drawn plant (no model:)."""
    cfg, tmp, res = study
    rows = read_csv(tmp / "run" / "robustness.csv")
    plain = write(tmp, BASE.replace("name: mc", "name: plain"), "plain.yaml")
    for k in (0, 11, 23):
        mine = rows[2 * k:2 * k + 2]
        m = mine[0]["plant.m"]
        held = read_csv(run_experiment(cfg, overrides=[f"plant.m={m}"], write=True,
                                       out=tmp / f"r{k}").run_dir / "metrics.csv")
        knows = run_experiment(plain, overrides=[f"plant.m={m}"], write=False).rows
        for got, want, other in zip(mine, held, knows, strict=True):
            assert got["label"] == want["label"] and got["status"] == want["status"] == "ok"
            for c in NUMBERS:
                assert _close(got[c], want[c], 1e-9), (k, c, got[c], want[c])
            assert not _close(got["tv"], repr(other["tv"]), 1e-6), (k, got["tv"], other["tv"])


def test_the_summary_is_numpys_statistics_of_the_rows(study):
    cfg, tmp, res = study
    rows = read_csv(tmp / "run" / "robustness.csv")
    summary = read_csv(tmp / "run" / "robustness_summary.csv")
    assert [s["label"] for s in summary] == ["proposed", "polyakov"]
    for s in summary:
        mine = [r for r in rows if r["label"] == s["label"]]
        assert int(s["samples"]) == len(mine) == 24 and int(s["ok"]) == 24
        for name in statistics("l2_samples"):
            x = np.array([_num(r[name]) for r in mine])
            x = x[np.isfinite(x)]
            assert int(s[f"{name}_n"]) == x.size
            want = dict(zip(STATS, [x.mean(), x.std(ddof=1), *np.percentile(x, [5, 50, 95]),
                                    x.max()], strict=True))
            for stat, value in want.items():
                assert _num(s[f"{name}_{stat}"]) == pytest.approx(value, rel=1e-12, abs=1e-300)
        t = np.array([_num(r["convergence_time"]) for r in mine])
        held = np.array([math.isfinite(_num(r["last_exit_time"])) for r in mine])
        assert _num(s["share_held"]) == held.mean()
        t_max = _num(mine[0]["t_max"])
        assert _num(s["share_within_bound"]) == np.mean(np.isfinite(t) & (t <= t_max))


def test_the_convergence_time_spreads_over_the_samples(study):
    """The issue's bug: a Monte Carlo over plant.m gave min = median = max of the convergence
    time, the controllers' model following the plant. With the model held it spreads."""
    cfg, tmp, res = study
    for s in read_csv(tmp / "run" / "robustness_summary.csv"):
        rows = [r for r in read_csv(tmp / "run" / "robustness.csv") if r["label"] == s["label"]]
        t = np.array([_num(r["convergence_time"]) for r in rows])
        assert np.isfinite(t).all()
        # by more than rounding: the controllers knowing the truth give the same time to
        # within 1e-5 s on every sample (their law cancels f and b up to the sampling)
        dt = 0.002
        assert t.min() + 2 * dt < np.median(t) < t.max() - 2 * dt, (s["label"], t)
        assert _num(s["convergence_time_p95"]) - _num(s["convergence_time_p5"]) > 2 * dt


def test_without_model_the_study_holds_the_files_plant(study, tmp_path):
    """A config without model: gives the same study as one with the file's plant as model."""
    cfg, tmp, res = study
    plain = write(tmp_path, BASE + STUDY)
    run_experiment(plain, out=tmp_path / "p", executor="local")
    assert ((tmp_path / "p" / "robustness.csv").read_bytes()
            == (tmp / "run" / "robustness.csv").read_bytes())


def test_workers_and_chunks_do_not_change_the_files(study, tmp_path):
    cfg, tmp, res = study
    two = run_experiment(cfg, out=tmp_path / "two", executor="process", workers=2,
                         chunk_size=5)
    assert two.robustness.info["workers"] == 2 and two.robustness.info["tasks"] == 2 * 5
    for name in ("robustness.csv", "robustness_summary.csv"):
        assert (tmp_path / "two" / name).read_bytes() == (tmp / "run" / name).read_bytes()


def test_samples_outside_the_valid_region_are_invalid_rows(tmp_path):
    """initial_state.x1 uniform(1.3, 1.8): the pendulum's region is |x1| < pi/2, so about
    (1.8 - pi/2)/0.5 = 46% of the samples cannot run; they are rows, counted as invalid."""
    cfg = write(tmp_path, BASE.replace("t_final: 2", "t_final: 0.2") + """\
uncertainty:
  samples: 40
  seed: 1
  vary:
    initial_state.x1: uniform(1.3, 1.8)
""")
    res = run_experiment(cfg, out=tmp_path / "r", executor="local")
    rows = read_csv(tmp_path / "r" / "robustness.csv")
    x1 = np.array([float(r["initial_state.x1"]) for r in rows])
    bad = np.array([r["status"] == "invalid" for r in rows])
    assert np.array_equal(bad, np.abs(x1) >= np.pi / 2) and 10 < bad.sum() < 70
    assert all("invalid sample" in r["error"] for r, b in zip(rows, bad, strict=True) if b)
    summary = read_csv(tmp_path / "r" / "robustness_summary.csv")
    assert [int(s["failed_invalid"]) for s in summary] == [bad.sum() // 2] * 2
    assert res.robustness.info["invalid"] == bad.sum() // 2


@pytest.mark.parametrize(("vary", "message"), [
    ("plant.mass: relative(0.2)", "unknown field 'plant.mass' (did you mean plant.m?)"),
    ("parameters.D: uniform(0, 1)", "unknown field 'parameters.D'"),
    ("sensor.seed: uniform(0, 9)", "sensor.seed needs a sensor: section"),
    ("sensor.std.x1: uniform(0, 9)", "other than sensor.seed are not drawn per sample yet"),
    ("plant.m: uniform(0.2, 0.1)", "uniform(a, b) needs a < b"),
    ("plant.m: uniform(-2, -1)", "uniform(-2, -1) can never fall in the valid range 0 < m "
                                 "(physics)"),
    ("plant.l: normal(-0.5, 0.15)", "normal(-0.5, 0.15) falls in the valid range 0 < l (physics) "
                                 "with probability"),
])
def test_bad_input_is_one_line_naming_the_field(tmp_path, vary, message):
    cfg = write(tmp_path, BASE + f"uncertainty:\n  samples: 5\n  vary:\n    {vary}\n")
    res = runner.invoke(app, ["run", str(cfg), "--out", str(tmp_path / "r")])
    assert res.exit_code == 1 and "Traceback" not in res.output
    lines = [ln for ln in res.output.splitlines() if "uncertainty" in ln]
    assert len(lines) == 1 and message in lines[0], res.output
    assert f"uncertainty.vary.{vary.split(':')[0]} = " in lines[0]
    assert f"{cfg}:16:" in lines[0], lines[0]  # the file and the line of the path
    assert not (tmp_path / "r").exists()


def test_plant_studies_refuse_the_adaptive_integrator_and_cases(tmp_path):
    doc = yaml.safe_load(BASE + STUDY)
    doc["simulation"]["integrator"] = "adaptive"
    res = runner.invoke(app, ["run", str(write(tmp_path, yaml.safe_dump(doc)))])
    assert res.exit_code == 1 and "uncertainty.vary.plant.m = " in res.output
    assert "a study of the plant keeps the controllers" in res.output
    doc["simulation"]["integrator"] = "rk4"
    doc["cases"] = [{"label": "heavy", "plant": {"m": 0.2}}]
    res = runner.invoke(app, ["run", str(write(tmp_path, yaml.safe_dump(doc), "c.yaml"))])
    assert res.exit_code == 1 and "does not combine with cases" in res.output


def test_the_python_api_returns_the_study_in_memory(study):
    """``ff.run`` of the same file, in memory: its study rows are robustness.csv's, cell for
    cell (the same calls), and to_pandas gives them as a DataFrame."""
    import ffntsm_cli as ff
    from ffntsm_cli.report.tables import fmt

    cfg, tmp, _ = study
    res = ff.run(cfg)
    assert res.run_dir is None
    written = read_csv(tmp / "run" / "robustness.csv")
    assert len(res.robustness) == len(written) == 2 * 24
    def cells(row, columns):  # as the CSV writer puts them: a missing or None cell is empty
        assert set(row) <= set(columns)
        return {k: "" if row.get(k) is None else fmt(row[k]) for k in columns}

    for mine, theirs in zip(res.robustness, written, strict=True):
        assert cells(mine, theirs) == theirs
    summary = read_csv(tmp / "run" / "robustness_summary.csv")
    assert [cells(r, s) for r, s in zip(res.robustness_summary, summary, strict=True)] == summary
    pytest.importorskip("pandas")
    frame = res.to_pandas("robustness")
    assert list(frame.columns) == list(written[0]) and len(frame) == 48
    with pytest.raises(ValueError, match="no uncertainty: section"):
        ff.run(write(tmp, BASE, "plain.yaml")).to_pandas("robustness")


def test_sensor_noise_of_a_sample_does_not_depend_on_its_chunk(tmp_path):
    """With a noisy sensor, each sample's noise is keyed by its index in the study: chunks of
    5 give the files of one chunk of 24 byte for byte (numbering each chunk's trajectories
    from 0 gave samples 5-9 the noise of samples 0-4)."""
    noisy = BASE + STUDY + "sensor: {std: [0.001, 0.01], seed: 3}\n"
    cfg = write(tmp_path, noisy.replace("samples: 24", "samples: 10"))
    one = run_experiment(cfg, out=tmp_path / "one", executor="local", chunk_size=10)
    five = run_experiment(cfg, out=tmp_path / "five", executor="local", chunk_size=5)
    assert one.robustness.info["tasks"] == 2 and five.robustness.info["tasks"] == 4
    for name in ("robustness.csv", "robustness_summary.csv"):
        assert (tmp_path / "five" / name).read_bytes() == (tmp_path / "one" / name).read_bytes()
    # the noise matters: another seed moves the metrics
    run_experiment(write(tmp_path, noisy.replace("seed: 3", "seed: 4").replace(
        "samples: 24", "samples: 10"), "other.yaml"), out=tmp_path / "other", executor="local")
    assert (tmp_path / "other" / "robustness.csv").read_bytes() != (
        tmp_path / "one" / "robustness.csv").read_bytes()


def test_dask_gives_the_files_of_this_process(tmp_path):
    """Issue 12: pool vs Dask give identical files. A noisy study (each sample's noise keyed by
    its index in the study, not by the worker that runs it) on a Dask LocalCluster of two
    worker processes, chunks of 3, against one process, one chunk."""
    pytest.importorskip("distributed")
    noisy = BASE + STUDY + "sensor: {std: [0.001, 0.01], seed: 3}\n"
    cfg = write(tmp_path, noisy.replace("samples: 24", "samples: 8"))
    run_experiment(cfg, out=tmp_path / "here", executor="local", chunk_size=8)
    dask = run_experiment(cfg, out=tmp_path / "dask", executor="dask", workers=2, chunk_size=3)
    assert dask.robustness.info["executor"] == "dask" and dask.robustness.info["tasks"] > 2
    for name in ("robustness.csv", "robustness_summary.csv", "robustness_envelope.csv"):
        assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()
