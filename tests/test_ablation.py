"""The ``ablation:`` section (issue 12): one comparison per set of non-idealities.

Independent truths: the ``ideal`` condition is the file without its non-ideal sections, run on
its own; a condition that keeps only ``uncertainty`` is the study of that file; the condition
that keeps every section is the file's own study; medians, claims and the page are checked
against hand-made rows.
"""

import copy
import math

import pytest
import yaml

from ffntsm_cli.app.ablation import _median, claims, condition_doc
from ffntsm_cli.app.robustness import plan_study, run_study
from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.config import load_experiment
from ffntsm_cli.model.errors import ConfigError
from ffntsm_cli.report.tables import read_csv

from .conftest import ROOT

BASE = yaml.safe_load((ROOT / "configs" / "sip_robustness.yaml").read_text())


def _small(**changes) -> dict:
    doc = copy.deepcopy(BASE)
    doc["name"] = "ablation_test"
    doc["controllers"] = [c for c in doc["controllers"] if c["label"] in ("proposed", "li")]
    doc["simulation"]["t_final"] = 2.0
    doc["metrics"]["window"] = [0, 2]
    doc["uncertainty"]["samples"] = 4
    doc["output"]["figures"] = {}
    doc.update(changes)
    return doc


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ablation") / "run"
    return run_experiment(_small(), out=out, executor="local"), out


def test_the_default_conditions_are_ideal_each_section_alone_and_all():
    doc = _small()
    del doc["ablation"]["conditions"]
    experiment, data = load_experiment(doc)
    from ffntsm_cli.config.ablation import conditions_of

    fields = {n: getattr(experiment, n) for n in type(experiment).model_fields}
    assert conditions_of(experiment.ablation, fields) == [
        "ideal", "uncertainty", "sensor", "control", "actuator", "all"]


def test_a_condition_keeps_exactly_its_sections():
    doc = condition_doc(_small(), ["sensor"])
    assert "sensor" in doc and not {"uncertainty", "control", "actuator", "ablation"} & set(doc)
    assert condition_doc(_small(), [])["plant"] == BASE["plant"]


def test_the_ideal_condition_is_the_file_without_its_non_ideal_sections(small_run):
    result, _ = small_run
    ideal = {r["label"]: r for r in result.ablation.rows if r["condition"] == "ideal"}
    plain = run_experiment(condition_doc(_small(), []), write=False)
    # the same loop; the condition's metrics are accumulated while it runs (no record), the
    # plain run's computed from its record: sums in another order, equal to rounding
    for row in plain.rows:
        got = ideal[row["label"]]
        assert got["median_convergence_time"] == pytest.approx(row["convergence_time"], rel=1e-12)
        assert got["median_tv"] == pytest.approx(row["tv"], rel=1e-12)
        assert ideal[row["label"]]["samples"] == 1


def test_the_uncertainty_condition_is_the_study_of_that_file_alone(small_run):
    result, _ = small_run
    doc = condition_doc(_small(), ["uncertainty"])
    experiment, data = load_experiment(doc)
    study = run_study(plan_study(experiment, data), experiment, "local")
    got = [r for r in result.ablation.rows if r["condition"] == "uncertainty"]
    for row in got:
        times = [r["convergence_time"] for r in study.rows if r["label"] == row["label"]]
        assert row["median_convergence_time"] == _median(times)
        assert row["samples"] == 4


def test_the_all_condition_reuses_the_files_own_study(small_run):
    result, _ = small_run
    study = result.robustness
    for row in (r for r in result.ablation.rows if r["condition"] == "all"):
        mine = [r["tv"] for r in study.rows if r["label"] == row["label"]]
        assert row["median_tv"] == _median(mine)


def test_sensor_noise_alone_is_sampled_as_realisations_of_the_noise(small_run):
    result, _ = small_run
    assert result.ablation.samples["sensor"] == 4
    assert result.ablation.samples["control"] == 1  # no randomness: one run
    assert result.ablation.samples["actuator"] == 1


