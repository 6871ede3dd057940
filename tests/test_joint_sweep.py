"""Sweeps of n-joint experiments (issue 13): every row is the metrics.csv row of `ffntsm run`
of that point, the paths reach per-joint entries in every spelling, bad paths are one line.

Truth used: `ffntsm run` of each point on its own (with the equivalent --set items), the
rows compared to 1e-12 relative (text columns exactly).
"""

from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.app.sweep import plan_sweep, run_sweep
from ffntsm_cli.cli.main import app
from ffntsm_cli.cli.sweep import summary_table
from ffntsm_cli.config import load_experiment, resolved_yaml
from ffntsm_cli.config.sweep_grammar import parse_path
from ffntsm_cli.model.errors import FfntsmError

from .conftest import one_config_error
from .test_joint_runs import ARM

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TEXT = ("label", "controller", "source", "status", "bound_formula", "note", "error")


def _csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _same(got: dict, want: dict, rel: float = 1e-12) -> None:
    """A sweep row (its metric columns) and a metrics.csv row agree."""
    for c, b in want.items():
        a = got[c]
        if c in TEXT or a == b:
            assert a == b, (c, a, b)
        elif math.isnan(float(b)):
            assert math.isnan(float(a)), (c, a, b)
        else:
            assert float(a) == pytest.approx(float(b), rel=rel, abs=0.0), (c, a, b)


@pytest.fixture(scope="module")
def arm_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("armsweep")
    cfg = d / "arm.yaml"
    cfg.write_text(yaml.safe_dump(ARM), encoding="utf-8")
    return cfg


#: Five axes side by side: an entry of a per-joint state (by index, and by joint name on a
#: file that writes lists), a gain given per joint (bracket index), a gain given as one
#: number (indexed: written out per joint) and a plant field.
OVER = {
    "initial_state.x1.1": [-0.5, 0.3, 0.6],
    "initial_state.q1.x2": [0.5, -0.2, 0.0],
    "controllers[0].alpha1[1]": [2.0, 1.5, 3.0],
    "controllers.1.k.0": [2.1, 2.1, 3.0],
    "plant.m2": [1.0, 1.0, 1.4],
}
#: The same points as `ffntsm run --set` items.
SETS = [
    [f"initial_state.x1.1={a}", f"initial_state.x2.0={b}", f"controllers.0.alpha1.1={c}",
     f"controllers.1.k=[{d}, 2.1]", f"plant.m2={e}"]
    for a, b, c, d, e in zip(*OVER.values(), strict=True)]


@pytest.fixture(scope="module")
def zipped(arm_file, tmp_path_factory):
    d = tmp_path_factory.mktemp("zipped")
    over = [f"{k}={v}" for k, v in OVER.items()]
    res = run_sweep(arm_file, over=over, mode="zip", out=d / "sweep", executor="local",
                    metric=METRIC)
    return res, d


#: A per-joint column as the sweep's metric (summary and figure).
METRIC = "convergence_time_q2"


def test_each_row_of_an_arm_sweep_is_the_run_of_its_point(zipped, arm_file):
    res, d = zipped
    rows = _csv(res.run_dir / "sweep.csv")
    assert len(rows) == 3 * 2 and res.ok
    for k, sets in enumerate(SETS):
        run = run_experiment(arm_file, sets, out=d / f"run{k}")
        want = _csv(run.run_dir / "metrics.csv")
        got = [r for r in rows if int(r["point"]) == k]
        assert [r["label"] for r in got] == ["proposed", "li"]
        for g, w in zip(got, want, strict=True):
            assert set(w) <= set(g)
            _same(g, w)
    # the swept values change the rows: the points are not one run three times
    conv = {r["convergence_time_q2"] for r in rows if r["label"] == "proposed"}
    assert len(conv) == 3


def test_the_sweep_files_name_the_axes_and_resolve(zipped):
    res, _ = zipped
    head = next(csv.reader(open(res.run_dir / "sweep.csv")))
    assert head[:6] == ["point", *OVER]
    assert "convergence_time_q1" in head and "tv_u2" in head
    text = (res.run_dir / "sweep.resolved.yaml").read_text()
    back, _ = load_experiment(res.run_dir / "sweep.resolved.yaml")
    assert back.sweep.mode == "zip" and resolved_yaml(back) == text
    assert back.sweep.metric == METRIC


