"""The Monte Carlo study's figures (uncertainty.figures): the envelope's quantiles are numpy's
over e1 of single recorded runs taken at the grid times, the CDF's steps are the share of all
samples converged, the rows of robustness.csv do not change with the figures, the figures and
the envelope do not depend on workers or chunks, and the figures can be chosen or turned off."""

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from ffntsm_cli.api.result import Result
from ffntsm_cli.app.robustness_envelope import (
    ENVELOPE_POINTS,
    PERCENTILES,
    grid_stride,
    grid_times,
)
from ffntsm_cli.app.robustness_figures import ecdf, spread
from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.cli.main import app
from ffntsm_cli.report.tables import read_csv

from .conftest import write
from .test_robustness import BASE, MODEL

runner = CliRunner()

#: 3 s at 2 ms: 1500 steps, a grid every 2 steps (751 times). x1(0) up to 1.65 rad: the
#: samples beyond pi/2 are invalid (not run, left out of every figure and counted).
CONFIG = BASE.replace("t_final: 2", "t_final: 3") + MODEL + """\
uncertainty:
  samples: 12
  seed: 3
  vary:
    plant.m: relative(0.5)
    initial_state.x1: uniform(0.9, 1.65)
"""
STUDY_FILES = ("robustness_box.png", "robustness_envelope.png", "robustness_cdf.png")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("figs")
    cfg = write(tmp, CONFIG)
    res = run_experiment(cfg, out=tmp / "run", executor="local")
    return cfg, tmp, res


def test_the_grid_is_coarse_and_samples_the_record():
    assert grid_stride(1500) == 2 and grid_stride(999) == 1 and grid_stride(20000) == 20
    t = grid_times(20000, 1e-3, grid_stride(20000))
    assert t.size == ENVELOPE_POINTS + 1 and t[0] == 0.0 and math.isclose(t[-1], 20.0)
    t = grid_times(1501, 2e-3, grid_stride(1501))  # not a multiple: the last time before T
    assert t.size == 751 and t.size <= ENVELOPE_POINTS + 1 and t[-1] <= 1501 * 2e-3


def test_envelope_is_numpys_quantiles_of_single_recorded_runs(study):
    """Each valid sample run alone (``--set`` of its drawn values, full record, the config's
    model) and its e1 taken at every 2nd step: the percentiles across samples are the CSV's."""
    cfg, tmp, res = study
    rows = read_csv(tmp / "run" / "robustness.csv")
    env = read_csv(tmp / "run" / "robustness_envelope.csv")
    t = np.array([float(r["t"]) for r in env if r["label"] == "proposed"])
    assert t.size == 751 and np.array_equal(t, np.arange(0, 1501, 2) * 0.002)
    e1 = {"proposed": [], "polyakov": []}
    valid = [k for k in range(12) if rows[2 * k]["status"] != "invalid"]
    assert 6 < len(valid) < 12  # the draws of seed 3: some x1(0) beyond pi/2
    alone = write(tmp, BASE.replace("t_final: 2", "t_final: 3") + MODEL, "alone.yaml")
    used = {label: 0 for label in e1}
    for k in valid:
        r = rows[2 * k]
        single = run_experiment(alone, overrides=[f"plant.m={r['plant.m']}",
                                                  f"initial_state.x1={r['initial_state.x1']}"],
                                write=False)
        for row in rows[2 * k:2 * k + 2]:
            label = row["label"]
            if row["status"] != "ok":  # a failed sample fails alone too, and is left out
                assert label in single.failures
                continue
            used[label] += 1
            e1[label].append(single.trajectories[label].column("e1")[::2])
    for label, runs in e1.items():
        x = np.array(runs)
        mine = [r for r in env if r["label"] == label]
        assert {int(r["n"]) for r in mine} == {used[label]} and used[label] > 5
        scale = np.ptp(x)
        for name, values in (("e1", x), ("abs_e1", np.abs(x))):
            want = np.percentile(values, PERCENTILES, axis=0)
            for c, p in enumerate(PERCENTILES):
                got = np.array([float(r[f"{name}_p{p}"]) for r in mine])
                # the batch runs the kernel, the single run may run the numpy loop
                assert np.max(np.abs(got - want[c])) <= 1e-9 * scale, (label, name, p)
        # in memory, the same numbers as the file
        mem = res.robustness.envelope[label]
        assert [repr(float(v)) for v in mem["abs_e1_p50"]] == [r["abs_e1_p50"] for r in mine]


