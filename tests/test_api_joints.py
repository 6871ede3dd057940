"""The Python API on a plant of n > 1 joints (``ffntsm_cli.run`` of an arm, issue 13): the
Result holds what the run directory's files hold, from the same record.

Truth used: the files ``ffntsm_cli.run(..., out=...)`` wrote (``timeseries/<label>.csv`` to
the last digit, as ``repr`` round-trips a float; ``metrics.csv``, ``table2.csv``,
``table3.csv``), and the identity ``e1_<j> = <j> - <j>_d`` of the record.
"""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest

import ffntsm_cli as ff
from ffntsm_cli.report.tables import read_csv

from .test_joint_runs import ARM

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    out = tmp_path_factory.mktemp("api_arm") / "run"
    return ff.run(ARM, out=out), out


def _equal(value, text: str) -> bool:
    if isinstance(value, str) or value is None:
        return (value or "") == text
    f = float(value)
    return math.isnan(float(text)) if math.isnan(f) else f == pytest.approx(float(text),
                                                                            rel=1e-12)


def test_the_signals_are_the_time_series_columns(arm):
    result, out = arm
    assert result.joints == ("q1", "q2") and result.ok
    for label, resp in result.trajectories.items():
        rows = read_csv(out / "timeseries" / f"{label}.csv")
        assert resp.signals == tuple(rows[0])
        assert resp.joints == ("q1", "q2")
        for name in resp.signals:
            got = resp[name]
            assert got.shape == (len(rows),)
            assert np.array_equal(got, [float(r[name]) for r in rows]), (label, name)
        for j in resp.joints:  # the tracking error is the state minus its reference
            assert np.array_equal(resp[f"e1_{j}"], resp[j] - resp[f"{j}_d"])
        assert resp.dt == pytest.approx(ARM["simulation"]["dt"], rel=1e-12)
        assert resp.info["engine"] in ("kernel", "numpy")


def test_the_metrics_and_tables_are_the_files(arm):
    result, out = arm
    want = read_csv(out / "metrics.csv")
    assert [r["label"] for r in result.metrics] == [r["label"] for r in want]
    for got, row in zip(result.metrics, want, strict=True):
        assert list(got) == list(row)  # every column of the file, in its order
        for c, text in row.items():
            assert _equal(got[c], text), (c, got[c], text)
    pd = pytest.importorskip("pandas")
    for what, index in (("table2", ["label", "joint"]), ("table3", ["label", "input"])):
        frame = result.to_pandas(what)
        assert isinstance(frame, pd.DataFrame) and list(frame.index.names) == index
        rows = read_csv(out / f"{what}.csv")
        assert len(frame) == len(rows)
        for (key, got), row in zip(frame.iterrows(), rows, strict=True):
            assert list(key) == [row[k] for k in index]
            for c, value in got.items():
                assert _equal(value, row[c]), (what, c, value, row[c])
    metrics = result.to_pandas("metrics")
    assert metrics.loc["proposed", "convergence_time_q2"] == result.metrics[0][
        "convergence_time_q2"]
    long = result.to_pandas("trajectories")
    assert set(long["label"]) == set(result.trajectories)
    assert "e1_q2" in long.columns and "u2" in long.columns


def test_plot_draws_the_report_figure_or_one_joint_on_an_axes(arm):
    result, _ = arm
    fig = result.plot("tracking_error")
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 3  # q1, q2 and |e|
    states = result.plot("states")
    assert len([ax for ax in states.axes if ax.get_visible()]) == 2 * 2  # joint x controller
    from matplotlib.figure import Figure

    ax = Figure().subplots()
    assert result.plot("tracking_error", ax, joint="q2") is ax
    lines = ax.get_lines()
    assert len(lines) == len(result.trajectories)
    resp = result.trajectories["proposed"]
    drawn = lines[0].get_ydata()  # drawn decimated: every drawn value is a recorded one
    assert np.isin(drawn, resp["e1_q2"]).all()
    assert np.max(np.abs(drawn)) == np.max(np.abs(resp["e1_q2"]))
    assert len({line.get_linestyle() for line in lines}) == len(lines)  # told apart
    ax1 = Figure().subplots()
    result.plot("control", ax1, joint=1)
    assert len(ax1.get_lines()) >= len(result.trajectories)


@pytest.mark.parametrize("joint, says", [
    (None, "this plant has 2 joints (q1, q2): give joint="),
    ("q3", "unknown joint 'q3' (joints: q1, q2, or an index from 0 to 1)"),
    (2, "unknown joint 2"),
])
def test_plot_on_an_axes_needs_a_known_joint(arm, joint, says):
    from matplotlib.figure import Figure

    with pytest.raises(ValueError, match=says.replace("(", r"\(").replace(")", r"\)")):
        arm[0].plot("phase", Figure().subplots(), joint=joint)


def test_export_of_an_n_joint_run_has_the_time_series_columns(arm):
    """``ffntsm export`` of the run directory: the .mat struct of each controller holds the
    time series' columns, and the LaTeX table the metrics rows."""
    from scipy.io import loadmat
    from typer.testing import CliRunner

    from ffntsm_cli.cli.main import app

    result, out = arm
    for fmt in ("mat", "latex"):
        res = CliRunner().invoke(app, ["export", str(out), "--format", fmt])
        assert res.exit_code == 0, res.output
    mat = loadmat(out / "export" / "timeseries.mat")
    for label, resp in result.trajectories.items():
        struct = mat[label]
        assert struct.dtype.names == resp.signals
        for name in resp.signals:
            assert np.array_equal(struct[name][0, 0].ravel(), resp[name]), (label, name)
    tex = (out / "export" / "metrics.tex").read_text()
    assert all(f"\n{label} & ok &" in tex for label in result.labels)
