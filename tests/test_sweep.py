"""Sweeps: the spec grammar, points validated like --set, batches equal to separate runs,
seeded random sweeps, failing trajectories, the files and the command line."""

import json
import math
import os
import signal
import subprocess
import sys
import tracemalloc

import pytest
import yaml
from typer.testing import CliRunner

from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.app.sweep import MAX_CHUNK, TASK_STEPS, chunk_size_for, run_sweep
from ffntsm_cli.cli.main import app
from ffntsm_cli.config import load_experiment
from ffntsm_cli.config.models import SimulationConfig
from ffntsm_cli.config.sweep_grammar import expand, parse_axis
from ffntsm_cli.model.errors import ConfigError
from ffntsm_cli.model.metrics import METRIC_COLUMNS, TEXT_COLUMNS
from ffntsm_cli.report.tables import fmt, read_csv

from .conftest import CONFIGS, SHORT, write
from .processes import DEADLINE, lines, started

runner = CliRunner()

#: Two controllers, 1 s at 5 ms (the proposed one converges, Li's does not yet).
TWO = """\
name: two
plant: {type: inverted_pendulum}
reference: "0"
disturbance: "0.5*sin(2*t)"
initial_state: {x1: 0.5, x2: 0.0}
controllers:
  - type: proposed
    label: proposed
  - type: li
    label: li
simulation: {dt: 0.005, t_final: 1.0}
metrics: {threshold: 0.05}
"""

#: A controller far too weak for the pendulum: large initial rates leave |x1| < pi/2.
WEAK = SHORT.replace("x1: 1.0, x2: 0.5", "x1: 0.1, x2: 0.0").replace(
    "label: proposed", "label: weak\n    k: 0.01\n    alpha2: 0.01\n    beta2: 0.01").replace(
    "t_final: 0.5", "t_final: 0.4")


def _cells(row: dict) -> list[str]:
    return [fmt(row.get(c)) for c in METRIC_COLUMNS]


def _assert_same_metrics(got: dict, want: dict, rel: float = 1e-12) -> None:
    """Two metrics rows (as read from the csv files) agree: text exactly, numbers to ``rel``
    relative. A sweep accumulates its metrics while running, ``ffntsm run`` computes them
    from the record with numpy's pairwise sums: the same terms, added in another order."""
    for c, a, b in zip(METRIC_COLUMNS, _cells(got), _cells(want), strict=True):
        if c in TEXT_COLUMNS or a == b:
            assert a == b, (c, a, b)
        else:
            assert float(a) == pytest.approx(float(b), rel=rel, abs=0.0), (c, a, b)


# --------------------------------------------------------------------------------------------
# the spec grammar


@pytest.mark.parametrize("spec, values", [
    ([0.1, 0.5, 1], (0.1, 0.5, 1)),
    (2.5, (2.5,)),
    ("linspace(0.5, 3, 6)", (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)),
    ("logspace(-1, 1, 3)", (0.1, 1.0, 10.0)),
    ("[1, -2.5, 3e-3]", (1, -2.5, 3e-3)),
    ("['sign', 'smooth']", ("sign", "smooth")),
    (["sign", "smooth"], ("sign", "smooth")),
    ("-4", (-4,)),
])
def test_axis_values(spec, values):
    axis = parse_axis("controllers.0.alpha1", spec)
    assert axis.path == ("controllers", 0, "alpha1") and axis.draw is None
    assert axis.values == pytest.approx(values) if isinstance(values[0], float) else (
        axis.values == values)


def test_random_draw_bounds():
    a = parse_axis("x", "loguniform(1e-3, 10)")
    assert (a.draw, a.low, a.high) == ("loguniform", 1e-3, 10.0)
    assert parse_axis("initial_state.x1", "uniform(-1, 1)").initial


