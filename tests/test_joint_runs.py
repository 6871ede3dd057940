"""n-joint experiments from a file to results (issue 13): the schema, `ffntsm run`, the metrics.

Truths used: the metrics written out here by hand from the run's own time series (first entry
by linear interpolation, TV (41) and the sample 2-norm as sums, the trapezoidal IAE); the n = 1
runner itself (a decoupled plant of two pendulums gives, joint by joint, the metrics of each
pendulum run alone as a one-joint file, bit for bit); the grammar's equivalent spellings (a map
by joint name resolves to the list).
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.cli.main import app
from ffntsm_cli.config import load_experiment, resolved_yaml
from ffntsm_cli.config.joint_models import joint_experiment_model
from ffntsm_cli.model import registry
from ffntsm_cli.model.errors import ConfigError

from .test_multi_joint import TwoPendulums

ARM = {
    "name": "arm_short",
    "plant": {"type": "two_link_arm", "form": "rigid_links", "m1": 1.0, "m2": 1.0},
    "reference": ["sin(0.5*pi*t)", "0.5*cos(0.5*pi*t)"],
    # the disturbance of tests/test_joint_kernels.py (CASES["arm"]): the proposed controller's arm
    # kernel is then theirs, not one more compiled for this run alone (issue 15)
    "disturbance": ["0.5*sin(2*t) + 0.2*sin(q2)", "0.5*cos(2*t) + 0.1*dq1"],
    "initial_state": {"x1": [1.0, -0.5], "x2": [0.5, 0.0]},
    "controllers": [
        {"type": "proposed", "label": "proposed", "derivative_term": "exact",
         "alpha1": [1, 2], "k": 2},
        {"type": "li", "label": "li"},
    ],
    "simulation": {"dt": 0.001, "t_final": 2.5},
    "metrics": {"threshold": 0.05, "norm": "euclidean"},
}


def _csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def arm_run(tmp_path_factory):
    """One CLI run of a short arm config (module-wide: it takes a few seconds)."""
    d = tmp_path_factory.mktemp("arm")
    cfg = d / "arm.yaml"
    cfg.write_text(yaml.safe_dump(ARM), encoding="utf-8")
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(d / "run")])
    return res, d / "run"


def test_cli_run_of_an_arm_config_writes_every_file(arm_run):
    res, run = arm_run
    assert res.exit_code == 0, res.output
    for name in ("metrics.csv", "config.resolved.yaml", "manifest.json", "table2.csv",
                 "table3.csv", "tables.md", "timeseries/proposed.csv", "timeseries/li.csv",
                 *(f"figures/{k}.png" for k in ("tracking_error", "states", "phase", "control"))):
        assert (run / name).is_file(), name
    rows = _csv(run / "metrics.csv")
    assert [r["label"] for r in rows] == ["proposed", "li"]
    assert all(r["status"] == "ok" for r in rows)
    for col in ("convergence_time_q1", "t_max_q2", "tv_u1", "effort_l2_samples_u2"):
        assert col in rows[0]
    t2 = _csv(run / "table2.csv")
    assert [r["joint"] for r in t2] == ["q1", "q2", "all"] * 2
    t3 = _csv(run / "table3.csv")
    assert [r["input"] for r in t3] == ["u1", "u2", "sum"] * 2


def _first_entry(t, a, thr):
    """First entry of ``a`` into ``a <= thr``, linearly interpolated (written out)."""
    if a[0] <= thr:
        return t[0]
    for k in range(1, len(a)):
        if a[k] <= thr:
            return t[k - 1] + (a[k - 1] - thr) / (a[k - 1] - a[k]) * (t[k] - t[k - 1])
    return math.nan


def test_per_joint_metrics_are_those_of_the_record(arm_run):
    _, run = arm_run
    for row in _csv(run / "metrics.csv"):
        ts = _csv(run / "timeseries" / f"{row['label']}.csv")
        t = np.array([float(r["t"]) for r in ts])
        e = {j: np.array([float(r[f"e1_{j}"]) for r in ts]) for j in ("q1", "q2")}
        u = {i: np.array([float(r[i]) for r in ts]) for i in ("u1", "u2")}
        for j in ("q1", "q2"):
            assert float(row[f"convergence_time_{j}"]) == pytest.approx(
                _first_entry(t, np.abs(e[j]), 0.05), rel=1e-12)
            iae = sum(0.5 * (abs(e[j][k]) + abs(e[j][k + 1])) * (t[k + 1] - t[k])
                      for k in range(len(t) - 1))
            assert float(row[f"iae_{j}"]) == pytest.approx(iae, rel=1e-9)
        tv = {i: float(np.sum(np.abs(u[i][1:] - u[i][:-1]))) for i in u}
        eff = {i: math.sqrt(float(np.sum(u[i] ** 2))) for i in u}
        for i in u:
            assert float(row[f"tv_{i}"]) == pytest.approx(tv[i], rel=1e-12)
            assert float(row[f"effort_l2_samples_{i}"]) == pytest.approx(eff[i], rel=1e-12)
            assert float(row[f"max_abs_u_{i}"]) == np.max(np.abs(u[i]))
        assert float(row["tv"]) == pytest.approx(tv["u1"] + tv["u2"], rel=1e-12)
        assert float(row["effort_l2_samples"]) == pytest.approx(eff["u1"] + eff["u2"], rel=1e-12)
        norm = np.sqrt(e["q1"] ** 2 + e["q2"] ** 2)
        assert float(row["convergence_time"]) == pytest.approx(
            _first_entry(t, norm, 0.05), rel=1e-12)
        # |e| <= 0.05 implies each |e1_i| <= 0.05: the whole arm converges last
        assert float(row["convergence_time"]) >= max(float(row["convergence_time_q1"]),
                                                     float(row["convergence_time_q2"]))
        assert float(row["t_max"]) == max(float(row["t_max_q1"]), float(row["t_max_q2"]))


def test_resolved_config_loads_to_itself(arm_run, tmp_path):
    _, run = arm_run
    text = (run / "config.resolved.yaml").read_text()
    again = tmp_path / "again.yaml"
    again.write_text(text)
    exp, _ = load_experiment(again)
    assert resolved_yaml(exp) == text
    data = yaml.safe_load(text)
    assert data["controllers"][0]["alpha1"] == [1.0, 2.0]  # given per joint: a list
    assert data["controllers"][0]["k"] == 2.0  # given once: stays one number


def test_maps_by_joint_name_resolve_to_the_lists():
    lists, _ = load_experiment(ARM)
    by_name = {**ARM, "reference": {"q2": ARM["reference"][1], "q1": ARM["reference"][0]},
               "disturbance": dict(zip(("q1", "q2"), ARM["disturbance"], strict=True)),
               "initial_state": {"q1": {"x1": 1.0, "x2": 0.5}, "q2": {"x1": -0.5, "x2": 0.0}},
               "controllers": [{**ARM["controllers"][0], "alpha1": {"q2": 2, "q1": 1}},
                               ARM["controllers"][1]]}
    maps, _ = load_experiment(by_name)
    assert resolved_yaml(maps) == resolved_yaml(lists)


@pytest.mark.parametrize("change, where", [
    ({"initial_state": {"x1": 1.0, "x2": 0.5}},
     "initial_state.x1 = 1.0: one value for the 2 joints"),
    ({"cases": [{"name": "a", "plant": {"m1": 2.0}}]},  # a case has a label
     "cases[0].name: unknown field"),
    ({"metrics": {"threshold": [0.1, 0.1, 0.1]}}, "metrics.threshold: 3 values for the 2 joints"),
    ({"controllers": [{"type": "proposed", "label": "p", "switching": ["sign", "smooth"]}]},
     "controllers[0].switching: chooses the law"),
    ({"simulation": {"integrator": "adaptive"}}, "simulation.control_update: must be continuous"),
])
def test_a_one_joint_spelling_is_refused_on_two_joints(change, where):
    with pytest.raises(ConfigError) as info:
        load_experiment({**ARM, **change})
    assert where in str(info.value)


def test_a_one_joint_file_cannot_name_an_arm_as_its_model():
    one = {"name": "p", "plant": {"type": "inverted_pendulum"}, "model": {"type": "two_link_arm"},
           "initial_state": {"x1": 0.1, "x2": 0.0},
           "controllers": [{"type": "proposed", "label": "p"}],
           "simulation": {"dt": 0.001, "t_final": 0.1}}
    with pytest.raises(ConfigError) as info:
        load_experiment(one)
    assert "model.type" in str(info.value)


def test_leaving_the_valid_region_is_a_fault_naming_controller_time_and_state(tmp_path):
    quad = {"name": "q", "plant": {"type": "quadrotor_attitude"},
            "reference": ["0", "0", "0"], "disturbance": ["0", "400", "0"],
            "initial_state": {"x1": [0, 0, 0], "x2": [0, 0, 0]},
            "controllers": [{"type": "proposed", "label": "p"}],
            "simulation": {"dt": 0.001, "t_final": 1}}  # it leaves within 0.1 s
    # 1 s (it was 2 s): below the engine's KERNEL_MIN_WORK the numpy loop runs it, instead of
    # a kernel of this disturbance compiled for this test alone (issue 15); the compiled
    # engine's fault of the quadrotor leaving its region, word for word the numpy one's, is
    # tests/test_joint_kernels.py's test_faults_match_the_numpy_engine[left the region]
    cfg = tmp_path / "q.yaml"
    cfg.write_text(yaml.safe_dump(quad))
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(tmp_path / "run")])
    assert res.exit_code == 1
    assert "Traceback" not in res.stderr
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("error: controller 'p': ")
    assert "valid region" in line and "at t = " in line and "theta = " in line
    assert _csv(tmp_path / "run" / "metrics.csv")[0]["status"] == "failed"


# ---------------------------------------------------------------------------------------------
# a decoupled plant through the whole path: each joint is the one-joint run of that pendulum


@pytest.fixture
def two_pendulums(monkeypatch):
    monkeypatch.setenv("FFNTSM_ENGINE", "numpy")  # the n = 1 engine on numpy, as the n-joint
    monkeypatch.setitem(registry.plugins(registry.PLANTS), "two_pendulums", TwoPendulums)
    joint_experiment_model.cache_clear()
    yield
    monkeypatch.undo()
    joint_experiment_model.cache_clear()


def test_decoupled_plant_gives_the_one_joint_runs_joint_by_joint(two_pendulums):
    refs, dists = ["0.1*sin(2*t)", "0.2 - 0.1*cos(t)"], ["0.3*sin(3*t)", "0.2*cos(t)"]
    ctrls = [{"type": "proposed", "label": "proposed", "alpha1": [1.0, 2.0], "k": [2.0, 1.5]},
             {"type": "zuo", "label": "zuo", "gamma": [2.1, 2.5]}]
    x1, x2 = [0.3, -0.2], [0.1, 0.4]
    common = {"simulation": {"dt": 0.001, "t_final": 3.0}, "metrics": {"threshold": 0.02}}
    rows = run_experiment({"name": "two", "plant": {"type": "two_pendulums"}, "reference": refs,
                           "disturbance": [d.replace("x1", "a") for d in dists],
                           "initial_state": {"x1": x1, "x2": x2}, "controllers": ctrls,
                           **common}, write=False).rows
    params = TwoPendulums.Params()
    for i, (joint, values) in enumerate(zip(("a", "b"), (params.first, params.second),
                                            strict=True)):
        g, mc, m, l = values
        one = run_experiment({
            "name": "one", "plant": {"type": "inverted_pendulum", "g": g, "mc": mc, "m": m,
                                     "l": l},
            "reference": refs[i], "disturbance": dists[i],
            "initial_state": {"x1": x1[i], "x2": x2[i]},
            "controllers": [{k: (v[i] if isinstance(v, list) else v) for k, v in c.items()}
                            for c in ctrls], **common}, write=False).rows
        for mine, theirs in zip(rows, one, strict=True):
            for m in ("convergence_time", "last_exit_time", "t_max", "iae", "steady_rms_e1"):
                assert mine[f"{m}_{joint}"] == theirs[m], (joint, m)
            assert math.isfinite(theirs["convergence_time"])
            for m in ("tv", "effort_l2_samples", "max_abs_u"):
                assert mine[f"{m}_u{i + 1}"] == theirs[m], (joint, m)


def test_bound_of_an_arm_config_is_per_joint_and_the_largest_overall(arm_run):
    """Each joint's bound is the one-joint bound of that joint's gains (Theorem 2 with
    alpha1 = 1 on q1 and 2 on q2); the overall one is the larger; the measured times are
    the run's metrics.csv columns."""
    import json

    res, run = arm_run
    cfg = run.parent / "arm.yaml"
    out = CliRunner().invoke(app, ["bound", str(cfg), "--run", str(run), "--json"])
    assert out.exit_code == 0, out.output
    data = json.loads(out.stdout)
    assert data["joints"] == ["q1", "q2"] and "exact model" in data["assumption"]
    entries = {e["label"]: e for e in data["controllers"]}
    assert list(entries) == ["proposed q1", "proposed q2", "proposed all", "li q1", "li q2",
                             "li all"]
    model = registry.config_model(registry.CONTROLLERS, "proposed")
    one = {a: registry.create(registry.CONTROLLERS, model(
        type="proposed", label="p", derivative_term="exact", alpha1=a, k=2)).bound().t_max
        for a in (1, 2)}
    assert one[1] != one[2]
    assert entries["proposed q1"]["t_max"] == one[1]
    assert entries["proposed q2"]["t_max"] == one[2]
    assert entries["proposed all"]["t_max"] == max(one.values())
    row = _csv(run / "metrics.csv")[0]
    assert entries["proposed q2"]["measured_convergence_time"] == float(
        row["convergence_time_q2"])
    assert entries["proposed all"]["measured_convergence_time"] == float(row["convergence_time"])
    assert float(row["t_max"]) == entries["proposed all"]["t_max"]


