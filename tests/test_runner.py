"""The runner: atomic run directories, interruption, byte-identical reruns."""

import filecmp
import os
import signal
import subprocess
import sys
import time

import pytest

from ffntsm_cli.errors import FfntsmError
from ffntsm_cli.runner import run_experiment

from .conftest import SHORT, write


def test_rerun_is_byte_identical(short_config, tmp_path):
    a = run_experiment(short_config, out=tmp_path / "a").run_dir
    b = run_experiment(short_config, out=tmp_path / "b").run_dir
    files = ["metrics.csv", "config.resolved.yaml", "timeseries/proposed.csv"]
    match, mismatch, errors = filecmp.cmpfiles(a, b, files, shallow=False)
    assert match == files, (mismatch, errors)


def test_existing_run_is_kept_without_force(short_config, tmp_path):
    out = tmp_path / "r"
    run_experiment(short_config, out=out)
    before = (out / "metrics.csv").read_bytes()
    with pytest.raises(FfntsmError, match="already exists"):
        run_experiment(short_config, out=out, overrides=["controllers.0.alpha1=2"])
    assert (out / "metrics.csv").read_bytes() == before


def test_failure_while_writing_leaves_nothing(short_config, tmp_path, monkeypatch):
    from ffntsm_cli import runner

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(runner, "write_manifest", broken)
    with pytest.raises(RuntimeError):
        run_experiment(short_config, out=tmp_path / "r")
    assert list(tmp_path.iterdir()) == [short_config]


def test_sigint_leaves_no_partial_run(tmp_path):
    cfg = write(tmp_path, SHORT.replace("t_final: 0.5", "t_final: 200"))
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "ffntsm_cli", "run", str(cfg), "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130
    assert err.strip().splitlines() == ["interrupted: no run directory was written"]
    assert sorted(os.listdir(tmp_path)) == ["x.yaml"]