@pytest.mark.parametrize("spec, message", [
    ("linspace(0.5, 3)", "linspace takes (start, stop, n), got 2"),
    ("linspace(0, 1, 2.5)", "n must be a whole number"),
    ("linspace(0, 1, 10000000)", "n must be a whole number from 1 to 1000000"),
    ("foo(1)", "unknown function 'foo'"),
    ("__import__('os').system('x')", "unknown function"),
    ("os.system", "attribute is not allowed"),
    ("linspace(a, 1, 3)", "the bounds must be numbers"),
    ("linspace(0, 1, n=3)", "positional arguments only"),
    ("uniform(2, 1)", "needs low < high"),
    ("loguniform(0, 1)", "needs 0 < low < high"),
    ("sign", "unknown name 'sign'"),
    ("[1, x]", "list items must be numbers or quoted strings"),
    ("[]", "the list is empty"),
    ("[1, 2", "not a valid spec"),
    ("1/3", "binop is not allowed"),
    ([], "the list is empty"),
    ([{"a": 1}], "list items must be numbers"),
    (True, "expected a list"),
    (float("nan"), "finite"),
])
def test_bad_specs_are_refused(spec, message):
    with pytest.raises(ValueError, match=None) as info:
        parse_axis("controllers.0.alpha1", spec)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_bad_paths_are_refused():
    for key, message in (("controllers..x", "empty field path"), ("", "empty field path"),
                         ("sweep.mode", "cannot be swept")):
        with pytest.raises(ValueError, match=message):
            parse_axis(key, [1])


def test_expand_grid_zip_random():
    a, b = parse_axis("a", [1, 2]), parse_axis("b", [10, 20, 30])
    assert expand([a, b], "grid") == [(1, 10), (1, 20), (1, 30), (2, 10), (2, 20), (2, 30)]
    c = parse_axis("c", [5, 6])
    assert expand([a, c], "zip") == [(1, 5), (2, 6)]
    u, d = parse_axis("u", "uniform(0, 1)"), parse_axis("d", "loguniform(1e-2, 1e2)")
    first = expand([u, d, b], "random", samples=50, seed=7)
    assert first == expand([u, d, b], "random", samples=50, seed=7)
    assert first != expand([u, d, b], "random", samples=50, seed=8)
    assert all(0 <= p[0] < 1 and 1e-2 <= p[1] <= 1e2 and p[2] in (10, 20, 30) for p in first)


# --------------------------------------------------------------------------------------------
# a sweep is the same as separate `ffntsm run --set` calls


@pytest.mark.parametrize("over, sampled", [
    ("controllers.0.alpha1=linspace(0.5, 3, 6)", (0, 3, 5)),   # parameter: one task per point
    ("initial_state.x1=linspace(-1.2, 1.2, 9)", (1, 4, 8)),    # initial states: one batch
])
def test_sweep_equals_separate_runs(tmp_path, over, sampled):
    cfg = write(tmp_path, TWO)
    res = run_sweep(cfg, over=[over], out=tmp_path / "s", executor="local", plot=False)
    key = over.split("=")[0]
    rows = read_csv(tmp_path / "s" / "sweep.csv")
    assert len(rows) == len(res.rows) == 2 * res.points
    for k in sampled:
        value = rows[2 * k][key]
        run = run_experiment(cfg, overrides=[f"{key}={value}"], out=tmp_path / f"r{k}")
        expected = read_csv(run.run_dir / "metrics.csv")
        got = [r for r in rows if r["point"] == str(k)]
        assert len(got) == len(expected) == 2
        for a, b in zip(got, expected, strict=True):
            _assert_same_metrics(a, b)
        assert got[0]["status"] == "ok"


def test_chunking_and_grouping_do_not_change_the_rows(tmp_path):
    cfg = write(tmp_path, TWO)
    over = ["controllers.0.alpha1=[1, 2]", "initial_state.x1=linspace(-1, 1, 5)"]
    whole = run_sweep(cfg, over=over, out=tmp_path / "a", executor="local", plot=False)
    assert whole.info["groups"] == 2
    # proposed: one batch per alpha1; li does not depend on alpha1: one batch for both
    assert whole.info["tasks"] == 3
    chunked = run_sweep(cfg, over=over, out=tmp_path / "b", executor="local", plot=False,
                        chunk_size=2)
    assert chunked.info["tasks"] == 9
    assert ((tmp_path / "a" / "sweep.csv").read_bytes()
            == (tmp_path / "b" / "sweep.csv").read_bytes())


