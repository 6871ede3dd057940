"""``ffntsm bench`` on a tiny size: every method runs, the numbers agree, the targets are
reported (python-control's part is skipped when it is not installed)."""

import importlib.util
import math

import numpy as np
import pytest
from rich.console import Console
from typer.testing import CliRunner

from ffntsm_cli.app.bench import Sizes, at_horizon, run_bench
from ffntsm_cli.app.bench_evidence import evidence_part, steps_run
from ffntsm_cli.app.bench_process import Timing, best, find_config, process_targets, time_run
from ffntsm_cli.app.bench_table import (
    BATCH_TARGET,
    SINGLE_TARGET,
    engine_targets,
    information,
    meets,
    ratio,
    target,
)
from ffntsm_cli.app.machine import parse_cpuinfo, summary_line, vector_extensions
from ffntsm_cli.cli.bench import render
from ffntsm_cli.cli.main import app

HAVE_CONTROL = importlib.util.find_spec("control") is not None


@pytest.fixture(scope="module")
def result():
    return run_bench(Sizes.tiny(), control=HAVE_CONTROL, run_command=False, log=lambda m: None)


def _row(result, start):
    return next(r for r in result["rows"] if r.method.startswith(start))


def test_every_method_is_timed(result):
    names = [r.method for r in result["rows"]]
    for start in ("ffntsm single (kernel", "compiled fixed-step loop", "ffntsm single (numpy",
                  "plain-Python RK4", "ffntsm batch", "scipy solve_ivp RK45",
                  "scipy solve_ivp LSODA", "ffntsm IC sweep"):
        assert any(n.startswith(start) for n in names), start
    assert any(n.startswith("python-control") for n in names) == HAVE_CONTROL
    assert all(r.seconds > 0 for r in result["rows"])


def test_compiled_loop_reaches_the_same_state(result):
    single, bare = _row(result, "ffntsm single (kernel"), _row(result, "compiled fixed-step")
    assert single.final == bare.final  # same functions, same order: bit for bit


def test_bare_batch_loop_reaches_the_batchs_final_states(result):
    bare, batch = _row(result, "compiled batch loop (bare"), _row(result, "ffntsm batch")
    assert bare.extra["same"] and "identical" in bare.note  # same functions, same order
    assert bare.extra["final"].shape == (Sizes.tiny().batch, 2) and bare.seconds > 0
    assert batch.seconds > 0


def test_the_realistic_loop_is_timed_with_every_part_doing_work(result):
    ideal, real = _row(result, "ffntsm single (kernel"), _row(result, "ffntsm single, realistic")
    assert real.seconds > 0 and real.final != ideal.final  # the parts change the trajectory
    names = [t.name for t in result["targets"]]
    assert "realistic loop / ideal loop, single (per step)" in names
    assert "realistic loop / ideal loop, batch (per step)" in names


def test_the_realistic_options_switch_every_part_on():
    from ffntsm_cli.app.bench import X0, _sim2
    from ffntsm_cli.app.bench_realistic import nominal_model, realistic_options
    from ffntsm_cli.engine.options import SimulationOptions
    from ffntsm_cli.engine.realistic import EST
    from ffntsm_cli.engine.simulate import simulate

    plant, ctrl, ref, dist = _sim2()
    options = realistic_options(SimulationOptions(dt=1e-3, t_final=2.0, engine="numpy"))
    assert options.realistic and options.control_delay == 2 and options.sensor[EST] == 1.0
    model = nominal_model(plant)
    assert float(model.params.m) == pytest.approx(1.2 * float(plant.params.m))
    tr = simulate(plant, ctrl, ref, dist, X0, options, model=model)
    u, ua = np.asarray(tr.column("u")), np.asarray(tr.column("u_applied"))
    limit, rate = options.actuator[0], options.actuator[1]
    assert np.max(np.abs(ua)) <= limit and np.max(np.abs(u)) > limit  # the limit bites
    assert np.max(np.abs(np.diff(ua))) <= rate * 1e-3 * (1 + 1e-12)
    x1m = np.asarray(tr.column("x1_measured"))
    assert np.all(x1m != np.asarray(tr.column("x1"))[: len(x1m)])  # noisy, quantized


