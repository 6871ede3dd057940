"""Shared fixtures: paths, a small, fast experiment file, and the guard against processes a
test leaves behind."""

from __future__ import annotations

import functools
import multiprocessing
import time
from pathlib import Path

import pytest
import typer.testing

from ffntsm_cli.model.controllers.base import Controller, ControllerParams

from .processes import become_subreaper, descendants, kill_all

# typer's CliRunner builds the click command of the app again on every invoke (about 65 ms, a
# third of a short run); the command does not change, so the suite builds it once per app.
if hasattr(typer.testing, "_get_command"):
    typer.testing._get_command = functools.cache(typer.testing._get_command)

#: Orphans of the tests' commands are re-parented to pytest (Linux), where the guard sees them.
SUBREAPER = become_subreaper()


def _owned() -> set[int]:
    """Processes owned by live objects of this process, stopped by the fixtures that made them:
    multiprocessing's workers (process pools, a Dask LocalCluster of a module fixture) and its
    resource tracker (one per session)."""
    from multiprocessing import resource_tracker

    owned = {p.pid for p in multiprocessing.active_children()}
    tracker = getattr(resource_tracker._resource_tracker, "_pid", None)
    return owned | ({tracker} if tracker else set())


#: Seconds a descendant found at the end of a test is given to finish exiting: a process whose
#: parent has just seen it end (its pipes closed) can still be in the kernel's exit, with an
#: empty command line, for a moment; one that is still there after this was left behind.
EXIT_GRACE_S = 5.0


def _leftovers(before) -> dict[int, str]:
    def found():
        owned = _owned()
        return {pid: cmd for pid, cmd in descendants().items()
                if pid not in before and pid not in owned}

    left, deadline = found(), time.monotonic() + EXIT_GRACE_S
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = {pid: cmd for pid, cmd in found().items() if pid in left}
    return left


@pytest.fixture(autouse=True)
def no_process_left_behind():
    """Fail a test that leaves a process running (a command, a worker, an orphan of either),
    after killing it: passing or failing, a test cleans up what it starts."""
    before = set(descendants())
    yield
    left = _leftovers(before)
    if left:
        kill_all(left)
        pytest.fail("the test left processes behind (now killed):\n" + "\n".join(
            f"  {pid}: {cmd[:200]}" for pid, cmd in sorted(left.items())), pytrace=False)


def pytest_configure(config):
    """Give the suite the default SIGINT even when it was started with SIGINT ignored.

    A shell without job control starts a background command (``cmd &`` in a script, a CI
    step run that way) with SIGINT ignored, and ffntsm leaves an ignored SIGINT ignored, as
    POSIX asks of a program (``app/interrupts.py``): the tests that send Ctrl-C to a run, a
    sweep or a cluster would then see it ignored and fail, though nothing in ffntsm is wrong.
    Setting a handler here (in the controller and in each xdist worker) means every process
    the suite starts begins with the default action again (``exec`` keeps only an ignored
    disposition), as in a terminal."""
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.hookimpl(trylast=True)
def pytest_sessionfinish(session, exitstatus):
    """Every fixture is torn down: no descendant but multiprocessing's resource tracker may
    remain; the others are killed and fail the run. Under pytest-xdist this runs in each worker
    (for what its tests started) and in the controller after xdist has shut the workers down
    (``trylast``: xdist's own hook ends them first)."""
    left = _leftovers(set())
    if left:
        kill_all(left)
        print("\nerror: the test session left processes behind (now killed):\n" + "\n".join(
            f"  {pid}: {cmd[:200]}" for pid, cmd in sorted(left.items())))
        session.exitstatus = pytest.ExitCode.TESTS_FAILED

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"

SHORT = """\
name: short
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.002, t_final: 0.5}
"""


@pytest.fixture
def short_config(tmp_path) -> Path:
    """A 0.5 s pendulum run with the proposed controller."""
    p = tmp_path / "short.yaml"
    p.write_text(SHORT)
    return p


class ControlDouble(Controller):
    """A controller for tests that implements ``control`` only (the engine's numpy path), with
    the base class's declared duties (no law, no state, no bound)."""

    def __init__(self, label: str = "double"):
        super().__init__(ControllerParams(label=label))


def observed_orders(errors):
    """Convergence orders ``log2(e_k / e_{k+1})`` of errors at steps halved each time."""
    import numpy as np

    e = np.asarray(errors, dtype=float)
    return np.log2(e[:-1] / e[1:])


def write(tmp_path: Path, text: str, name: str = "x.yaml") -> Path:
    """Write a config text and return its path."""
    p = tmp_path / name
    p.write_text(text)
    return p


def one_config_error(path: Path) -> str:
    """The one line of the :class:`~ffntsm_cli.model.errors.ConfigError` that loading the
    experiment file ``path`` raises; it must start with the file's name (``file:line:col``)."""
    from ffntsm_cli.config import load_experiment
    from ffntsm_cli.model.errors import ConfigError

    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    lines = info.value.lines
    assert len(lines) == 1, lines
    assert lines[0].startswith(str(path) + ":"), lines[0]
    return lines[0]



def failing_report(raises: BaseException):
    """A report plugin class that wants every experiment, writes half a file into the staged
    run directory, then raises ``raises``."""
    from ffntsm_cli.report.base import Report

    class Fails(Report):
        @classmethod
        def wants(cls, experiment):
            return True

        @classmethod
        def write(cls, run):
            (run.directory / "half.txt").write_text("half")
            raise raises

    return Fails


def same_number(a: str, b: str, rel: float = 1e-9) -> bool:
    """Two CSV cells agree: equal text, or numbers within ``rel`` relative (NaN equals NaN)."""
    import math

    try:
        x, y = float(a), float(b)
    except ValueError:
        return a == b
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    return x == y or abs(x - y) <= rel * max(abs(x), abs(y))