def test_chunk_size_follows_the_work_per_trajectory():
    exp, _ = load_experiment(os.path.join(os.path.dirname(__file__), "..", "configs",
                                          "sip_compare.yaml"))
    n = chunk_size_for(exp)
    steps = exp.simulation.steps + 1
    assert 1 < n < MAX_CHUNK and (n - 1) * steps < TASK_STEPS <= n * steps
    assert chunk_size_for(exp, 7) == 7
    short = exp.model_copy(update={"simulation": exp.simulation.model_copy(
        update={"t_final": 0.05, "dt": 1e-4})})
    assert chunk_size_for(short) == MAX_CHUNK


def test_an_initial_state_batch_keeps_no_record(tmp_path):
    """1000 initial states at dt = 1e-4 in one batch: their record would take
    1000 x 501 x 6 x 8 B = 24 MB; the sweep's peak is its rows and the config's copies."""
    cfg = write(tmp_path, SHORT.replace("{dt: 0.002, t_final: 0.5}",
                                        "{dt: 0.0001, t_final: 0.05}"))
    kw = {"executor": "local", "plot": False, "force": True}
    run_sweep(cfg, over=["initial_state.x1=[0.1]"], out=tmp_path / "w", **kw)  # warm
    tracemalloc.start()
    try:
        res = run_sweep(cfg, over=["initial_state.x1=linspace(-1.2, 1.2, 1000)"],
                        out=tmp_path / "s", **kw)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert res.ok and res.info["tasks"] == 1 and len(res.rows) == 1000
    assert peak < 8e6, peak


def test_failing_trajectories_are_marked_and_the_others_kept(tmp_path):
    cfg = write(tmp_path, WEAK)
    res = run_sweep(cfg, over=["initial_state.x2=[0, 5, 0.5, -6, 1, 8]"], chunk_size=3,
                    out=tmp_path / "s", executor="local", plot=False)
    status = [r["status"] for r in res.rows]
    assert status == ["ok", "failed", "ok", "failed", "ok", "failed"]
    assert not res.ok and res.failed == 3
    for r in res.rows:
        if r["status"] == "failed":
            assert r["error"].startswith("controller 'weak': state left the valid region")
            assert "trajectory" not in r["error"] and math.isnan(r["convergence_time"])
    # the error text and the rows that ran are those of a separate run
    for k in (1, 2):
        run = run_experiment(cfg, overrides=[f"initial_state.x2={res.rows[k]['initial_state.x2']}"],
                             out=tmp_path / f"r{k}")
        _assert_same_metrics(res.rows[k], read_csv(run.run_dir / "metrics.csv")[0])
    manifest = json.loads((tmp_path / "s" / "manifest.json").read_text())
    assert manifest["sweep"]["failed"] == {"weak": 3} and manifest["success"] is False


def test_adaptive_sweeps_record_and_isolate_failing_trajectories(tmp_path):
    """The adaptive integrator always records: its batches are halved around a failure."""
    cfg = write(tmp_path, WEAK.replace("t_final: 0.4", "t_final: 0.4, integrator: adaptive"))
    res = run_sweep(cfg, over=["initial_state.x2=[0, 8, 0.5, 1]"], out=tmp_path / "s",
                    executor="local", plot=False)
    assert [r["status"] for r in res.rows] == ["ok", "failed", "ok", "ok"]
    # Point 2 ran in a batch of two, its run alone. The integrator's stage sums are a BLAS
    # tensordot over the batch, whose order (blocking, SIMD width) depends on the batch's
    # shape and the CPU: the two trajectories differ by rounding in every step (the 16th digit
    # of TV on one CPU, equal on another). The step control turns such differences into at most
    # a local error of the integrator's tolerance, so the metrics agree to rtol (1e-6 here:
    # the default); exact equality was never a property of the code.
    rtol = SimulationConfig.model_fields["rtol"].default
    for k in (1, 2):
        run = run_experiment(cfg, overrides=[f"initial_state.x2={res.rows[k]['initial_state.x2']}"],
                             out=tmp_path / f"r{k}")
        _assert_same_metrics(res.rows[k], read_csv(run.run_dir / "metrics.csv")[0], rel=rtol)


# --------------------------------------------------------------------------------------------
# validation before anything runs