def test_an_input_disturbance_run_says_where_d_enters(tmp_path, monkeypatch):
    """``disturbance_enters: input`` reaches the engine (the arm's tracking differs from the
    acceleration run's), the resolved file and the tables' assumption; absent, the resolved
    file does not name it (the committed results' byte-identity tests cover that)."""
    monkeypatch.setenv("FFNTSM_ENGINE", "numpy")  # the compiled path: test_joint_signals.py
    metrics = {}
    for enters in (None, "input"):
        doc = {**ARM, "simulation": {"dt": 0.001, "t_final": 1.0}}
        if enters:
            doc["disturbance_enters"] = enters
        cfg = tmp_path / f"{enters}.yaml"
        cfg.write_text(yaml.safe_dump(doc), encoding="utf-8")
        out = tmp_path / f"run_{enters}"
        res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
        assert res.exit_code == 0, res.output
        resolved = (out / "config.resolved.yaml").read_text(encoding="utf-8")
        assert ("disturbance_enters: input" in resolved) == bool(enters)
        assert ("|(B d)_i| below" in (out / "tables.md").read_text(encoding="utf-8")) \
            == bool(enters)
        metrics[enters] = _csv(out / "metrics.csv")[0]
        assert load_experiment(out / "config.resolved.yaml")[0].disturbance_enters == enters
    assert metrics[None]["iae"] != metrics["input"]["iae"]