def test_a_per_joint_metric_is_summarised_and_plotted(zipped):
    res, _ = zipped
    assert (res.run_dir / "figures" / f"sweep_{METRIC}.png").is_file()
    rows = _csv(res.run_dir / "sweep.csv")
    table = summary_table(res)
    for row in zip(*(c.cells for c in table.columns), strict=True):
        label = row[0]
        vals = sorted(float(r[METRIC]) for r in rows if r["label"] == label)
        # min, median (the mean of the middle two for an even count), max of the column
        assert [float(x) for x in row[3:6]] == pytest.approx(
            [vals[0], statistics.median(vals), vals[-1]], rel=1e-3), label


@pytest.mark.parametrize("metric, says", [
    ("convergence_time_q3", "unknown joint 'q3' in metric 'convergence_time_q3' (joints: q1, "
                            "q2)"),
    ("tv_u3", "unknown input 'u3' in metric 'tv_u3' (inputs: u1, u2)"),
    ("tv_q1", "'tv' is not a per-joint metric (per joint: convergence_time, first_entry_time, "),
    ("iae_u1", "'iae' is not a per-input metric (per input: tv, effort_l2_samples, "),
    ("speed", "unknown metric 'speed' (the whole plant's: convergence_time, "),
])
def test_an_unknown_per_joint_metric_is_one_line_with_the_joints(arm_file, tmp_path, metric,
                                                                 says):
    res = CliRunner().invoke(app, ["sweep", str(arm_file), "--over", "plant.m2=[1, 2]",
                                   "--metric", metric, "--out", str(tmp_path / "sw")])
    assert res.exit_code == 1 and "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], lines
    assert lines[0].startswith(f"error: command line --metric {metric}: sweep.metric: ")
    assert "characters in all" not in lines[0]
    assert not (tmp_path / "sw").exists()


def test_the_file_section_takes_a_per_joint_metric_and_names_its_line(tmp_path):
    doc = {**ARM, "sweep": {"over": {"plant.m2": [1.0, 2.0]}, "metric": "iae_q1"}}
    cfg = tmp_path / "arm.yaml"
    cfg.write_text(yaml.safe_dump(doc, sort_keys=False))
    assert load_experiment(cfg)[0].sweep.metric == "iae_q1"
    doc["sweep"]["metric"] = "iae_q9"
    cfg.write_text(yaml.safe_dump(doc, sort_keys=False))
    line = one_config_error(cfg)
    assert "sweep.metric = 'iae_q9': unknown joint 'q9' in metric 'iae_q9' (joints: q1, q2)" in line
    line_no = cfg.read_text().splitlines().index("  metric: iae_q9") + 1
    assert line.startswith(f"{cfg}:{line_no}:"), line


def test_a_one_joint_file_refuses_a_per_joint_metric(tmp_path):
    res = CliRunner().invoke(app, ["sweep", str(CONFIGS / "double_integrator.yaml"), "--over",
                                   "controllers.0.k=[1, 2]", "--metric",
                                   "convergence_time_q1", "--out", str(tmp_path / "sw")])
    assert res.exit_code == 1 and "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown metric 'convergence_time_q1'" in lines[0], lines
    assert "per joint" not in lines[0]


def test_points_differing_only_in_the_initial_state_share_one_batch(arm_file):
    sp = plan_sweep(arm_file, over=["initial_state.x1.0=linspace(0.5, 1.5, 5)",
                                    "initial_state.q2.x2=[0, 0.5]"])
    assert len(sp.points) == 10 and len(sp.groups) == 1
    assert len(sp.tasks) == 2  # one per controller
    states = sp.groups[0].x0
    assert states[1] == (0.5, -0.5, 0.5, 0.5) and states[2] == (0.75, -0.5, 0.5, 0.0)


def test_a_failing_point_has_the_error_of_its_run_and_the_others_run(tmp_path):
    quad = {"name": "q", "plant": {"type": "quadrotor_attitude"},
            "reference": ["0", "0", "0"], "disturbance": ["0", "30*dtheta", "0"],
            "initial_state": {"x1": [0, 0, 0], "x2": [0, 0, 0]},
            "controllers": [{"type": "proposed", "label": "p"}],
            "simulation": {"dt": 0.001, "t_final": 2},
            "sweep": {"over": {"initial_state.theta.x2": [0.0, 10.0]}}}
    cfg = tmp_path / "q.yaml"
    cfg.write_text(yaml.safe_dump(quad))
    res = CliRunner().invoke(app, ["sweep", str(cfg), "--out", str(tmp_path / "sw"),
                                   "--executor", "local"])
    assert res.exit_code == 1 and "Traceback" not in res.stderr
    rows = _csv(tmp_path / "sw" / "sweep.csv")
    assert [r["status"] for r in rows] == ["ok", "failed"]
    with pytest.raises(FfntsmError, match="has a sweep: section"):
        run_experiment(cfg, out=tmp_path / "refused")
    del quad["sweep"]
    cfg.write_text(yaml.safe_dump(quad))
    run = run_experiment(cfg, ["initial_state.x2.1=10.0"], out=tmp_path / "run")
    want = _csv(run.run_dir / "metrics.csv")[0]
    assert want["status"] == "failed" and "valid region" in want["error"]
    _same(rows[1], want)