def test_invalid_point_names_the_point_and_field(tmp_path, monkeypatch):
    from ffntsm_cli.app import sweep as S

    cfg = write(tmp_path, TWO)
    monkeypatch.setattr(S, "run_task", lambda task: pytest.fail("ran before validating"))
    with pytest.raises(ConfigError) as info:
        run_sweep(cfg, over=["controllers.0.m2=[0.6, 0.7, 0.4, 0.3]"], out=tmp_path / "s",
                  executor="local")
    assert info.value.lines == [
        f"{cfg}: sweep point 2 (controllers.0.m2=0.4): controllers[0].m2 = 0.4: must satisfy "
        "1/2 < m2 < 1 (Theorem 2)",
        "2 of 4 sweep points are invalid (the first is shown)"]
    assert not (tmp_path / "s").exists()


def test_initial_states_checked_without_full_validation(tmp_path, monkeypatch):
    from ffntsm_cli.app import sweep_points as S
    from ffntsm_cli.config.sweep_grammar import axes_of, expand

    calls = []
    real = S.validate_data
    monkeypatch.setattr(S, "validate_data", lambda d, s: calls.append(1) or real(d, s))
    cfg = write(tmp_path, TWO)

    def groups(over):
        _, data, spec = S.load_sweep(cfg, over=over)
        axes = axes_of(spec)
        return S.prepare(data, axes, expand(axes, spec.mode), str(cfg))

    (group,) = groups(["initial_state.x1=linspace(-1.5, 1.5, 200)",
                       "initial_state.x2=[0, 1.7, 1.6]"])
    assert len(calls) == 1  # the base only: the other 599 states are checked alone
    assert len(group.x0) == 600 and group.x0[1] == (-1.5, 1.7)
    with pytest.raises(ConfigError) as info:
        groups(["initial_state.x1=[0.5, 1.6, 1.0]"])
    # an invalid state is validated in full, so its message is the one of --set
    assert info.value.lines[0] == (f"{cfg}: sweep point 1 (initial_state.x1=1.6): "
                                   "initial_state.x1 = 1.6: initial state must lie in the "
                                   "valid region |x1| < pi/2")
    with pytest.raises(ConfigError, match="initial_state.x1 = 1.6: initial state must lie"):
        load_experiment(cfg, ["initial_state.x1=1.6"])


def test_spec_errors_in_the_file_have_positions(tmp_path):
    text = TWO + """\
sweep:
  over:
    controllers.0.alpha1: "linspace(0.5, 3)"
    initial_state.x1: "uniform(0, 1)"
  metric: tvv
"""
    with pytest.raises(ConfigError) as info:
        load_experiment(write(tmp_path, text))
    lines = info.value.lines
    assert lines[0].endswith("x.yaml:15:27 sweep.over.controllers.0.alpha1 = "
                             "'linspace(0.5, 3)': linspace takes (start, stop, n), got 2 "
                             "argument(s)")
    assert "x.yaml:16:23 sweep.over.initial_state.x1 = 'uniform(0, 1)': uniform(...) draws " \
           "random values: it needs mode: random" in lines[1]
    assert "x.yaml:17:11 sweep.metric = 'tvv': unknown metric 'tvv'" in lines[2]


def test_command_line_spec_errors_are_one_line(tmp_path):
    cfg = write(tmp_path, TWO)
    cases = {
        ("--over", "controllers.0.alpha1=linspace(1,2)"):
            "error: command line --over controllers.0.alpha1=linspace(1,2): "
            "sweep.over.controllers.0.alpha1: linspace takes (start, stop, n), got 2 "
            "argument(s)",
        ("--over", "controllers.0.alpha1"):
            "error: command line --over controllers.0.alpha1: expected PATH=SPEC",
        ("--over", "controllers.5.alpha1=[1]"):  # named the file, which has no such axis
            "error: command line --over controllers.5.alpha1=[1]: "
            "sweep.over.controllers.5.alpha1: controllers is a list; its index must be a whole "
            "number from 0 to 1, got 5",
        ("--over", "a=[1]", "--mode", "random"):
            "error: command line --mode random: sweep.mode: mode: random needs samples",
        ("--over", "a=[1]", "--samples", "3"):
            "error: command line --samples 3: sweep.samples: applies to mode: random only",
        ("--over", "controllers.0.alpha1=[1]", "--executor", "dask", "--scheduler", "x:1",
         "--workers", "0"): "Invalid value for '--workers'",
        ("--over", "controllers.0.alpha1=[1]", "--scheduler", "tcp://x:1"):
            "error: --scheduler tcp://x:1: applies to --executor dask only",
        (): f"error: {cfg}: nothing to sweep",
    }
    for args, expected in cases.items():
        res = runner.invoke(app, ["sweep", str(cfg), "--out", str(tmp_path / "s"), *args])
        assert res.exit_code in (1, 2), (args, res.output)
        assert expected in res.output, (args, res.output)
        assert "Traceback" not in res.output
        if expected.startswith("error"):
            assert len(res.output.strip().splitlines()) == 1, res.output
    assert not (tmp_path / "s").exists()


