"""The Python API (``import ffntsm_cli as ff``, docs/api.md): loading from a path or a mapping
with the CLI's error lines, runs in memory with the CLI's numbers, the result object."""

from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import pytest
import yaml

import ffntsm_cli as ff
from ffntsm_cli.report.tables import fmt, read_csv

from .conftest import CONFIGS, ROOT, SHORT, write
from .conftest import same_number as _same

BAD = """\
name: bad
plant: {type: inverted_pendulum}
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: p
    m2: 3
  - type: polyakov
    label: q
    alpha1: -1
simulation: {dt: 0.001, t_final: 1, bogus: 2}
"""


@pytest.fixture(scope="module")
def compare():
    """The paper's comparison, run in memory."""
    return ff.run(CONFIGS / "sip_compare.yaml")


def test_in_memory_table2_equals_the_committed_metrics(compare):
    """The same numbers as the CLI run that wrote results/sip_compare (1e-9 relative, the
    reproduction test's rule: the committed files come from another machine's run)."""
    committed = read_csv(ROOT / "results" / "sip_compare" / "metrics.csv")
    assert compare.run_dir is None and compare.ok
    assert [r["label"] for r in committed] == compare.labels
    for old, new in zip(committed, compare.metrics, strict=True):
        for col, text in old.items():
            assert _same(fmt(new[col]), text), (old["label"], col, new[col], text)


def test_run_in_memory_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = write(tmp_path, SHORT, "short.yaml")
    result = ff.run(cfg)
    assert result.run_dir is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.yaml"]
    written = ff.run(cfg, out=tmp_path / "r")
    assert written.run_dir == tmp_path / "r"
    rows = read_csv(tmp_path / "r" / "metrics.csv")
    assert [[fmt(r[c]) for c in row] for r, row in zip(result.metrics, rows, strict=True)] == \
        [list(row.values()) for row in rows]


def test_load_errors_are_the_lines_the_cli_prints(tmp_path):
    cfg = write(tmp_path, BAD)
    with pytest.raises(ff.ConfigError) as info:
        ff.load(cfg)
    cli = subprocess.run([sys.executable, "-m", "ffntsm_cli", "validate", str(cfg)],
                         capture_output=True, text=True)
    assert cli.returncode == 1
    printed = [line.removeprefix("error: ").removeprefix("  ") for line in
               cli.stderr.splitlines()]
    assert info.value.lines == printed
    assert len(printed) == 4 and ff.validate(cfg) == printed


def test_a_mapping_gives_the_same_errors_named_dict(tmp_path):
    file_lines = ff.validate(write(tmp_path, BAD))
    dict_lines = ff.validate(yaml.safe_load(BAD))
    strip = [line.split(" ", 1)[1] for line in file_lines[:-1]]
    assert dict_lines[:-1] == [f"<dict> {rest}" for rest in strip]
    assert dict_lines[-1] == "(3 errors in <dict>)"


def test_a_mapping_with_overrides_loads_and_is_not_modified():
    doc = yaml.safe_load(SHORT)
    before = yaml.safe_dump(doc)
    exp = ff.load(doc, ["controllers.0.alpha1=2.5", "simulation.t_final=0.25"])
    assert exp.controllers[0].alpha1 == 2.5 and exp.controllers[0].source == "user"
    assert exp.simulation.t_final == 0.25
    assert yaml.safe_dump(doc) == before
    again = ff.load(exp)  # a loaded experiment loads back to itself
    assert again == exp


def test_override_errors_name_the_override():
    lines = ff.validate(yaml.safe_load(SHORT), ["controllers.0.m2=3"])
    assert lines == ["command line --set controllers.0.m2=3: controllers[0].m2 = 3: must "
                     "satisfy 1/2 < m2 < 1 (Theorem 2)"]


def test_not_an_experiment_is_a_type_error():
    with pytest.raises(TypeError, match="YAML path, a mapping"):
        ff.load(42)


def test_responses_are_named_1d_arrays_with_the_error_identities(compare):
    r = compare.trajectories["proposed"]
    assert r.signals == ("t", "x1", "x2", "x1d", "e1", "e2", "s", "u")
    n = len(r.t)
    assert all(r[name].shape == (n,) for name in r.signals)
    assert r.e1 is r["e1"]
    # eq. (31): e1 = x1 - x1d (the engine subtracts the same doubles: equal to one rounding)
    np.testing.assert_allclose(r.e1, r.x1 - r.x1d, rtol=0, atol=4 * np.finfo(float).eps)
    np.testing.assert_allclose(r.x1d, np.sin(0.5 * np.pi * r.t), rtol=0, atol=1e-15)
    with pytest.raises(AttributeError, match="signals: t, x1"):
        r.x3  # noqa: B018