def test_the_arm_rows_and_targets_of_issue_13(result):
    """The hand-written arm loop (M, C, g written out, u = M v) reaches the n-joint engine's
    final state (it solves B u = v instead): the yardstick is the same closed loop."""
    single, hand = _row(result, "arm: ffntsm single"), _row(result, "arm: hand-written")
    batch, numpy_row = _row(result, "arm: ffntsm batch"), _row(result, "arm: numpy")
    assert all(r.seconds > 0 for r in (single, hand, batch, numpy_row))
    assert np.max(np.abs(np.array(hand.extra["final"]) - hand.extra["ffntsm"])) < 1e-9
    assert np.max(np.abs(hand.extra["ffntsm"])) > 0.1 and hand.extra["gap"] < 1e-9
    assert f"{Sizes.tiny().batch} ok" in batch.note
    goals = {t.name: t for t in result["targets"]}
    one = goals["arm single trajectory / hand-written compiled loop"]
    many = goals["arm batch rate / single trajectory's rate (per trajectory-step)"]
    assert one.goal == "<= 2" and many.goal == ">= 4"
    assert one.value == pytest.approx(single.seconds / hand.seconds)
    assert one.ok == (one.value <= 2.0) and many.ok == (many.value >= 4.0)


def test_adaptive_solvers_agree_with_the_continuous_run(result):
    rk45 = _row(result, "scipy solve_ivp RK45")
    (x_c, tv_c) = at_horizon(result["continuous"], rk45.horizon)
    assert math.dist(rk45.final, x_c) < 1e-3
    assert rk45.tv == pytest.approx(tv_c, rel=0.05)


def test_targets_and_memory_are_reported(result):
    names = [t.name for t in result["targets"]]
    assert "single trajectory / bare compiled loop" in names
    assert "batch speed / bare compiled batch loop (wall)" in names
    # no verdict on an absolute number: every goal is on a ratio of two times of the run
    for t in result["targets"]:
        absolute = any(unit in t.name for unit in ("(s)", "(M)"))
        assert (t.ok is None) == absolute, t.name
    assert result["memory"]["batch (no record)"] >= 0
    console = Console(record=True, width=250)
    render(result, console)
    text = console.export_text()
    assert "ratio to ffntsm" in text and "Targets" in text
    judged = [t for t in result["targets"] if t.ok is not None]
    assert text.count("YES") + text.count(" NO ") >= len(judged) >= 3
    assert "CPU: " in text and "LLVM host CPU" in text and "load average" in text


def test_bench_command_is_registered():
    res = CliRunner().invoke(app, ["bench", "--help"])
    assert res.exit_code == 0 and "--quick" in res.output