def test_run_refuses_a_sweep_config(tmp_path):
    cfg = write(tmp_path, TWO + "sweep: {over: {controllers.0.alpha1: [1, 2]}}\n")
    res = runner.invoke(app, ["run", str(cfg), "--out", str(tmp_path / "r")])
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert res.output.strip() == (f"error: {cfg}: this experiment has a sweep: section; run "
                                  f"it with `ffntsm sweep {cfg}` (or remove the section to "
                                  "run the base config once)")
    assert not (tmp_path / "r").exists()
    assert runner.invoke(app, ["validate", str(cfg)]).exit_code == 0


def test_cases_do_not_combine_with_a_sweep(tmp_path):
    text = TWO + "cases:\n  - {label: light, plant: {m: 0.05}}\n"
    with pytest.raises(ConfigError, match="a sweep does not combine with cases"):
        run_sweep(write(tmp_path, text), over=["controllers.0.alpha1=[1]"],
                  out=tmp_path / "s")


# --------------------------------------------------------------------------------------------
# random sweeps, the files, the command line


def test_random_sweep_seed_is_recorded_and_repeats_byte_identically(tmp_path):
    cfg = write(tmp_path, TWO)
    over = ["controllers.0.alpha1=uniform(0.5, 3)", "initial_state.x1=uniform(-1, 1)"]
    kw = {"over": over, "mode": "random", "samples": 4, "executor": "local", "plot": False}
    a = run_sweep(cfg, seed=11, out=tmp_path / "a", **kw)
    run_sweep(cfg, seed=11, out=tmp_path / "b", **kw)
    c = run_sweep(cfg, seed=12, out=tmp_path / "c", **kw)
    csv = {n: (tmp_path / n / "sweep.csv").read_bytes() for n in "abc"}
    assert csv["a"] == csv["b"] != csv["c"]
    manifest = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert manifest["sweep"]["seed"] == 11 and manifest["sweep"]["points"] == 4
    assert manifest["sweep"]["workers"] == 1 and manifest["sweep"]["mode"] == "random"
    assert a.spec.seed == 11 and c.points == 4
    # without a seed one is drawn and recorded; the resolved file repeats the sweep
    d = run_sweep(cfg, out=tmp_path / "d", **kw)
    assert isinstance(d.spec.seed, int)
    assert json.loads((tmp_path / "d" / "manifest.json").read_text())["sweep"]["seed"] == (
        d.spec.seed)
    resolved = tmp_path / "d" / "sweep.resolved.yaml"
    assert yaml.safe_load(resolved.read_text())["sweep"]["seed"] == d.spec.seed
    run_sweep(resolved, out=tmp_path / "e", executor="local")
    assert (tmp_path / "e" / "sweep.csv").read_bytes() == (
        tmp_path / "d" / "sweep.csv").read_bytes()