@pytest.mark.parametrize("extra", [{}, {"actuator": {"limit": 40}},
                                   {"simulation": {"integrator": "adaptive",
                                                   "control_update": "continuous"}}],
                         ids=["ideal", "realistic", "adaptive"])
def test_record_every_coarsens_the_record_and_the_metrics_as_for_one_joint(tmp_path, monkeypatch,
                                                                           extra):
    """``simulation.record_every: 4`` on an arm (the numpy loops; the compiled engine's is
    tests/test_joint_kernels.py's test_record_every_keeps_every_kth_sample_of_the_full_record):
    the time series hold every 4th sample, the metrics are those of that record (TV on its
    samples), and the tables name its spacing."""
    monkeypatch.setenv("FFNTSM_ENGINE", "numpy")
    runs = {}
    for every in (1, 4):
        doc = {**ARM, **extra}
        doc["simulation"] = {"dt": 0.001, "t_final": 1.0, **extra.get("simulation", {}),
                             "record_every": every}
        cfg = tmp_path / f"e{every}.yaml"
        cfg.write_text(yaml.safe_dump(doc), encoding="utf-8")
        out = tmp_path / f"run{every}"
        res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
        assert res.exit_code == 0, res.output
        runs[every] = out
    fine = _csv(runs[1] / "timeseries" / "proposed.csv")
    coarse = _csv(runs[4] / "timeseries" / "proposed.csv")
    assert len(fine) == 1001 and len(coarse) == 251
    for a, b in zip(coarse, fine[::4], strict=True):
        assert float(a["t"]) == float(b["t"])
        assert math.isclose(float(a["u1"]), float(b["u1"]), rel_tol=1e-9, abs_tol=1e-12)
    m1, m4 = _csv(runs[1] / "metrics.csv")[0], _csv(runs[4] / "metrics.csv")[0]
    u = np.array([[float(r["u1"]), float(r["u2"])] for r in coarse])
    tv = np.abs(np.diff(u, axis=0)).sum()
    assert math.isclose(float(m4["tv"]), tv, rel_tol=1e-9)
    assert not math.isclose(float(m1["tv"]), float(m4["tv"]), rel_tol=1e-6)
    assert _csv(runs[4] / "table3.csv")[0]["sample_step"] == "0.004"


