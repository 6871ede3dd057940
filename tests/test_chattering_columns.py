"""The chattering columns of metrics.csv and robustness.csv (``metrics.chattering``) and the
``spectrum`` figure: closed forms on known inputs (a pure sine above / below the cut-off, a
square wave's TV per second, a clipped sine's time at the limit), the recorded loop's own
identities (TV over the window, the samples at the limit are those whose command exceeds it),
bad input in one line, and the files without the option unchanged."""

import math

import numpy as np
import pytest
import yaml
from PIL import Image
from typer.testing import CliRunner

from ffntsm_cli.app import batches
from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.cli.main import app
from ffntsm_cli.model.chattering import (
    CHATTER_NAMES,
    DEFAULT_CUTOFF_HZ,
    chatter_metrics,
    input_spectrum,
)
from ffntsm_cli.model.elementary import sat
from ffntsm_cli.model.metrics import METRIC_COLUMNS
from ffntsm_cli.report.tables import read_csv

from .conftest import ROOT, write

runner = CliRunner()
DT = 1e-3
T = np.arange(10_001) * DT  # 10 s at 1 kHz


@pytest.mark.parametrize(("freq", "want"), [(3.0, 0.0), (60.0, 1.0), (200.0, 1.0)])
def test_a_pure_sine_has_its_energy_on_one_side_of_the_cut_off(freq, want):
    """A tone far (in bins) from the 10 Hz cut-off: the share is 0 below it and 1 above, to
    the Hann window's leakage; any amplitude and offset."""
    u = 5.0 + 2.5 * np.sin(2 * np.pi * freq * T + 0.3)
    share = chatter_metrics(T, u, DT, cutoff_hz=DEFAULT_CUTOFF_HZ)["hf_share"]
    assert abs(share - want) < 1e-4, share


def test_a_square_waves_tv_per_second_is_4_a_f():
    """``A sign(sin(2 pi f t + phi))`` over whole periods has two jumps of ``2A`` per period:
    TV per second = ``4 A f``, and on evenly spaced samples the mean |du/dt| too."""
    a, f = 1.7, 4.0
    u = a * np.sign(np.sin(2 * np.pi * f * T + 0.01))
    got = chatter_metrics(T, u, DT, cutoff_hz=DEFAULT_CUTOFF_HZ)
    assert got["tv_per_s"] == pytest.approx(4 * a * f, rel=1e-12)
    assert got["mean_abs_dudt"] == pytest.approx(4 * a * f, rel=1e-12)
    # on samples 5 ms apart inside [1, 6] s: the same rate (20 jumps in 5 s)
    part = chatter_metrics(T, u, DT, cutoff_hz=DEFAULT_CUTOFF_HZ, sample_step=0.005,
                           window=(1.0, 6.0))
    assert part["tv_per_s"] == pytest.approx(4 * a * f, rel=1e-9)


def test_the_time_at_the_limit_of_a_clipped_sine():
    """``sat(A sin(2 pi f t), L)`` sits at the limit ``1 - (2/pi) arcsin(L/A)`` of the time,
    within one sample per crossing of the limit; no limit, no column (None)."""
    a, lim, f = 2.0, 1.2, 3.0
    u = sat(a * np.sin(2 * np.pi * f * T), lim)
    got = chatter_metrics(T, u, DT, cutoff_hz=DEFAULT_CUTOFF_HZ, limit=lim)
    want = 1 - 2 / math.pi * math.asin(lim / a)
    assert abs(got["at_limit_share"] - want) <= 4 * f * DT
    assert chatter_metrics(T, u, DT, cutoff_hz=DEFAULT_CUTOFF_HZ)["at_limit_share"] is None


def test_the_spectrum_integrates_to_the_variance():
    """Parseval: the PSD summed over its bins times their width is the variance of the
    samples (a sum of two sines: ``(A1^2 + A2^2)/2``), and it peaks at the tones."""
    u = 3.0 * np.sin(2 * np.pi * 2.0 * T) + 0.5 * np.sin(2 * np.pi * 80.0 * T)
    f, psd = input_spectrum(T, u, DT, DEFAULT_CUTOFF_HZ)
    df = f[1] - f[0]
    assert np.sum(psd) * df == pytest.approx((9.0 + 0.25) / 2, rel=0.01)
    low, high = f < DEFAULT_CUTOFF_HZ, f > DEFAULT_CUTOFF_HZ
    assert abs(f[low][np.argmax(psd[low])] - 2.0) <= df
    assert abs(f[high][np.argmax(psd[high])] - 80.0) <= df


