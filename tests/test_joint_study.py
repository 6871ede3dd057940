"""The Monte Carlo study on n joints (issue 13, "the robustness study"): ``uncertainty:`` of
an n-joint file.

Truths used: a batch of different true plants (their parameter vectors side by side) is each
plant run alone (the same elementwise operations; compared to 1e-12 relative, as numpy's
vectorised transcendental functions need not round a batch's lanes as a lone value's); each
row of robustness.csv is ``ffntsm run`` of that sample's file (the drawn plant as the truth,
the file's plant as the model, the drawn initial state).
"""

from __future__ import annotations

import copy
import csv
import dataclasses

import numpy as np
import pytest

from ffntsm_cli.app.joint_robustness import stacked_plant
from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.config import load_experiment
from ffntsm_cli.engine.joint_realistic import simulate_joints_realistic
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.model.controllers.vector import joint_controllers
from ffntsm_cli.model.errors import ConfigError
from ffntsm_cli.model.plants.two_link_arm import TwoLinkArm, TwoLinkArmParams
from ffntsm_cli.model.signals import Reference

ARM = {
    "name": "arm_study",
    "plant": {"type": "two_link_arm", "form": "rigid_links", "m1": 1.0, "m2": 1.0},
    "reference": ["sin(0.5*pi*t)", "0.5*cos(0.5*pi*t)"],
    "disturbance": ["0.5*sin(2*t)", "0.5*cos(2*t)"],
    "initial_state": {"x1": [1.0, -0.5], "x2": [0.5, 0.0]},
    "controllers": [{"type": "proposed", "label": "proposed", "derivative_term": "exact"}],
    "simulation": {"dt": 0.001, "t_final": 0.6},
    "metrics": {"threshold": 0.05},
    "control": {"period": 0.002, "delay": 1},
    "actuator": {"limit": [60, 30]},
    "uncertainty": {"samples": 4, "seed": 5, "figures": {},
                    "vary": {"plant.m2": "relative(0.2)", "initial_state.x1.1":
                             "uniform(-0.6, -0.4)"}},
}


