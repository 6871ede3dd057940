"""Executors: every one gives the same sweep.csv; errors and a missing dask are reported."""

import json
import math
import os
import sys

import pytest
from typer.testing import CliRunner

from ffntsm_cli.cli import app
from ffntsm_cli.errors import FfntsmError
from ffntsm_cli.executors import (
    DASK_MISSING,
    DaskExecutor,
    LocalExecutor,
    ProcessExecutor,
    make_executor,
)
from ffntsm_cli.kernels import THREADS_ENV
from ffntsm_cli.sweep import run_sweep

from .conftest import write
from .test_sweep import TWO

runner = CliRunner()

#: A parameter grid (one task per point) crossed with initial states (batches).
OVER = ["controllers.0.alpha1=linspace(0.5, 3, 3)", "initial_state.x1=[-0.6, 0.2, 0.9]"]


@pytest.fixture(scope="module")
def pool():
    with ProcessExecutor(2) as ex:
        yield ex


@pytest.fixture(scope="module")
def dask_cluster():
    pytest.importorskip("distributed")
    with DaskExecutor(workers=2, processes=True) as ex:
        yield ex


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """sweep.csv of the grid, run in this process."""
    tmp = tmp_path_factory.mktemp("reference")
    cfg = write(tmp, TWO)
    run_sweep(cfg, over=OVER, out=tmp / "s", executor="local", plot=False)
    return cfg, (tmp / "s" / "sweep.csv").read_bytes()


def test_map_unordered_yields_every_index():
    tasks = [float(i * i) for i in range(7)]
    assert sorted(LocalExecutor().map_unordered(math.sqrt, tasks)) == [
        (i, float(i)) for i in range(7)]


def test_process_pool_runs_tasks_and_propagates_errors(pool):
    tasks = [float(i * i) for i in range(7)]
    assert sorted(pool.map_unordered(math.sqrt, tasks)) == [(i, float(i)) for i in range(7)]
    with pytest.raises(ValueError, match="math domain error"):
        list(pool.map_unordered(math.sqrt, [1.0, -1.0, 4.0]))
    # the failed map stopped its workers; the next one starts new ones
    assert sorted(pool.map_unordered(math.sqrt, [9.0, 16.0])) == [(0, 3.0), (1, 4.0)]


@pytest.mark.parametrize("executor", ["pool", "dask_cluster"])
def test_workers_run_the_kernel_on_one_thread(request, executor):
    """A task per worker process: the kernel there takes one thread, not one per core; this
    process keeps its setting (every core, unless $FFNTSM_THREADS says otherwise)."""
    ex = request.getfixturevalue(executor)
    before = os.environ.get(THREADS_ENV)
    assert [v for _, v in ex.map_unordered(os.getenv, [THREADS_ENV] * 4)] == ["1"] * 4
    assert os.environ.get(THREADS_ENV) == before


def test_process_pool_gives_the_same_sweep(tmp_path, pool, reference):
    cfg, expected = reference
    res = run_sweep(cfg, over=OVER, out=tmp_path / "s", executor=pool, plot=False)
    assert (tmp_path / "s" / "sweep.csv").read_bytes() == expected
    manifest = json.loads((tmp_path / "s" / "manifest.json").read_text())
    assert manifest["sweep"]["executor"] == "process" and manifest["sweep"]["workers"] == 2
    assert res.info["tasks"] == 4  # 3 batches of the proposed controller, 1 of Li's


def test_dask_local_cluster_gives_the_same_sweep(tmp_path, dask_cluster, reference):
    cfg, expected = reference
    run_sweep(cfg, over=OVER, out=tmp_path / "s", executor=dask_cluster, plot=False)
    assert (tmp_path / "s" / "sweep.csv").read_bytes() == expected
    manifest = json.loads((tmp_path / "s" / "manifest.json").read_text())
    assert manifest["sweep"]["executor"] == "dask"
    assert manifest["sweep"]["scheduler"] == "LocalCluster"
    assert manifest["sweep"]["workers"] == 2


def test_dask_scheduler_address_from_the_command_line(tmp_path, dask_cluster, reference):
    cfg, expected = reference
    address = dask_cluster.client.scheduler.address
    args = ["sweep", str(cfg), "--out", str(tmp_path / "s"), "--no-plot", "--executor", "dask",
            "--scheduler", address]
    for item in OVER:
        args += ["--over", item]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert (tmp_path / "s" / "sweep.csv").read_bytes() == expected
    manifest = json.loads((tmp_path / "s" / "manifest.json").read_text())
    assert manifest["sweep"]["scheduler"] == address and manifest["sweep"]["workers"] == 2


def test_missing_dask_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails as if not installed
    with pytest.raises(FfntsmError) as info:
        make_executor("dask")
    assert info.value.lines == [DASK_MISSING]
    assert "pip install 'ffntsm_cli[distributed]'" in DASK_MISSING
    cfg = write(tmp_path, TWO)
    res = runner.invoke(app, ["sweep", str(cfg), "--out", str(tmp_path / "s"), "--executor",
                              "dask", "--over", "controllers.0.alpha1=[1, 2]"])
    assert res.exit_code == 1 and res.output.strip() == f"error: {DASK_MISSING}"
    assert not (tmp_path / "s").exists()


def test_make_executor_checks_its_options():
    assert isinstance(make_executor("local"), LocalExecutor)
    ex = make_executor("process", 3)
    assert isinstance(ex, ProcessExecutor) and ex.describe() == {"executor": "process",
                                                                 "workers": 3}
    for args, message in ((("thread",), "unknown executor"),
                          (("process", 0), "must be at least 1"),
                          (("local", 2), "runs one task at a time"),
                          (("process", None, "tcp://x:1"), "applies to --executor dask only")):
        with pytest.raises(FfntsmError, match=message):
            make_executor(*args)


def _spawned_children(pid: int) -> int:
    """How many ``multiprocessing`` spawn children the process ``pid`` has (Linux /proc)."""
    count = 0
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                spawned = b"spawn_main" in f.read()
        except (OSError, ValueError, IndexError):
            continue
        count += ppid == pid and spawned
    return count


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads the process table in /proc")
def test_ctrl_c_on_a_dask_local_cluster_prints_one_line(tmp_path):
    # Ctrl-C reaches the whole process group: the LocalCluster's workers printed tracebacks
    pytest.importorskip("distributed")
    import signal
    import subprocess
    import time

    from .conftest import SHORT

    # many short tasks: the workers are often in Python (or idle), where a signal is handled
    cfg = write(tmp_path, SHORT)
    out = tmp_path / "s"
    proc = subprocess.Popen([sys.executable, "-m", "ffntsm_cli", "sweep", str(cfg), "--out",
                             str(out), "--executor", "dask", "--workers", "2", "--over",
                             "controllers.0.alpha1=linspace(0.5, 3, 10000)"],
                            stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    while _spawned_children(proc.pid) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(6.0)  # the cluster is up (SIGINT is ignored while it starts), tasks run
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["interrupted: no run directory was written"]
    assert sorted(os.listdir(tmp_path)) == ["x.yaml"]
