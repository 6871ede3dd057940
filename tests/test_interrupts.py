"""Stop signals (``ffntsm_cli/app/interrupts.py``): a SIGTERM is never lost.

Truth used: Python runs a signal handler at whatever bytecode the main thread is at, and an
exception raised inside a ``__del__`` is printed and dropped ("Exception ignored in"); a
SIGTERM sent from such a finalizer therefore reaches ``signals_interrupt``'s handler while
its ``Terminated`` cannot come through. The block and the run directory must still stop.
"""

from __future__ import annotations

import gc
import os
import signal
import sys

import pytest

from ffntsm_cli.app.interrupts import Terminated, signals_interrupt
from ffntsm_cli.app.rundir import staged_dir


class _Swallowed:
    """Sends ``sig`` to this process from its finalizer (where the exception is dropped)."""

    def __init__(self, sig):
        self.sig = sig

    def __del__(self):
        os.kill(os.getpid(), self.sig)
        for _ in range(1000):  # bytecodes, so that the pending handler runs in here
            pass


def _swallow(sig=signal.SIGTERM) -> None:
    obj = _Swallowed(sig)
    del obj
    gc.collect()


@pytest.fixture
def dropped(monkeypatch):
    """The exceptions Python drops (its ``sys.unraisablehook``), recorded."""
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_type))
    return seen


def test_a_sigterm_whose_exception_a_finalizer_dropped_still_ends_the_block(dropped):
    with pytest.raises(Terminated) as info, signals_interrupt():
        _swallow()
        ran_on = True  # the block went on: the exception was dropped in __del__
    assert ran_on and info.value.exit_code == 128 + signal.SIGTERM
    assert dropped == [Terminated]


def test_a_dropped_sigterm_publishes_no_run_directory(tmp_path, dropped):
    run_dir = tmp_path / "runs" / "r"
    with pytest.raises(Terminated), signals_interrupt(), staged_dir(run_dir, False) as tmp:
        (tmp / "metrics.csv").write_text("label\n")
        _swallow()
    assert dropped == [Terminated]
    assert not run_dir.exists() and not (tmp_path / "runs").exists()


def test_a_block_without_a_signal_ends_normally(tmp_path):
    with signals_interrupt(), staged_dir(tmp_path / "r", False) as tmp:
        (tmp / "metrics.csv").write_text("label\n")
    assert (tmp_path / "r" / "metrics.csv").is_file()
    with signals_interrupt():
        pass  # a later block starts with no signal


def test_a_ctrl_c_whose_exception_a_finalizer_dropped_still_ends_the_block(dropped):
    """SIGINT under Python's default handler: recorded as well, raised again at the end."""
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with pytest.raises(KeyboardInterrupt) as info, signals_interrupt():
        _swallow(signal.SIGINT)
    assert type(info.value) is KeyboardInterrupt and dropped == [KeyboardInterrupt]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back


def test_an_ignored_sigint_stays_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with signals_interrupt():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            os.kill(os.getpid(), signal.SIGINT)  # ignored: the block ends normally
    finally:
        signal.signal(signal.SIGINT, previous)