@pytest.mark.parametrize("over, says", [
    ("initial_state.q3.x1=[0, 1]", "sweep.over.initial_state.q3.x1: unknown joint q3 "
                                   "(joints: q1, q2)"),
    ("initial_state.x1.2=[0, 1]", "sweep.over.initial_state.x1.2: initial_state.x1 has one "
                                  "entry per joint: give an index from 0 to 1 or a joint "
                                  "(q1, q2)"),
    ("controllers.0.k.5=[1, 2]", "sweep.over.controllers.0.k.5: index 5: 2 joints (q1, q2)"),
    ("controllers.4.k=[1, 2]", "controllers is a list; its index must be a whole number "
                               "from 0 to 1, got 4"),
])
def test_a_bad_sweep_path_is_one_line(arm_file, tmp_path, over, says):
    res = CliRunner().invoke(app, ["sweep", str(arm_file), "--over", over,
                                   "--out", str(tmp_path / "sw")])
    assert res.exit_code == 1 and "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert says in lines[0]
    assert not (tmp_path / "sw").exists()


def test_bracket_indices_are_dot_indices():
    assert parse_path("controllers[0].alpha1[1]") == ("controllers", 0, "alpha1", 1)
    assert parse_path("controllers.0.alpha1.1") == ("controllers", 0, "alpha1", 1)


def test_index_paths_reach_a_document_written_by_joint_name(tmp_path):
    doc = {**ARM, "initial_state": {"q1": {"x1": 1.0, "x2": 0.5}, "q2": {"x1": -0.5, "x2": 0.0}}}
    doc["controllers"] = [{**ARM["controllers"][0], "alpha1": {"q1": 1, "q2": 2}},
                          ARM["controllers"][1]]
    cfg = tmp_path / "maps.yaml"
    cfg.write_text(yaml.safe_dump(doc))
    sp = plan_sweep(cfg, over=["initial_state.x1.1=[0.1, 0.2]", "controllers.0.alpha1.1=[3]"])
    assert [g.x0 for g in sp.groups] == [[(1.0, 0.1, 0.5, 0.0), (1.0, 0.2, 0.5, 0.0)]]
    assert sp.groups[0].experiment.controllers[0]["alpha1"] == [1.0, 3.0]


def test_a_sweep_under_real_conditions_is_the_run_of_each_point(tmp_path):
    """A file with the realistic sections (a model 20 % off, a sampled and delayed control,
    sensor noise, a saturating actuator): each row is ``ffntsm run --set`` of its point, to
    1e-12 relative (the numpy n-joint loop: a batch's lanes need not round as a lone run).
    The two initial states of one gain share a batch, each with trajectory 0's noise, as in
    its own run; the gain changes the rows."""
    import copy

    doc = copy.deepcopy(ARM)
    doc["controllers"] = doc["controllers"][:1]
    doc["simulation"]["t_final"] = 1.0
    doc["model"] = {**doc["plant"], "m2": 1.2}
    doc["control"] = {"period": 0.002, "delay": 1}
    doc["sensor"] = {"std": {"x1": 1e-3, "x2": 1e-2}, "seed": 9}
    doc["actuator"] = {"limit": [40, 15]}
    cfg = tmp_path / "real.yaml"
    cfg.write_text(yaml.safe_dump(doc), encoding="utf-8")
    over = ["controllers.0.k=[2, 3]", "initial_state.x1.0=[1.0, 0.6]"]
    sp = plan_sweep(cfg, over=over)
    assert len(sp.points) == 4 and len(sp.groups) == 2  # one batch of two states per gain
    res = run_sweep(cfg, over=over, out=tmp_path / "sweep", executor="local")
    rows = _csv(res.run_dir / "sweep.csv")
    assert res.ok and len(rows) == 4
    for k, (gain, q1) in enumerate([(2, 1.0), (2, 0.6), (3, 1.0), (3, 0.6)]):
        run = run_experiment(cfg, [f"controllers.0.k={gain}", f"initial_state.x1.0={q1}"],
                             write=False)
        (got,) = [r for r in rows if int(r["point"]) == k]
        _same(got, {c: v for c, v in run.rows[0].items() if c in got})
    assert len({r["tv"] for r in rows}) == 4