# --------------------------------------------------------------------------------------------
# the columns in ffntsm run

#: The proposed law on the double integrator (2 s at 1 ms), its input within |u| <= 6 N.
DI = """\
name: chat
plant: {type: double_integrator}
disturbance: "0.5*sin(2*t)"
initial_state: {x1: 2.0, x2: -1.0}
controllers:
  - {type: proposed, label: proposed, derivative_term: exact}
  - {type: super_twisting, label: st}
simulation: {dt: 0.001, t_final: 2}
metrics: {threshold: 0.001}
output: {figures: {}}
"""


def _run(tmp_path, text, *args):
    res = runner.invoke(app, ["run", str(write(tmp_path, text)), "--out", str(tmp_path / "r"),
                              *args])
    return res, tmp_path / "r"


def test_without_the_option_metrics_csv_and_the_resolved_config_are_unchanged(tmp_path):
    res, out = _run(tmp_path, DI)
    assert res.exit_code == 0, res.output
    header = (out / "metrics.csv").read_text().splitlines()[0]
    assert header == ",".join(METRIC_COLUMNS)
    assert "chatter" not in (out / "config.resolved.yaml").read_text()


def test_the_committed_double_integrator_results_regenerate_byte_for_byte(tmp_path):
    """configs/double_integrator.yaml, every committed file but the manifest (the option is
    off)."""
    committed = ROOT / "results" / "double_integrator"
    run_experiment(ROOT / "configs" / "double_integrator.yaml", out=tmp_path / "r")
    names = sorted(p.relative_to(committed) for p in committed.rglob("*") if p.is_file()
                   and p.name != "manifest.json")
    assert names
    for name in names:
        assert (tmp_path / "r" / name).read_bytes() == (committed / name).read_bytes(), name


def test_chattering_true_writes_the_columns_on_the_applied_input(tmp_path):
    """With an actuator limit of 6 N: the columns sit before note and error; TV per second over
    the record is the TV of the applied input divided by 2 s; the share at the limit is the
    share of samples whose command is at or beyond the limit (saturation is the only part of
    the actuator here); the spectrum figure is written at its print size."""
    text = DI.replace("metrics: {threshold: 0.001}", "metrics: {threshold: 0.001, chattering: "
                      "true}\nactuator: {limit: 6}").replace(
        "output: {figures: {}}", "output: {figures: {spectrum: spectrum.png}}")
    res, out = _run(tmp_path, text)
    assert res.exit_code == 0, res.output
    rows = read_csv(out / "metrics.csv")
    at = METRIC_COLUMNS.index("note")
    assert list(rows[0]) == [*METRIC_COLUMNS[:at], *CHATTER_NAMES, *METRIC_COLUMNS[at:]]
    for row in rows:
        ts = np.genfromtxt(out / "timeseries" / f"{row['label']}.csv", delimiter=",",
                           names=True)
        applied, command = ts["u_applied"], ts["u"]
        assert np.abs(applied).max() <= 6.0
        tv = np.sum(np.abs(np.diff(applied)))
        assert float(row["tv_per_s"]) == pytest.approx(tv / 2.0, rel=1e-12)
        assert float(row["mean_abs_dudt"]) == pytest.approx(tv / 2.0, rel=1e-9)
        beyond = np.mean(np.abs(command[:-1]) >= 6.0)
        assert float(row["at_limit_share"]) == pytest.approx(beyond, abs=1e-12)
        assert 0.0 <= float(row["hf_share"]) <= 1.0
    # both laws saturate at the start, from x1 = 2
    assert all(float(r["at_limit_share"]) > 0.01 for r in rows)
    w, h = Image.open(out / "figures" / "spectrum.png").size
    assert (w, h) == (1300, 720)  # 6.5 x 3.6 in at 200 dpi