def test_the_files_match_the_rows_and_the_page_quotes_them(small_run):
    result, out = small_run
    rows = read_csv(out / "ablation.csv")
    assert len(rows) == len(result.ablation.rows) == 6 * 2
    page = (out / "ROBUSTNESS.md").read_text()
    for r in rows:
        t = float(r["median_convergence_time"])
        cell = "never" if math.isinf(t) else f"{t:.4g} s"
        assert f"| {r['condition']} | {r['label']} |" in page and cell in page
    assert (out / "ablation_claims.csv").is_file() and "Survives under" in page


def test_a_median_counts_missing_values_as_infinitely_bad():
    assert _median([1.0, 2.0, math.nan]) == 2.0
    assert _median([1.0, math.nan, math.nan]) == math.inf
    assert _median([3.0, 1.0, 2.0, 4.0]) == 2.5


def test_a_claim_holds_only_when_the_proposed_median_is_finite_and_strictly_smallest():
    def row(label, ctrl, t, tv, eff):
        return {"condition": "c", "label": label, "controller": ctrl,
                "median_convergence_time": t, "median_tv": tv, "median_effort": eff}

    out = {c["claim"]: c for c in claims([row("p", "proposed", 1.0, 5.0, math.inf),
                                          row("q", "li", 2.0, 5.0, 3.0)], ["c"])}
    assert out["fastest"]["holds"] and out["fastest"]["best_other_label"] == "q"
    assert not out["smallest_tv"]["holds"]  # a tie is not smaller
    assert not out["least_effort"]["holds"]  # an infinite median never wins
    assert claims([row("q", "li", 2.0, 5.0, 3.0)], ["c"]) == []  # no proposed controller


@pytest.mark.parametrize("ablation, expect", [
    ({"conditions": ["noise"]}, "unknown condition 'noise'"),
    ({"conditions": ["ideal", "ideal"]}, "a condition is named twice"),
    ({"conditions": [["sensor", "all"]]}, "unknown condition 'all'"),
    ({"samples": 0}, "ablation.samples"),
])
def test_bad_ablations_are_one_line_naming_the_field(ablation, expect):
    with pytest.raises(ConfigError) as err:
        load_experiment(_small(ablation=ablation))
    text = "\n".join(err.value.lines)
    assert expect in text and "ablation" in text


def test_a_condition_naming_an_absent_section_is_refused():
    doc = _small(ablation={"conditions": ["ideal", "model"]})
    with pytest.raises(ConfigError) as err:
        load_experiment(doc)
    assert "ablation.conditions[1]" in "\n".join(err.value.lines)
    assert "'model' is not a section of this file" in "\n".join(err.value.lines)
    bare = _small(ablation={})
    for key in ("uncertainty", "sensor", "control", "actuator"):
        del bare[key]
    with pytest.raises(ConfigError, match="no non-ideal section"):
        load_experiment(bare)


@pytest.mark.parametrize("sensor, says", [
    ({"noise": "gaussian", "std": [0.001, 0.01]},
     "gaussian noise, std 0.001 rad on x1 and 0.01 rad/s on x2, quantization 0 / 0"),
    ({"std": [0.001, 0.0], "measured": ["x1"], "estimator": {"type": "levant", "L": 20}},
     "(x2 estimated from the measured x1 by the levant estimator)"),
    ({"std": [0.001, 0.01], "bandwidth": [20, 20]}, "quantization 0 / 0"),
])
def test_the_page_describes_the_sensor_the_file_has(sensor, says):
    """ROBUSTNESS.md's line on the sensor: the estimated x2 from ``sensor.measured`` (it
    once read the noise's time constant as that flag)."""
    from ffntsm_cli.report.ablation_doc import describe_sections

    exp, _ = load_experiment(ROOT / "configs" / "sip_robustness.yaml")
    exp = exp.model_copy(update={"sensor": type(exp.sensor).model_validate(sensor)})
    line = describe_sections(exp)["sensor"]
    assert says in line
    assert ("estimated" in line) == ("measured" in sensor)