def test_stacked_plants_are_each_plant_alone():
    params = [TwoLinkArmParams(m1=1.0, m2=m2) for m2 in (0.8, 1.0, 1.3)]
    arms = [TwoLinkArm(p) for p in params]
    vlaw = joint_controllers({"type": "proposed", "label": "p"}, arms[0].joints)
    refs = [Reference("0.2*sin(t)"), Reference("0")]
    o = SimulationOptions(dt=1e-3, t_final=0.5, engine="numpy", control_steps=2)
    x0 = np.array([[0.5, -0.4, 0.0, 0.0]] * 3)
    batch = simulate_joints_realistic(stacked_plant(arms), vlaw, refs, x0, o,
                                      model=TwoLinkArm(TwoLinkArmParams()))
    for i, arm in enumerate(arms):
        one = simulate_joints_realistic(arm, vlaw, refs, x0[i:i + 1], o,
                                        model=TwoLinkArm(TwoLinkArmParams()))
        np.testing.assert_allclose(batch.q[:, i], one.q[:, 0], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(batch.u[:, i], one.u[:, 0], rtol=1e-12, atol=1e-12)
    assert np.ptp(batch.q[-1, :, 1]) > 1e-4  # the plants differ


def _csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("enters", [None, "input"])
def test_each_row_is_the_run_of_its_sample(tmp_path, enters):
    """With ``disturbance_enters: input`` the torque goes through each sample's own ``B``
    (the drawn arm's), as in the run of that sample alone."""
    study = copy.deepcopy(ARM)
    if enters:
        study["disturbance_enters"] = enters
    res = run_experiment(copy.deepcopy(study), out=tmp_path / "run")
    rows = _csv(tmp_path / "run" / "robustness.csv")
    summary = _csv(tmp_path / "run" / "robustness_summary.csv")
    assert len(rows) == 4 and summary[0]["samples"] == "4"
    assert res.robustness.info["samples"] == 4
    for row in rows:
        doc = copy.deepcopy(study)
        del doc["uncertainty"]
        doc["model"] = dict(doc["plant"])  # the controllers keep the file's plant
        doc["plant"]["m2"] = float(row["plant.m2"])
        doc["initial_state"]["x1"][1] = float(row["initial_state.x1.1"])
        (one,) = run_experiment(doc, write=False).rows
        assert row["status"] == one["status"] == "ok"
        for key in ("tv", "iae", "max_abs_u", "effort_l2_samples", "iae_q2", "tv_u2"):
            assert float(row[key]) == pytest.approx(one[key], rel=1e-12), key


def test_the_drawn_values_differ_and_the_summary_counts_them(tmp_path):
    run_experiment(copy.deepcopy(ARM), out=tmp_path / "run")
    rows = _csv(tmp_path / "run" / "robustness.csv")
    m2 = [float(r["plant.m2"]) for r in rows]
    assert len(set(m2)) == 4 and all(0.8 <= v <= 1.2 for v in m2)


@pytest.mark.parametrize("vary, where", [
    ({"plant.mass": "relative(0.2)"}, "uncertainty.vary.plant.mass"),
    ({"initial_state.x1.2": "uniform(0, 1)"}, "uncertainty.vary.initial_state.x1.2"),
    ({"plant.m1": "uniform(2, 1)"}, "uncertainty.vary.plant.m1"),
])
def test_bad_vary_is_one_line_naming_the_path(vary, where):
    doc = copy.deepcopy(ARM)
    doc["uncertainty"]["vary"] = vary
    with pytest.raises(ConfigError) as info:
        load_experiment(doc)
    assert len(info.value.lines) == 1 and where in info.value.lines[0], info.value.lines


def test_ablation_conditions_and_robustness_md(tmp_path):
    doc = copy.deepcopy(ARM)
    doc["sensor"] = {"std": {"x1": 1e-3, "x2": 1e-2}, "seed": 4}
    doc["uncertainty"]["samples"] = 3
    doc["ablation"] = {"conditions": ["ideal", "sensor", "all"]}
    run_experiment(doc, out=tmp_path / "run")
    rows = _csv(tmp_path / "run" / "ablation.csv")
    assert [(r["condition"], r["samples"]) for r in rows] == [
        ("ideal", "1"), ("sensor", "3"), ("all", "3")]
    text = (tmp_path / "run" / "ROBUSTNESS.md").read_text()
    assert "| sensor | proposed | 0/3 |" in text and "|e| (euclidean) <= 0.05" in text
    ideal = copy.deepcopy(ARM)
    for key in ("uncertainty", "control", "actuator"):
        del ideal[key]
    (one,) = run_experiment(ideal, write=False).rows  # the ideal condition is the plain run
    assert float(rows[0]["median_tv"]) == pytest.approx(one["tv"], rel=1e-12)
    assert float(rows[1]["median_tv"]) != float(rows[0]["median_tv"])


def test_the_files_do_not_depend_on_the_executor(tmp_path):
    """Two controllers make two tasks, so ``process`` runs them on a pool of two workers;
    each task validates the document again there (the same floating-point operations in
    the same order: the files are equal byte for byte)."""
    doc = copy.deepcopy(ARM)
    doc["controllers"].append({"type": "polyakov", "label": "polyakov"})
    doc["simulation"]["t_final"] = 0.3
    local = run_experiment(copy.deepcopy(doc), out=tmp_path / "local", executor="local")
    pool = run_experiment(copy.deepcopy(doc), out=tmp_path / "pool", executor="process",
                          workers=2)
    assert local.robustness.info["tasks"] == 2
    assert (local.robustness.info["executor"], pool.robustness.info["workers"]) == ("local", 2)
    for name in ("robustness.csv", "robustness_summary.csv"):
        assert (tmp_path / "local" / name).read_bytes() == (tmp_path / "pool" / name).read_bytes()


def test_a_study_of_the_sensor_seed_gives_each_sample_its_drawn_seed(tmp_path):
    """``uncertainty.vary: {sensor.seed: ...}`` on n joints: whole-number draws, and sample
    k's row is the n-joint loop of that sample with its drawn seed as trajectory k (its noise
    the draw ``(seed_k, k, m, channel)``); another trajectory index gives other noise."""
    from ffntsm_cli.app.joint_runner import batch_rows_of, build_joint, run_setup

    doc = copy.deepcopy(ARM)
    doc["sensor"] = {"std": {"x1": 1e-3, "x2": 1e-2}, "seed": 4}
    doc["uncertainty"] = {"samples": 3, "seed": 8, "figures": {},
                          "vary": {"sensor.seed": "uniform(0, 1000000)"}}
    run_experiment(copy.deepcopy(doc), out=tmp_path / "run", executor="local")
    rows = _csv(tmp_path / "run" / "robustness.csv")
    seeds = [r["sensor.seed"] for r in rows]
    assert all(s == str(int(float(s))) for s in seeds) and len(set(seeds)) == 3
    del doc["uncertainty"]
    exp, _ = load_experiment(doc)
    built = build_joint(exp)
    _, options, kwargs = run_setup(exp)

    def row(seed, k):
        sensor = dataclasses.replace(kwargs["sensor"], seed=int(seed))
        tr = simulate_joints_realistic(built.plant, built.laws[0], built.references,
                                       np.array([[1.0, -0.5, 0.5, 0.0]]), options,
                                       built.disturbance, trajectories=[k],
                                       **{**kwargs, "sensor": sensor})
        (one,) = batch_rows_of(exp, built.laws[0], built.joints, tr)
        return one

    for k in range(3):
        want = row(float(seeds[k]), k)
        for key in ("tv", "iae", "max_abs_u", "tv_u2"):
            assert float(rows[k][key]) == pytest.approx(want[key], rel=1e-12), (k, key)
    assert float(rows[1]["tv"]) != pytest.approx(row(float(seeds[1]), 2)["tv"], rel=1e-9)