def test_without_a_limit_the_share_at_the_limit_is_empty(tmp_path):
    res, out = _run(tmp_path, DI, "--set", "metrics.chatter_cutoff_hz=50")
    assert res.exit_code == 0, res.output
    rows = read_csv(out / "metrics.csv")
    assert [r["at_limit_share"] for r in rows] == ["", ""]
    assert all(0.0 <= float(r["hf_share"]) <= 1.0 for r in rows)
    # no actuator: the applied input is u, so TV per second is the tv column over 2 s
    assert all(float(r["tv_per_s"]) == pytest.approx(float(r["tv"]) / 2.0, rel=1e-12)
               for r in rows)
    assert "chatter_cutoff_hz: 50" in (out / "config.resolved.yaml").read_text()


@pytest.mark.parametrize(("setting", "message"), [
    ("metrics.chatter_cutoff_hz=0", "must be in (0, 500) Hz"),
    ("metrics.chatter_cutoff_hz=-3", "must be in (0, 500) Hz"),
    ("metrics.chatter_cutoff_hz=500", "must be in (0, 500) Hz, below the Nyquist frequency "
                                      "1/(2 * simulation.dt)"),
    ("metrics.chatter_cutoff_hz=abc", "must be a number"),
    ("metrics.chattering=maybe", "valid boolean"),
])
def test_bad_input_is_one_line_naming_the_field(tmp_path, setting, message):
    res, out = _run(tmp_path, DI, "--set", setting)
    assert res.exit_code == 1 and "Traceback" not in res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.output
    assert f"metrics.{setting.split('.')[1].split('=')[0]}" in lines[0]
    assert not out.exists()


@pytest.mark.parametrize(("extra", "message"), [
    ("simulation: {dt: 0.1, t_final: 2}",
     "must be in (0, 5) Hz, below the Nyquist frequency 1/(2 * simulation.dt) = 1/(2 * 0.1 s) "
     "of the samples (the default 10 Hz is not: set it)"),
    ("simulation: {dt: 0.01, t_final: 2, record_every: 5}",
     "must be in (0, 10) Hz, below the Nyquist frequency 1/(2 * simulation.dt * "
     "simulation.record_every)"),
])
def test_the_default_cut_off_is_checked_against_the_recorded_samples(tmp_path, extra, message):
    text = DI.replace("metrics: {threshold: 0.001}", "metrics: {threshold: 0.001, chattering: "
                      "true}").replace("simulation: {dt: 0.001, t_final: 2}", extra)
    res, _ = _run(tmp_path, text)
    assert res.exit_code == 1 and "Traceback" not in res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.output
    assert "metrics.chatter_cutoff_hz" in lines[0] and ".yaml:9:" in lines[0]  # the metrics: line


# --------------------------------------------------------------------------------------------
# the Monte Carlo study

STUDY = """\
uncertainty:
  samples: 6
  seed: 3
  vary:
    plant.b: relative(0.3)
"""
MODEL = "model: {type: double_integrator}\n"


def _study_config(tmp_path, model: bool = False):
    doc = yaml.safe_load(DI + STUDY)
    doc["plant"]["b"] = 1.0
    doc["metrics"]["chattering"] = True
    doc["actuator"] = {"limit": 6.0}
    if model:  # the nominal model written out, for a single run with a drawn plant
        doc["model"] = {"type": "double_integrator", "b": 1.0}
        del doc["uncertainty"]
    return write(tmp_path, yaml.safe_dump(doc, sort_keys=False),
                 "model.yaml" if model else "x.yaml")


def test_a_study_row_carries_the_columns_of_the_run_with_that_plant(tmp_path):
    """Sample 4's rows equal ``ffntsm run --set plant.b=<drawn>`` under the nominal model:
    the chattering columns and the others, from the record in both (to 1e-9: the batch runs
    the kernel, the single run may run the numpy loop)."""
    cfg = _study_config(tmp_path)
    run_experiment(cfg, out=tmp_path / "s", executor="local")
    rows = read_csv(tmp_path / "s" / "robustness.csv")
    assert set(CHATTER_NAMES) <= set(rows[0]) and len(rows) == 12
    assert all(r["status"] == "ok" for r in rows)
    k = 4
    b = rows[2 * k]["plant.b"]
    assert float(b) != 1.0
    one = run_experiment(_study_config(tmp_path, model=True), out=tmp_path / "one",
                         overrides=[f"plant.b={b}"])
    by_label = {r["label"]: r for r in read_csv(tmp_path / "one" / "metrics.csv")}
    for row in rows[2 * k:2 * k + 2]:
        for name in (*CHATTER_NAMES, "tv", "convergence_time", "iae"):
            assert float(row[name]) == pytest.approx(float(by_label[row["label"]][name]),
                                                     rel=1e-9, abs=1e-12, nan_ok=True), name
    assert one.ok