def test_the_run_timing_runs_a_new_process_and_fills_the_cache(short_config, tmp_path):
    assert find_config() is not None and find_config().name == "sip_compare.yaml"
    seconds = time_run(short_config, tmp_path / "cache", tmp_path / "run")
    assert seconds.wall > 0 and seconds.cpu > 0 and (tmp_path / "run" / "manifest.json").is_file()
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [")
    with pytest.raises(RuntimeError, match="failed"):
        time_run(bad, tmp_path / "cache", tmp_path / "run2")


def test_bench_runs_when_its_kernel_is_already_loaded_in_the_process():
    from ffntsm_cli.app.bench import X0, _sim2
    from ffntsm_cli.engine.options import SimulationOptions
    from ffntsm_cli.engine.simulate import simulate

    plant, ctrl, ref, dist = _sim2()
    simulate(plant, ctrl, ref, dist, X0, SimulationOptions(dt=1e-3, t_final=3.0, engine="kernel"))
    again = run_bench(Sizes.tiny(), control=False, scipy=False, sweep=False,
                      run_command=False, log=lambda m: None)
    assert again["compile"][0] == "already loaded in this process"
    assert _row(again, "ffntsm single (kernel").final == _row(again, "compiled fixed-step").final


X86 = """processor\t: 0
vendor_id\t: AuthenticAMD
model name\t: AMD EPYC 9R14 96-Core Processor
flags\t\t: fpu sse sse2 pni ssse3 fma sse4_1 sse4_2 avx f16c avx2 avx512f avx512bw
power management:

processor\t: 1
model name\t: another model
flags\t\t: fpu sse sse2
"""
ARM = """processor\t: 0
BogoMIPS\t: 50.00
Features\t: fp asimd evtstrm aes pmull sha1 sha2 crc32 atomics sve
CPU implementer\t: 0x41
"""


def test_cpuinfo_gives_the_first_processors_model_and_flags():
    model, flags = parse_cpuinfo(X86)
    assert model == "AMD EPYC 9R14 96-Core Processor"
    assert {"avx2", "avx512bw", "pni"} <= flags and "power" not in flags
    assert vector_extensions(flags) == ["sse2", "sse3", "ssse3", "sse4_1", "sse4_2", "avx",
                                        "avx2", "fma", "f16c", "avx512f", "avx512bw"]
    model, flags = parse_cpuinfo(ARM)
    assert model == "" and vector_extensions(flags) == ["asimd", "sve"]
    assert parse_cpuinfo("") == ("", frozenset())
    line = summary_line({"model": "m", "cpus": 2, "vector": None, "llvm": "znver4"})
    assert "vector extensions: unknown" in line and "znver4" in line


@pytest.mark.parametrize(("value", "op", "limit", "ok"), [
    (1.5, "<=", 1.5, True), (1.5000001, "<=", 1.5, False), (2.0, "<", 2.0, False),
    (8.0, ">=", 8.0, True), (7.99, ">=", 8.0, False), (100.5, ">", 100.0, True),
    (math.nan, "<=", 1.5, False), (math.nan, ">=", 8.0, False), (math.inf, "<=", 2.0, False)])
def test_a_ratio_meets_its_target_exactly_when_the_comparison_holds(value, op, limit, ok):
    assert meets(value, op, limit) is ok
    t = target("ratio", value, op, limit)
    assert t.ok is ok and t.verdict == ("YES" if ok else "NO") and t.goal == f"{op} {limit:g}"


def test_a_target_without_a_goal_has_no_verdict_and_bad_ratios_are_nan():
    t = target("evidence", 0.4)
    assert t.ok is None and t.verdict == "—" and t.goal == "none set"
    with pytest.raises(ValueError, match="unknown comparison"):
        meets(1.0, "==", 1.0)
    assert ratio(3.0, 2.0) == 1.5
    assert all(math.isnan(ratio(1.0, d)) for d in (0.0, -1.0, math.nan))


def test_steps_run_counts_each_trajectory_up_to_its_fault():
    status = [0, 3, 5, 0]
    fault_time = [math.nan, 0.002, 0.0, math.nan]
    assert steps_run(status, fault_time, 1e-3, 500) == 500 + 2 + 0 + 500


def test_the_evidence_part_times_each_controller_against_the_ideal_fixed_step(tmp_path):
    """On the evidence file with its four controllers replaced by two of the proposed law
    (the file's and one with other gains): each controller is still timed on its own and the
    ratio is still the sum over them, and both share one kernel (gains are data), the one the
    chattering-columns tests compile, instead of three more kernels (issue 15) that only this
    test compiled; the compiled peers' laws stay covered by test_kernels.py
    (test_kernel_and_numpy_agree_on_simulation2) and their evidence by test_evidence.py."""
    import yaml

    doc = yaml.safe_load(find_config("fixed_time_evidence.yaml").read_text())
    proposed = doc["controllers"][0]
    doc["controllers"] = [proposed, {**proposed, "label": "proposed_k3", "k": 3}]
    config = tmp_path / "evidence.yaml"
    config.write_text(yaml.safe_dump(doc))
    rows, targets = evidence_part(config, n=4, fixed_horizon=0.01, log=lambda m: None)
    labels = ("proposed", "proposed_k3")
    assert [r.method.split(":")[0] for r in rows] == [f"evidence {k}" for k in labels
                                                      for _ in range(2)]
    assert all(r.seconds > 0 for r in rows)
    (t,) = targets
    assert t.verdict == "—" and t.value == pytest.approx(
        sum(r.seconds for r in rows[::2]) / sum(r.seconds for r in rows[1::2]))


@pytest.mark.parametrize(("single", "bare", "ok"), [
    (1.2, 1.0, True), (0.9, 1.0, True), (1.2000001, 1.0, False), (2.4, 2.0, True),
    (2.5, 2.0, False), (1.0, 0.0, False), (math.nan, 1.0, False)])
def test_the_single_trajectory_target_is_at_most_1_2_of_the_bare_loop(single, bare, ok):
    t = engine_targets(single, bare, 1.0, 1.0)[0]
    assert SINGLE_TARGET == 1.2 and t.ok is ok and t.goal == "<= 1.2"


@pytest.mark.parametrize(("batch", "bare", "ok"), [
    (1.0, 0.9, True), (1.0, 2.0, True), (0.5, 0.45, True), (1.0, 0.8999999, False),
    (2.0, 1.0, False), (0.0, 1.0, False), (1.0, math.nan, False)])
def test_the_batch_target_is_at_least_0_9_of_the_bare_batch_speed(batch, bare, ok):
    wall, cpu = engine_targets(1.0, 1.0, batch, bare, batch_cpu=2 * batch,
                               bare_batch_cpu=2 * bare)[1:]
    assert BATCH_TARGET == 0.9 and wall.ok is ok and cpu.ok is ok and wall.goal == ">= 0.9"
    # the speed ratio is the bare loop's seconds over ffntsm's (same batch, same steps)
    assert wall.value == ratio(bare, batch) or math.isnan(wall.value)
    (_, _, no_cpu) = engine_targets(1.0, 1.0, batch, bare)
    assert no_cpu.ok is False and math.isnan(no_cpu.value)


def test_an_absolute_number_is_information_without_a_verdict():
    t = information("sweep wall (s)", 3.2, "AMD EPYC 7R13")
    assert t.ok is None and t.verdict == "—" and t.value == 3.2 and "AMD EPYC 7R13" in t.goal
    assert information("x", 1.0).goal == "none (absolute)"


def test_the_run_targets_hold_on_wall_and_on_cpu_time_separately():
    floor, warm, cold = Timing(1.0, 0.8), Timing(1.5, 1.6), Timing(3.0, 3.2)
    verdicts = [(t.name.strip(), t.value, t.ok) for t in process_targets(cold, warm, floor)]
    assert verdicts == [("run sip_compare.yaml warm / dependency import", 1.5, True),
                        ("same, from CPU time", 2.0, False),
                        ("run sip_compare.yaml cold / warm", 2.0, True),
                        ("same, from CPU time", 2.0, True)]
    assert best([Timing(2.0, 1.0), Timing(1.0, 3.0)]) == Timing(1.0, 1.0)
    assert all(t.ok is False for t in process_targets(cold, warm, Timing(0.0, math.nan))[:2])


def test_the_study_target_counts_every_run_of_the_committed_study_once():
    """results/sip_robustness: the nominal run, 500 samples of the study, and the ablation's
    ideal, control and actuator conditions (1 run each), uncertainty and sensor (500 each);
    its `all` condition is the study itself: 1504 runs of 5 controllers x 10^4 steps."""
    import json

    from ffntsm_cli.app.bench_study import trajectory_steps

    from .conftest import ROOT

    manifest = json.loads((ROOT / "results" / "sip_robustness" / "manifest.json").read_text())
    assert trajectory_steps(manifest, 5, 10_000) == 1504 * 5 * 10_000
    assert trajectory_steps({}, 5, 10_000) == 5 * 10_000  # a plain run


def test_the_bench_has_a_study_option():
    res = CliRunner().invoke(app, ["bench", "--help"])
    assert "--study" in res.output