def test_cases_run_every_controller_on_every_case_plant(tmp_path, monkeypatch):
    """``cases:`` on an arm: each run, labelled ``<case>.<controller>``, is the file run alone
    with that case's plant (its metrics to the bit: the same numpy loop and operations)."""
    monkeypatch.setenv("FFNTSM_ENGINE", "numpy")  # the closed loop is tested elsewhere
    doc = {**ARM, "simulation": {"dt": 0.001, "t_final": 1.0},
           "cases": [{"label": "light", "plant": {"m2": 0.5}},
                     {"label": "heavy", "note": "a payload", "plant": {"m2": 2.0}}]}
    cfg = tmp_path / "cases.yaml"
    cfg.write_text(yaml.safe_dump(doc), encoding="utf-8")
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(tmp_path / "run")])
    assert res.exit_code == 0, res.output
    rows = {r["label"]: r for r in _csv(tmp_path / "run" / "metrics.csv")}
    assert list(rows) == ["light.proposed", "light.li", "heavy.proposed", "heavy.li"]
    assert (tmp_path / "run" / "timeseries" / "heavy.li.csv").is_file()
    for case, m2 in (("light", 0.5), ("heavy", 2.0)):
        alone = {k: v for k, v in doc.items() if k != "cases"}
        alone["plant"] = {**ARM["plant"], "m2": m2}
        for one in run_experiment(alone, write=False).rows:
            row = rows[f"{case}.{one['label']}"]
            assert row["controller"] == one["controller"] and row["status"] == "ok"
            for key in ("iae", "tv", "convergence_time_q2", "tv_u1", "max_abs_u"):
                a, b = float(row[key]), one[key]
                assert a == b or (math.isnan(a) and math.isnan(b)), (case, key)
    assert rows["light.li"]["iae"] != rows["heavy.li"]["iae"]
    again, _ = load_experiment(tmp_path / "run" / "config.resolved.yaml")
    assert [c.label for c in again.cases] == ["light", "heavy"]
    from ffntsm_cli.app.config_bounds import config_bounds

    bounds = config_bounds(cfg, [], tmp_path / "run")  # ffntsm bound: a bound per run
    whole = {e["label"]: e for e in bounds["controllers"] if e["joint"] is None}
    assert list(whole) == [f"{k} all" for k in rows]
    for label, row in rows.items():
        seen = whole[f"{label} all"]["measured_convergence_time"]
        assert seen == (float(row["convergence_time"]) if row["convergence_time"] != "nan"
                        else None)
        assert whole[f"{label} all"]["case"] == label.split(".")[0]


@pytest.mark.parametrize("change, where", [
    ({"cases": [{"label": "a", "plant": {"m2": -1}}]}, "cases[0].plant.m2"),
    ({"cases": [{"label": "a"}, {"label": "a"}]}, "cases[1].label"),
    ({"cases": [{"label": "a", "plant": {"type": "quadrotor_attitude"}}]},
     "cases[0].plant.type"),
    ({"cases": [{"label": "a"}], "evidence": {"n": 10}}, "evidence"),
])
def test_bad_cases_are_one_line_naming_the_field(change, where):
    with pytest.raises(ConfigError) as err:
        load_experiment({**ARM, **change})
    assert f" {where}" in str(err.value) or str(err.value).startswith(where), str(err.value)