def test_record_chunks_do_not_change_the_study(tmp_path, monkeypatch):
    """The batches run with a record, RECORD_BYTES at a time: one trajectory per chunk gives
    the same robustness.csv as the whole batch at once."""
    cfg = _study_config(tmp_path)
    run_experiment(cfg, out=tmp_path / "a", executor="local")
    monkeypatch.setattr(batches, "RECORD_BYTES", 1)
    run_experiment(cfg, out=tmp_path / "b", executor="local", chunk_size=4)
    assert ((tmp_path / "a" / "robustness.csv").read_bytes()
            == (tmp_path / "b" / "robustness.csv").read_bytes())


def test_a_failing_sample_is_a_failed_row_with_nan_columns(tmp_path):
    """A pendulum with its input limited to 0.6 N from x1(0) drawn in [0, 1.2] rad: the
    samples that fall over (leave |x1| < pi/2) are failed rows with NaN columns, the others
    ok rows, from one batch (the recorded batch is halved down to the failing samples)."""
    doc = yaml.safe_load("""\
name: fall
plant: {type: inverted_pendulum}
initial_state: {x1: 0.2, x2: 0.0}
controllers:
  - {type: super_twisting, label: st}
simulation: {dt: 0.002, t_final: 1}
metrics: {chattering: true}
actuator: {limit: 0.6}
uncertainty:
  samples: 8
  seed: 2
  vary:
    initial_state.x1: uniform(0.0, 1.2)
""")
    run_experiment(write(tmp_path, yaml.safe_dump(doc)), out=tmp_path / "f", executor="local")
    rows = read_csv(tmp_path / "f" / "robustness.csv")
    status = {r["status"] for r in rows}
    assert status == {"ok", "failed"}, [(r["initial_state.x1"], r["status"]) for r in rows]
    for r in rows:
        values = [float(r[c]) for c in CHATTER_NAMES]
        assert all(math.isnan(v) for v in values) == (r["status"] == "failed")


def test_a_sweep_writes_the_columns_too(tmp_path):
    """``ffntsm sweep`` runs its batches with a record when the option is on: sweep.csv has
    the columns, and without an actuator TV per second is the tv column over the 2 s."""
    cfg = write(tmp_path, DI.replace("metrics: {threshold: 0.001}",
                                     "metrics: {threshold: 0.001, chattering: true}"))
    res = runner.invoke(app, ["sweep", str(cfg), "--over", "initial_state.x1=[1,3]",
                              "--executor", "local", "--no-plot", "--out", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output
    rows = read_csv(tmp_path / "s" / "sweep.csv")
    assert len(rows) == 4 and set(CHATTER_NAMES) <= set(rows[0])
    for r in rows:
        assert float(r["tv_per_s"]) == pytest.approx(float(r["tv"]) / 2.0, rel=1e-12)
        assert r["at_limit_share"] == ""


def test_the_python_api_returns_the_columns(tmp_path):
    """``ffntsm_cli.api.run`` in memory: each row and the DataFrame carry the columns, in
    metrics.csv's order; without the option they are absent."""
    import ffntsm_cli.api as api

    pytest.importorskip("pandas")
    on = api.run(write(tmp_path, DI), ["metrics.chattering=true"])
    assert all(set(CHATTER_NAMES) <= set(row) for row in on.metrics)
    frame = on.to_pandas("metrics")
    at = METRIC_COLUMNS.index("note")
    assert list(frame.columns) == [*METRIC_COLUMNS[1:at], *CHATTER_NAMES, *METRIC_COLUMNS[at:]]
    off = api.run(write(tmp_path, DI, "off.yaml"))
    assert not set(CHATTER_NAMES) & set(off.metrics[0])
    assert list(off.to_pandas("metrics").columns) == METRIC_COLUMNS[1:]