def test_sweep_command_writes_every_file(tmp_path):
    cfg = write(tmp_path, TWO + """\
sweep:
  mode: grid
  over:
    controllers.0.alpha1: "linspace(0.5, 3, 3)"
    initial_state.x1: [0.2, 0.6]
  metric: tv
""")
    out = tmp_path / "s"
    res = runner.invoke(app, ["sweep", str(cfg), "--out", str(out), "--executor", "local"])
    assert res.exit_code == 0, res.output
    for name in ("sweep.csv", "sweep.resolved.yaml", "manifest.json", "figures/sweep_tv.png"):
        assert (out / name).is_file(), name
    header = (out / "sweep.csv").read_text().splitlines()[0].split(",")
    assert header == ["point", "controllers.0.alpha1", "initial_state.x1", *METRIC_COLUMNS]
    rows = read_csv(out / "sweep.csv")
    assert [(r["point"], r["label"]) for r in rows[:4]] == [
        ("0", "proposed"), ("0", "li"), ("1", "proposed"), ("1", "li")]
    assert [r["controllers.0.alpha1"] for r in rows[::2]] == ["0.5"] * 2 + ["1.75"] * 2 + [
        "3.0"] * 2
    assert "tv over 6 point(s)" in res.output and "6 point(s) (grid)" in res.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert list(manifest)[-1] == "success" and manifest["success"] is True
    assert manifest["sweep"]["points"] == 6 and manifest["sweep"]["executor"] == "local"
    resolved = yaml.safe_load((out / "sweep.resolved.yaml").read_text())
    assert resolved["sweep"]["over"] == {"controllers.0.alpha1": "linspace(0.5, 3, 3)",
                                         "initial_state.x1": [0.2, 0.6]}
    assert resolved["name"] == "two" and resolved["controllers"][0]["alpha1"] == 1
    # an existing directory is kept without --force
    again = runner.invoke(app, ["sweep", str(cfg), "--out", str(out), "--executor", "local",
                                "--no-plot", "--over", "controllers.0.alpha1=[1]"])
    assert again.exit_code == 1 and "already exists; use --force" in again.output
    forced = runner.invoke(app, ["sweep", str(cfg), "--out", str(out), "--executor", "local",
                                 "--no-plot", "--over", "controllers.0.alpha1=[1]", "--force"])
    assert forced.exit_code == 0, forced.output
    assert not (out / "figures").exists() and len(read_csv(out / "sweep.csv")) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s", "x.yaml"]


def test_failed_rows_exit_1(tmp_path):
    cfg = write(tmp_path, WEAK)
    res = runner.invoke(app, ["sweep", str(cfg), "--out", str(tmp_path / "s"), "--executor",
                              "local", "--over", "initial_state.x2=[0, 8]"])
    assert res.exit_code == 1
    assert "error: 1 of 2 row(s) failed (status and error in" in res.output
    assert (tmp_path / "s" / "sweep.csv").is_file()


@pytest.mark.parametrize("over", [
    ["controllers.0.switching=[sign, smooth]"],
    ["initial_state.x1=logspace(-3, 0, 4)", "controllers.0.switching=[sign, smooth]"],
    ["controllers.0.alpha1=[1, 2]", "controllers.0.beta1=[1, 2]", "initial_state.x1=[0.5]"],
])
def test_figures_for_one_two_and_three_axes(tmp_path, over):
    cfg = write(tmp_path, TWO)
    run_sweep(cfg, over=over, out=tmp_path / "s", executor="local")
    png = tmp_path / "s" / "figures" / "sweep_convergence_time.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sweep_figure_titles():
    from ffntsm_cli.report.sweep_plots import sweep_figure

    rows = [{"a": a, "b": b, "c": 1, "label": lab, "m": a * b if a < 3 else math.nan}
            for a in (1, 2, 3) for b in (0.01, 1, 100) for lab in ("p", "q")]
    fig = sweep_figure(rows, ["a", "b"], "m", ["p", "q"])
    assert fig.get_suptitle() == "m over a and b"
    assert fig.axes[0].get_yscale() == "log" and fig.axes[0].get_xscale() == "linear"
    fig = sweep_figure(rows, ["a", "b", "c"], "m", ["p", "q"])
    assert fig.axes[0].get_title() == ("m against a only (3 axes swept: each point is drawn "
                                       "at its a)")


def test_sigint_leaves_no_sweep_directory(tmp_path):
    # long enough that the compiled kernels are still running when the signal comes; the
    # signal is sent once the progress bar shows the pool's tasks submitted (an event, not a
    # sleep: on a loaded machine the start alone took longer than the 4 s once waited)
    cfg = write(tmp_path, SHORT.replace("{dt: 0.002, t_final: 0.5}",
                                        "{dt: 0.00001, t_final: 200, record_every: 1000}"))
    out = tmp_path / "s"
    with started([sys.executable, "-m", "ffntsm_cli", "sweep", str(cfg), "--out", str(out),
                  "--workers", "2", "--over", "controllers.0.alpha1=[1, 2, 3]"],
                 terminal=True, stdout=subprocess.DEVNULL) as (proc, term):
        term.wait_for(r"0/3 points")
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=DEADLINE) == 130, term.text()
        text = term.close()
    assert lines(text, drop="sweep")[-1] == "interrupted: no run directory was written"
    assert sorted(os.listdir(tmp_path)) == ["x.yaml"]