def test_ecdf_steps_are_the_share_of_all_samples():
    x, share = ecdf(np.array([3.0, 1.0, 2.0, 2.0]), samples=5)
    assert x.tolist() == [1.0, 2.0, 2.0, 3.0] and share.tolist() == [0.2, 0.4, 0.6, 0.8]
    x, share = ecdf(np.array([]), samples=4)
    assert x.size == share.size == 0


def test_spread_leaves_out_and_counts_failures():
    rows = [{"label": "a", "status": "ok", "convergence_time": "1.5"},
            {"label": "a", "status": "ok", "convergence_time": "nan"},
            {"label": "a", "status": "failed", "convergence_time": "nan"},
            {"label": "a", "status": "invalid", "convergence_time": ""},
            {"label": "b", "status": "ok", "convergence_time": "2.0"}]
    s = spread(rows, "a", "convergence_time")
    assert s["values"].tolist() == [1.5]
    assert (s["samples"], s["failed"], s["invalid"], s["missing"]) == (4, 1, 1, 1)


def test_the_cdf_at_the_bound_is_the_summarys_share_within_it(study):
    cfg, tmp, res = study
    study_ = res.robustness
    for label, summary in zip(study_.labels, study_.summary, strict=True):
        s = spread(study_.rows, label, "convergence_time")
        x, share = ecdf(s["values"], s["samples"])
        t_max = summary["t_max"]
        assert math.isfinite(t_max)
        at = np.searchsorted(x, t_max, side="right")
        assert (share[at - 1] if at else 0.0) == summary["share_within_bound"]
        assert share[-1] == s["values"].size / 12 < 1  # invalid samples never count