def test_to_pandas_metrics_and_trajectories(compare):
    pd = pytest.importorskip("pandas")
    table = compare.to_pandas()
    assert list(table.index) == compare.labels
    assert table.loc["li", "t_max"] == compare.metrics[3]["t_max"]
    long = compare.to_pandas("trajectories")
    n = len(compare.trajectories["proposed"].t)
    assert len(long) == 4 * n and list(long.columns[:2]) == ["label", "t"]
    one = compare.trajectories["zuo"].to_pandas()
    assert isinstance(one.index, pd.Index) and one.index.name == "t"
    np.testing.assert_array_equal(one["u"].to_numpy(), compare.trajectories["zuo"].u)
    with pytest.raises(ValueError,
                       match="'robustness', 'robustness_summary' or 'robustness_envelope'"):
        compare.to_pandas("tables")


@pytest.mark.parametrize("name", ["table2", "table3"])
def test_paper_tables_are_the_committed_csv(compare, name):
    """to_pandas("table2"/"table3") holds table2.csv/table3.csv cell for cell (ours to the
    reproduction test's 1e-9 relative, the paper's values exactly)."""
    pytest.importorskip("pandas")
    table = compare.to_pandas(name)
    with open(ROOT / "results" / "sip_compare" / f"{name}.csv", newline="") as fh:
        committed = list(csv.DictReader(fh))
    assert list(table.index) == [r["label"] for r in committed]
    assert list(table.columns) == [c for c in committed[0] if c != "label"]
    for old in committed:
        for col, text in old.items():
            if col != "label":
                assert _same(fmt(table.loc[old["label"], col]), text), (old["label"], col)
    assert table.loc["polyakov", "paper_convergence_time" if name == "table2" else "paper_tv"] \
        == (2.11 if name == "table2" else 8095.13)


def test_paper_tables_need_simulation2():
    pytest.importorskip("pandas")
    result = ff.run(yaml.safe_load(SHORT))
    assert result.experiment.paper is None
    with pytest.raises(ValueError, match="needs paper: simulation2 .this experiment has "
                                         "paper: null"):
        result.to_pandas("table2")


