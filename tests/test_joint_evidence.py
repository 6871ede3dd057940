"""The fixed-time evidence on n joints (issue 13): the sample, the settling time, the table.

Truths used: the sample's definition (|x0| = r, every state in the valid region, the redraws
counted, the same seed the same sample, directions uniform on the sphere: the mean of u near 0
and of u_i^2 near 1/(2n)); the settling time as the first sample of the record in the band,
found here by a plain loop over a single run of each state; ``holds`` from its definition.
"""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from ffntsm_cli.app.joint_evidence import initial_states, settling
from ffntsm_cli.app.joint_runner import build_joint
from ffntsm_cli.cli.main import app
from ffntsm_cli.config import load_experiment
from ffntsm_cli.config.models import EvidenceConfig
from ffntsm_cli.engine.joint_kernels import simulate_joints_compiled
from ffntsm_cli.model import registry
from ffntsm_cli.model.errors import ConfigError

from .test_joint_runs import ARM


def _csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _quadrotor():
    model = registry.config_model(registry.PLANTS, "quadrotor_attitude")
    return registry.create(registry.PLANTS, model.model_validate({"type": "quadrotor_attitude"}))


def test_the_sample_lies_on_spheres_of_radius_r_inside_the_valid_region():
    quad = _quadrotor()
    cfg = EvidenceConfig(n=4000, r_min=0.1, r_max=4.0, seed=3)
    r, x0, redrawn = initial_states(cfg, quad)
    assert x0.shape == (4000, 6) and r.shape == (4000,)
    assert np.allclose(np.linalg.norm(x0, axis=1), r, rtol=1e-13, atol=0)
    assert np.all(np.abs(x0[:, 1]) < math.pi / 2)  # pitch
    assert redrawn > 0  # r up to 4 puts some pitches beyond pi/2
    assert r.min() >= 0.1 and r.max() <= 4.0
    u = x0 / r[:, None]
    assert np.abs(u[:, [0, 2, 3, 4, 5]].mean(axis=0)).max() < 0.05
    again = initial_states(cfg, quad)
    assert np.array_equal(again[1], x0) and again[2] == redrawn


def test_a_region_that_holds_too_few_draws_is_one_line():
    quad = _quadrotor()
    with pytest.raises(ConfigError) as info:
        initial_states(EvidenceConfig(n=1000, r_min=1e5, r_max=1e6), quad)
    assert len(info.value.lines) == 1 and "lower evidence.r_max" in info.value.lines[0]


class _Record:
    def __init__(self, t, e1, e2):
        self.t, self.e1, self.e2 = t, e1, e2


def test_settling_is_the_first_sample_with_every_joint_in_the_band():
    t = np.arange(6) * 0.5
    e1 = np.zeros((6, 2, 2))
    e2 = np.zeros((6, 2, 2))
    e1[:3, 0, 0] = 1.0         # trajectory 0: joint 0 enters at t = 1.5
    e2[:4, 0, 1] = 1.0         # joint 1's rate at t = 2.0: the later one counts
    e1[:, 1, 1] = [1, 0.2, 1, 0.2, 0.2, 0.2]  # trajectory 1: never in, at best twice the band
    cfg = EvidenceConfig(threshold=0.1, threshold2=0.1)
    ts, closest = settling(_Record(t, e1, e2), cfg)
    assert ts[0] == 2.0 and math.isnan(ts[1])
    assert closest[0] == 0.0 and closest[1] == pytest.approx(2.0)
    e1[1, 1, 1] = 0.05  # in at t = 0.5, out again after: the first entry counts
    ts, _ = settling(_Record(t, e1, e2), cfg)
    assert ts[1] == 0.5


@pytest.fixture(scope="module")
def evidence_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("armev")
    # ARM's own disturbance (|d_i| <= 0.7 + 0.1 |q1'|): the kernels of tests/test_joint_runs.py,
    # not two more compiled for this module alone (issue 15)
    doc = {**ARM, "reference": ["0", "0"],
           "evidence": {"n": 6, "r_min": 0.05, "r_max": 1.5, "seed": 1, "threshold": 0.02,
                        "threshold2": 0.05, "t_max": 3.0}}
    cfg = d / "arm.yaml"
    cfg.write_text(yaml.safe_dump(doc), encoding="utf-8")
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(d / "run")])
    return res, cfg, d / "run"


def test_an_arm_evidence_run_writes_its_files(evidence_run):
    res, _, run = evidence_run
    assert res.exit_code == 0, res.output
    for name in ("evidence.csv", "EVIDENCE.md", "settling_vs_x0.png", "metrics.csv"):
        assert (run / name).exists(), name
    text = (run / "EVIDENCE.md").read_text()
    assert "no adaptive integrator" in text and "rk4" in text


def test_the_worst_settling_time_is_that_of_single_runs(evidence_run):
    _, cfg, run = evidence_run
    experiment, _ = load_experiment(cfg)
    built = build_joint(experiment)
    ev = experiment.evidence
    r, x0, _ = initial_states(ev, built.plant)
    options = replace(experiment.simulation.options(), t_final=ev.t_max)
    rows = {row["label"]: row for row in _csv(run / "evidence.csv")}
    for vlaw in built.laws:
        times = []
        for x in x0:  # one state at a time, the band scanned sample by sample
            tr = simulate_joints_compiled(built.plant, vlaw, built.references, x, options,
                                          built.disturbance)
            hit = math.nan
            for k in range(len(tr.t)):
                if (np.all(np.abs(tr.e1[k, 0]) <= ev.threshold)
                        and np.all(np.abs(tr.e2[k, 0]) <= ev.threshold2)):
                    hit = tr.t[k]
                    break
            times.append(hit)
        row = rows[vlaw.label]
        settled = [v for v in times if not math.isnan(v)]
        assert int(row["settled"]) == len(settled) and int(row["n"]) == len(x0)
        assert float(row["worst_time"]) == max(settled)
        i = times.index(max(settled))
        assert float(row["worst_r"]) == r[i]
        t_max = float(row["t_max"])
        assert row["holds"] == str(len(settled) == len(x0) and max(settled) <= t_max).lower()