def test_figures_are_written_and_rows_do_not_change_without_them(study, tmp_path):
    cfg, tmp, res = study
    run = tmp / "run"
    for name in STUDY_FILES:
        data = (run / "figures" / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    off = write(tmp_path, CONFIG + "  figures: {}\n", "off.yaml")
    without = Result(run_experiment(off, out=tmp_path / "off", executor="local"))
    assert without.robustness_envelope is None and without.robustness is not None
    with pytest.raises(ValueError, match="did not compute the envelope"):
        without.to_pandas("robustness_envelope")
    for name in ("robustness.csv", "robustness_summary.csv", "metrics.csv"):
        assert (tmp_path / "off" / name).read_bytes() == (run / name).read_bytes()
    assert not (tmp_path / "off" / "robustness_envelope.csv").exists()
    assert not any((tmp_path / "off" / "figures" / n).exists() for n in STUDY_FILES)
    # one figure chosen, under its own name and in output.format too
    one = write(tmp_path, CONFIG + "  figures: {cdf: my_cdf.svg}\n"
                "output: {figures: {}, format: pdf}\n", "one.yaml")
    run_experiment(one, out=tmp_path / "one", executor="local")
    assert sorted(p.name for p in (tmp_path / "one" / "figures").iterdir()) == [
        "my_cdf.pdf", "my_cdf.svg"]
    assert (tmp_path / "one" / "robustness.csv").read_bytes() == (run / "robustness.csv"
                                                                  ).read_bytes()


def test_workers_and_chunks_do_not_change_the_envelope(study, tmp_path):
    cfg, tmp, res = study
    two = run_experiment(cfg, out=tmp_path / "two", executor="process", workers=2,
                         chunk_size=3)
    assert two.robustness.info["workers"] == 2 and two.robustness.info["tasks"] > 4
    for name in ("robustness.csv", "robustness_summary.csv", "robustness_envelope.csv"):
        assert (tmp_path / "two" / name).read_bytes() == (tmp / "run" / name).read_bytes()


@pytest.mark.parametrize(("figures", "message"), [
    ("{box: box.jpg}", "'box.jpg' is not a figure file name"),
    ("{violin: v.png}", "box"),
    ("{box: tracking_error.png}", "figures/tracking_error.png is written by "
                                  "output.figures.tracking_error too"),
    ("{box: a.png, cdf: a.png}", "figures/a.png is written by uncertainty.figures.box too"),
])
def test_bad_figures_are_one_line_naming_the_field(tmp_path, figures, message):
    cfg = write(tmp_path, BASE + "uncertainty:\n  samples: 5\n  vary: {plant.m: relative(0.2)}"
                f"\n  figures: {figures}\n")
    res = runner.invoke(app, ["run", str(cfg), "--out", str(tmp_path / "r")])
    assert res.exit_code == 1 and "Traceback" not in res.output
    lines = [ln for ln in res.output.splitlines() if "uncertainty.figures" in ln]
    assert len(lines) == 1 and message in lines[0], res.output
    assert f"{cfg}:" in lines[0]
    assert not (tmp_path / "r").exists()


def test_the_python_api_returns_the_envelope_in_memory(study):
    """``ff.run`` in memory: its envelope rows are robustness_envelope.csv's, cell for cell."""
    import ffntsm_cli as ff
    from ffntsm_cli.report.tables import fmt

    cfg, tmp, _ = study
    res = ff.run(cfg)
    written = read_csv(tmp / "run" / "robustness_envelope.csv")
    assert res.run_dir is None and len(res.robustness_envelope) == len(written) == 2 * 751
    for mine, theirs in zip(res.robustness_envelope, written, strict=True):
        assert {k: fmt(v) for k, v in mine.items()} == theirs
    pytest.importorskip("pandas")
    frame = res.to_pandas("robustness_envelope")
    assert list(frame.columns) == list(written[0]) and len(frame) == 2 * 751


def test_a_task_keeps_only_the_coarse_grid(monkeypatch, tmp_path):
    """40 s at 2 ms (20000 steps): the envelope's run records every 20th step, 1001 times per
    trajectory, whatever the horizon (the memory of a task is chunk x signals x 1001)."""
    from ffntsm_cli.app import robustness_envelope as env
    from ffntsm_cli.app.robustness import plan_study, run_task
    from ffntsm_cli.config import load_experiment

    cfg = write(tmp_path, BASE.replace("t_final: 2", "t_final: 40") + MODEL
                + "uncertainty: {samples: 3, seed: 1, vary: {plant.m: relative(0.2)}}\n")
    exp, data = load_experiment(cfg)
    study = plan_study(exp, data)
    assert study.grid.size == ENVELOPE_POINTS + 1 and study.grid[-1] == 40.0
    calls, real = [], env.simulate

    def spy(*args, **kw):
        traj = real(*args, **kw)
        calls.append((args[5].record_every, np.asarray(traj.e1).shape))
        return traj

    monkeypatch.setattr(env, "simulate", spy)
    task = study.tasks[0]
    rows = run_task(task)
    e1 = env.coarse_e1(task, rows)
    assert calls == [(20, (ENVELOPE_POINTS + 1, 3))] and e1.shape == (3, ENVELOPE_POINTS + 1)
    assert np.isfinite(e1).all() and np.all(e1[:, 0] == 1.0)  # e1(0) = x1(0) - sin(0)


def test_a_box_label_breaks_its_note_into_lines_that_fit_under_the_box():
    """The box figure's tick labels: the note's parts on lines of at most TICK_WIDTH
    characters (long ones ran into the next label), one line where they fit."""
    from ffntsm_cli.app.robustness_figures import TICK_WIDTH, _note

    s = {"values": np.zeros(16), "failed": 0, "invalid": 0, "missing": 16}
    assert _note(s, "never in band") == "n = 16, 16 never in band"
    assert _note(s, "never in band", width=TICK_WIDTH) == "n = 16\n16 never in band"
    s = {"values": np.zeros(72), "failed": 428, "invalid": 3, "missing": 0}
    assert _note(s, width=TICK_WIDTH) == "n = 72, 428 failed\n3 invalid"
    for text in (_note(s, width=w) for w in (10, 20, 40)):
        assert text.replace("\n", ", ") == "n = 72, 428 failed, 3 invalid"