def test_to_pandas_without_pandas_says_what_to_install(compare, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'ffntsm_cli\[pandas\]'"):
        compare.to_pandas()
    with pytest.raises(ModuleNotFoundError, match="Response.to_pandas"):
        compare.trajectories["li"].to_pandas()


def test_plot_builds_the_report_figure_or_draws_on_an_axes(compare):
    from matplotlib.figure import Figure

    fig = compare.plot("control")
    assert sum(ax.get_visible() for ax in fig.axes) == 4
    ax = Figure().subplots()
    assert compare.plot("tracking_error", ax=ax, labels=["proposed", "li"]) is ax
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == ["proposed", "li"]
    # the report's line (min/max decimated per pixel column): li's own samples, in order,
    # with its first, last, smallest and largest value
    e1, t = compare.trajectories["li"].e1, compare.trajectories["li"].t
    x, y = lines[1].get_xdata(), lines[1].get_ydata()
    idx = np.searchsorted(t, x)
    np.testing.assert_array_equal(t[idx], x)
    np.testing.assert_array_equal(e1[idx], y)
    assert np.all(np.diff(idx) > 0)
    assert (y[0], y[-1], y.min(), y.max()) == (e1[0], e1[-1], e1.min(), e1.max())
    with pytest.raises(ValueError, match="unknown plot kind"):
        compare.plot("bode")
    with pytest.raises(ValueError, match="no controller labelled 'x'"):
        compare.plot("states", labels=["x"])


def test_simulate_one_open_loop_double_integrator_is_the_straight_line():
    """u = 0, d = 0: x1 = x1(0) + x2(0) t exactly in exact arithmetic; RK4 integrates the
    polynomial exactly, so only the rounding of 1000 steps remains."""
    res = ff.simulate_one({"type": "open_loop", "label": "free"}, {"type": "double_integrator"},
                      x0=(1.0, 0.5), dt=0.001, t_final=1.0)
    r = res.trajectories["free"]
    np.testing.assert_allclose(r.x1, 1.0 + 0.5 * r.t, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r.x2, np.full_like(r.t, 0.5))
    assert res.metrics[0]["status"] == "ok" and res.run_dir is None


def test_simulate_one_raises_the_fault_naming_controller_and_time():
    """The pendulum falls out of its valid region within a second: the horizon is 1 s (it was
    2 s), below the engine's ``KERNEL_MIN_WORK``, so the numpy loop runs it and no kernel of
    the open loop on the pendulum is compiled for this test alone (issue 15). The compiled
    path's fault of the pendulum leaving its region, raised with its time, is
    test_kernels.py's test_streaming_reports_each_failed_trajectory[kernel]."""
    with pytest.raises(ff.SimulationError) as info:
        ff.simulate_one({"type": "open_loop", "label": "falls"}, {"type": "inverted_pendulum"},
                    x0=(1.4, 2.0), dt=0.001, t_final=1.0)
    assert info.value.controller == "falls" and 0 < info.value.t < 1.0
    assert "controller 'falls'" in str(info.value)


def test_bound_is_the_metrics_t_max_and_the_closed_form(compare):
    entries = yaml.safe_load((CONFIGS / "sip_compare.yaml").read_text())["controllers"]
    for entry, row in zip(entries, compare.metrics, strict=True):
        assert ff.bound(entry).t_max == row["t_max"]
    # Polyakov's: 2/sqrt(alpha2) + 2/sqrt(beta2) + 2 sqrt(2) (1/sqrt(alpha1) + 1/sqrt(beta1))
    # = 1 + 1 + 1 + 1 at (8, 8, 4, 4) (a few roundings of sqrt and sums)
    b = ff.bound({"type": "polyakov", "alpha1": 8, "beta1": 8, "alpha2": 4, "beta2": 4})
    assert b.t_max == pytest.approx(4.0, rel=8 * np.finfo(float).eps)
    assert b.parts["reaching"] == 2.0
    assert ff.bound({"type": "open_loop"}) is None
    with pytest.raises(ff.ConfigError, match=r"<dict> controllers\[0\]\.m2 = 3"):
        ff.bound({"type": "proposed", "m2": 3})


def test_every_public_name_resolves_and_import_stays_cheap():
    for name in ff.__all__:
        assert getattr(ff, name) is not None, name
    assert set(ff.__all__) <= set(dir(ff))
    code = ("import sys, ffntsm_cli; print(sorted(m for m in sys.modules "
            "if m.startswith(('ffntsm_cli', 'numpy', 'pydantic', 'yaml'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    # the finder of the flat layout's names (stdlib only) is all that loads with the package
    assert out.stdout.strip() == "['ffntsm_cli', 'ffntsm_cli._moved']", out.stderr
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        ff.nope  # noqa: B018


def test_the_flat_layouts_module_names_still_import_with_a_warning():
    """A plugin written against 0.1's flat layout imports ``ffntsm_cli.controllers.base``;
    it gets the same module object as the new path, and a DeprecationWarning naming it."""
    import importlib

    from ffntsm_cli import _moved
    from ffntsm_cli.model.controllers import base as new

    assert _moved.new_name("ffntsm_cli.report.tables") is None
    for old, target in _moved.MOVED.items():
        full = "ffntsm_cli." + old
        sys.modules.pop(full, None)
        with pytest.warns(DeprecationWarning, match=f"{full} moved to ffntsm_cli.{target}"):
            module = importlib.import_module(full)
        assert module is importlib.import_module("ffntsm_cli." + target)
    sys.modules.pop("ffntsm_cli.controllers.base", None)
    with pytest.warns(DeprecationWarning):
        old = importlib.import_module("ffntsm_cli.controllers.base")
    assert old.Controller is new.Controller


def test_a_response_carries_the_applied_input_and_the_controllers_state():
    doc = yaml.safe_load(SHORT)
    doc.update(plant={"type": "double_integrator"}, reference="0", disturbance="0")
    doc["controllers"] = [{"type": "super_twisting", "label": "st"}]
    doc["simulation"] = {"dt": 0.001, "t_final": 0.5}
    doc["actuator"] = {"limit": 5.0}
    r = ff.run(doc).trajectories["st"]
    assert r.signals[:8] == ("t", "x1", "x2", "x1d", "e1", "e2", "s", "u")
    assert set(r.signals[8:]) == {"u_applied", "v"}
    assert np.max(np.abs(r.u_applied)) <= 5.0 < np.max(np.abs(r.u))  # the limit acted
    assert np.array_equal(r.u_applied, np.clip(r.u, -5.0, 5.0))
    # the integral state: v(0) = 0 and v' = -k2 sign(s), held with u over each step
    from ffntsm_cli.model.controllers.super_twisting import SuperTwistingParams

    k2 = SuperTwistingParams.model_fields["k2"].default  # the default gain the run used
    assert r.v[0] == 0.0
    assert np.allclose(np.diff(r.v), -k2 * 0.001 * np.sign(r.s[:-1]), rtol=0, atol=1e-12)