def test_example_config_sweeps(tmp_path):
    cfg = CONFIGS / "sweep_gains.yaml"
    assert runner.invoke(app, ["validate", str(cfg)]).exit_code == 0
    res = run_sweep(cfg, overrides=["simulation.t_final=0.2"], out=tmp_path / "s",
                    executor="local", metric="tv", over=["controllers.0.alpha1=[0.5, 3]",
                                                         "controllers.0.beta1=[1, 2]"])
    assert res.points == 4 and res.ok
    assert (tmp_path / "s" / "figures" / "sweep_tv.png").is_file()
    exp, _ = load_experiment(cfg)
    assert exp.sweep.over == {"controllers.0.alpha1": "linspace(0.5, 3, 11)",
                              "controllers.0.beta1": [1, 2]}


def test_an_axis_path_of_the_file_that_does_not_fit_names_the_file(tmp_path):
    cfg = write(tmp_path, TWO + "sweep:\n  over:\n    controllers.5.alpha1: [1, 2]\n")
    res = runner.invoke(app, ["sweep", str(cfg), "--out", str(tmp_path / "s")])
    assert res.exit_code == 1
    assert res.stderr.splitlines() == [
        f"error: {cfg}: sweep.over.controllers.5.alpha1: controllers is a list; its index must "
        "be a whole number from 0 to 1, got 5"]


def test_dry_run_validates_every_point_and_writes_nothing(tmp_path):
    out = tmp_path / "s"
    res = runner.invoke(app, ["sweep", str(CONFIGS / "double_integrator.yaml"), "--out", str(out),
                              "--over", "initial_state.x1=logspace(-3, 6, 200)",
                              "--over", "controllers.0.alpha1=linspace(0.5, 3, 11)",
                              "--dry-run"])
    assert res.exit_code == 0, res.output
    text = " ".join(res.stdout.split())
    assert "2200 point(s) x 1 controller(s) (proposed) in 11 group(s)" in text
    # the console wraps a long path anywhere (a worker's tmp_path is longer): compare unwrapped
    assert f"itwouldwrite{out}/sweep.csv" in "".join(res.stdout.split())
    assert not out.exists()
    bad = runner.invoke(app, ["sweep", str(CONFIGS / "double_integrator.yaml"), "--out",
                              str(out), "--over", "controllers.0.m2=linspace(0.3, 0.9, 4)",
                              "--dry-run"])
    assert bad.exit_code == 1 and "must satisfy 1/2 < m2 < 1 (Theorem 2)" in bad.stderr
    assert not out.exists()


def test_the_summary_median_of_an_even_count_is_the_mean_of_the_middle_two():
    """``ffntsm sweep``'s table: min, median and max per controller over the ok points (a
    failed or NaN point left out), the point of the minimum."""
    from types import SimpleNamespace

    from ffntsm_cli.cli.sweep import summary_table

    experiment, _ = load_experiment(CONFIGS / "double_integrator.yaml")
    label = experiment.controllers[0].label
    values = [4.0, 1.0, 3.0, 2.0, math.nan]
    rows = [{"label": label, "status": "ok", "point": k, "x": k, "convergence_time": v}
            for k, v in enumerate(values)]
    rows.append({"label": label, "status": "failed", "point": 5, "x": 5,
                 "convergence_time": 0.5})
    result = SimpleNamespace(spec=SimpleNamespace(metric="convergence_time"),
                             experiment=experiment, points=6, run_dir="d", rows=rows,
                             info={"axes": ["x"]})
    table = summary_table(result)
    row = [next(iter(col.cells)) for col in table.columns]
    assert row[:3] == [label, "5", "1"]
    assert [float(c) for c in row[3:6]] == [1.0, 2.5, 4.0]
    assert row[6] == "1 (x=1)"
