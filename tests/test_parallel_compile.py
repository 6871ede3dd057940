"""A cold run compiles its kernels in child processes (ffntsm_cli/engine/compile_ahead.py,
issue 15): the main process then loads every kernel from the cache, the results are those of
a serial cold run, a failed or killed child is made good by the main process, a warm run
starts no child, and Ctrl-C stops the children."""

from __future__ import annotations

import math
import os
import signal
import sys
import threading

import numpy as np
import pytest
import yaml

from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.engine import compile_ahead, kernels

from .conftest import CONFIGS

pytest.importorskip("numba")

LOADED, COMPILED = "loaded from the kernel cache", "compiled into the kernel cache"


def experiment(n_controllers: int) -> dict:
    """Simulation 2 with its first ``n_controllers`` controllers (one kernel each), 3 s at
    1 ms: 3000 steps, above the numpy loop's threshold, so each runs on its kernel."""
    data = yaml.safe_load((CONFIGS / "sip_compare.yaml").read_text())
    data["controllers"] = data["controllers"][:n_controllers]
    data["simulation"].update(t_final=3)
    data["metrics"] = {"threshold": 0.01}
    data.pop("paper", None)
    return data


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """A new empty kernel cache and a process that has loaded no kernel yet; returns a function
    that does both again (for a second run in this test)."""

    def again(name: str):
        monkeypatch.setenv("FFNTSM_KERNEL_CACHE", str(tmp_path / name))
        for table in ("_LOADED", "_NOTES", "_FAILED"):
            monkeypatch.setattr(kernels, table, {})

    monkeypatch.delenv("FFNTSM_ENGINE", raising=False)
    return again


@pytest.fixture
def children(monkeypatch):
    """The children started, recorded as they start."""
    started = []
    real = compile_ahead.Child.__init__

    def spy(self, share, base):
        real(self, share, base)
        started.append(self)

    monkeypatch.setattr(compile_ahead.Child, "__init__", spy)
    return started


def notes(result) -> list[str]:
    return [tr.info["engine_note"] for tr in result.trajectories.values()]


def same_rows(a, b) -> bool:
    def key(v):
        return "nan" if isinstance(v, float) and math.isnan(v) else v

    return [{k: key(v) for k, v in r.items()} for r in a] == [
        {k: key(v) for k, v in r.items()} for r in b]


def test_children_build_every_kernel_and_the_results_are_the_serial_ones(fresh, children,
                                                                         monkeypatch):
    monkeypatch.setenv(compile_ahead.WORKERS_ENV, "2")
    fresh("parallel")
    parallel = run_experiment(experiment(2), write=False)
    assert len(children) == 2  # one kernel each, each built by its child
    assert all(c.built == [need.name for need in c.share] != [] for c in children)
    assert notes(parallel) == [LOADED, LOADED]  # the main process compiled none of them
    assert all(c.process.returncode == 0 for c in children)
    assert not kernels.PENDING

    children.clear()
    fresh("parallel")  # same cache, a new process: warm
    warm = run_experiment(experiment(2), write=False)
    assert children == [] and notes(warm) == [LOADED, LOADED]

    monkeypatch.setenv(compile_ahead.WORKERS_ENV, "0")  # the opt-out: today's serial build
    fresh("serial")
    serial = run_experiment(experiment(2), write=False)
    assert children == [] and notes(serial) == [COMPILED, COMPILED]
    assert same_rows(parallel.rows, serial.rows)
    for label, tr in serial.trajectories.items():
        other = parallel.trajectories[label]
        for name in ("t", "x1", "x2", "e1", "e2", "s", "u"):
            np.testing.assert_array_equal(getattr(other, name), getattr(tr, name))


@pytest.mark.parametrize("child", [
    "raise SystemExit(3)",  # fails before its first kernel
    "import os, signal; os.kill(os.getpid(), signal.SIGKILL)",  # killed
])
def test_a_child_that_fails_or_is_killed_leaves_the_kernel_to_the_main_process(
        fresh, children, monkeypatch, child):
    monkeypatch.setattr(compile_ahead, "COMMAND", (sys.executable, "-c", child))
    monkeypatch.setenv(compile_ahead.WORKERS_ENV, "2")
    fresh("cache")
    result = run_experiment(experiment(1), write=False)
    assert len(children) == 1 and children[0].built == []
    assert children[0].process.returncode != 0
    assert result.ok and notes(result) == [COMPILED]
    assert not kernels.PENDING


def test_ctrl_c_while_waiting_for_a_child_stops_it(fresh, children, monkeypatch, tmp_path):
    """The main process waits for a kernel a child is building (a child that never answers);
    Ctrl-C interrupts the wait and the child is terminated (the guard of conftest.py checks
    that no process is left)."""
    monkeypatch.setattr(compile_ahead, "COMMAND",
                        (sys.executable, "-c", "import time; time.sleep(120)"))
    monkeypatch.setenv(compile_ahead.WORKERS_ENV, "1")
    fresh("cache")
    need = kernels.Need("ffntsm_kernel_never", "x = 1\n", None)
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    with pytest.raises(KeyboardInterrupt):
        with compile_ahead.ahead([need]):
            timer.start()
            kernels.load_source(need.name, need.src, need.warm)
    timer.join()
    assert len(children) == 1 and children[0].process.returncode == -signal.SIGTERM
    assert not kernels.PENDING


@pytest.mark.parametrize("idle, expected", [(4.0, 4), (3.6, 4), (2.4, 2), (1.4, 0), (0.0, 0)])
def test_by_default_one_child_per_idle_core_and_none_below_two(monkeypatch, idle, expected):
    monkeypatch.delenv(compile_ahead.WORKERS_ENV, raising=False)
    monkeypatch.setattr(compile_ahead, "idle_cores", lambda: idle)
    assert compile_ahead.workers(100) == expected
    assert compile_ahead.workers(1) == min(1, expected)
    assert compile_ahead.workers(0) == 0


def test_idle_cores_is_a_share_of_the_cores(monkeypatch):
    """Between 0 and the core count; a core kept busy by this test is not idle."""
    cores = os.cpu_count() or 1
    assert 0.0 <= compile_ahead.idle_cores(0.05) <= cores + 1e-9
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            pass

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        assert compile_ahead.idle_cores(0.3) <= cores - 0.5
    finally:
        stop.set()
        spinner.join()
    monkeypatch.setattr(compile_ahead, "_cpu_times", lambda: None)  # not Linux: load average
    monkeypatch.setattr(os, "getloadavg", lambda: (0.5, 0.0, 0.0))
    assert compile_ahead.idle_cores() == cores - 0.5


def test_the_variable_sets_the_children_whatever_the_load(monkeypatch):
    monkeypatch.setattr(compile_ahead, "idle_cores", lambda: 0.0)
    for text, expected in (("0", 0), ("3", 2), ("1", 1), ("two", 0), (" 2 ", 2)):
        monkeypatch.setenv(compile_ahead.WORKERS_ENV, text)
        assert compile_ahead.workers(2) == expected, text


def test_nothing_needed_starts_nothing(children, monkeypatch):
    monkeypatch.setenv(compile_ahead.WORKERS_ENV, "2")
    with compile_ahead.ahead([None, None]) as started:
        assert started == []
    assert children == []
