"""Stop signals: SIGTERM and SIGHUP handled like Ctrl-C, and none lost while workers start.

* :func:`signals_interrupt`: while the block runs, the first SIGTERM (``kill``, systemd, batch
  schedulers, CI) or SIGHUP (a closed terminal) raises :class:`Terminated`, a
  ``KeyboardInterrupt``, in the main thread, so that every cleanup that runs on Ctrl-C (the
  kernel's abort flag, stopping worker processes, removing a staged run directory,
  :func:`ffntsm_cli.app.rundir.staged_dir`) runs for them too. A second signal of the two while
  that cleanup runs is ignored (SIGKILL cannot be caught;
  :func:`ffntsm_cli.app.rundir.sweep_leftovers`
  cleans up after it).
* :func:`deferred_stop_signals` (or :meth:`Deferred.start` ... :meth:`Deferred.deliver`, for a
  span that is not one block): while worker processes start (a Dask ``LocalCluster`` can take
  tens of seconds on a loaded machine, and must not be left half-started), or while a Dask
  client waits for its tasks (a ``KeyboardInterrupt`` raised in distributed's own code, e.g.
  its ``gc.callbacks`` hook or a ``__del__``, is swallowed), SIGINT, SIGTERM and SIGHUP are
  only recorded (an ignored one stays ignored); the caller polls :attr:`Deferred.received`,
  and :meth:`Deferred.deliver` acts on the first one once the caller has cleaned up
  (:class:`ffntsm_cli.app.executors.DaskExecutor`).
* :func:`ignore_sigint`: what a worker process calls once it runs, so that the terminal's
  Ctrl-C, which reaches the whole process group, stops only the parent, which stops the
  workers (they printed tracebacks). A worker still starting has Python's default handler.
* :func:`describe` and :func:`exit_code`: what the one line of an interrupted command says, and
  its exit code ``128 + signum`` (the command line prints it:
  :func:`ffntsm_cli.cli.console.interrupted`).

Signal handlers can only be set in the main thread; elsewhere the context managers are no-ops.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

#: The signals that stop a command.
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, name))
#: The signals turned into :class:`Terminated` (SIGHUP only where it exists).
SIGNALS = tuple(s for s in STOP_SIGNALS if s != signal.SIGINT)


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where Ctrl-C raises ``KeyboardInterrupt``.

    Parameters
    ----------
    signum : int
        The signal's number; the command exits with ``128 + signum``, the shell's convention.
    """

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    @property
    def exit_code(self) -> int:
        """``128 + signum``."""
        return 128 + self.signum


def exit_code(exc: KeyboardInterrupt) -> int:
    """The exit code of an interruption: ``128 + signum`` (130 for Ctrl-C)."""
    return exc.exit_code if isinstance(exc, Terminated) else 128 + signal.SIGINT


def describe(exc: KeyboardInterrupt) -> str:
    """``interrupted`` (Ctrl-C) or ``terminated by SIGTERM``, for the one line on stderr."""
    return f"terminated by {exc}" if isinstance(exc, Terminated) else "interrupted"


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def signals_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP raise :class:`Terminated` (once; SIGINT keeps
    raising ``KeyboardInterrupt``, and is recorded when Python's default handler had it); the
    previous handlers come back afterwards. A signal received is raised again when the block
    ends without its exception (:func:`raise_if_stopped`). Outside the main thread (where
    Python cannot install handlers) the block runs unchanged."""
    if not _main_thread():
        yield
        return
    fired, interrupted = [], []

    def handler(signum, frame):
        if not fired:
            fired.append(signum)
            raise Terminated(signum)

    def interrupt(signum, frame):  # Python's default_int_handler, which also records
        interrupted.append(signum)
        raise KeyboardInterrupt

    previous = {s: signal.signal(s, handler) for s in SIGNALS}
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not ignored, not own
        previous[signal.SIGINT] = signal.signal(signal.SIGINT, interrupt)
    _FIRED.extend((fired, interrupted))
    try:
        yield
        raise_if_stopped()  # an exception that something swallowed: the block must not succeed
    finally:
        _FIRED[:] = [f for f in _FIRED if f is not fired and f is not interrupted]
        for s, h in previous.items():
            signal.signal(s, h)


#: The signals received by the :func:`signals_interrupt` blocks now running (one list each).
_FIRED: list[list[int]] = []


def raise_if_stopped() -> None:
    """Raise :class:`Terminated` (``KeyboardInterrupt`` for SIGINT) again when a
    :func:`signals_interrupt` block got its stop signal but the exception did not come
    through: Python runs a handler at whatever bytecode the main thread is at, and an
    exception raised inside a ``__del__``, a weakref or a ``gc.callbacks`` hook is printed and
    dropped. Called before a run directory is published (:func:`ffntsm_cli.app.rundir.
    staged_dir`) and when the block ends, so that a stop signal can never end in a complete
    run and exit status 0."""
    for fired in _FIRED:
        if fired:
            raise KeyboardInterrupt if fired[0] == signal.SIGINT else Terminated(fired[0])


class Deferred:
    """The stop signals received while deferred (first one first).

    :meth:`start` puts a handler on SIGINT, SIGTERM and SIGHUP that only records the signal;
    :meth:`end` puts the previous handlers back; :meth:`deliver` ends and acts on the first
    signal received. Outside the main thread (where Python cannot install handlers) nothing is
    deferred.
    """

    def __init__(self):
        self.received: list[int] = []
        self._previous: dict = {}

    def _record(self, signum, frame) -> None:
        self.received.append(signum)

    def start(self) -> Deferred:
        """Record the stop signals from now on instead of acting on them (no-op when already
        started, or outside the main thread; a signal that is ignored, ``SIG_IGN``, stays
        ignored); returns ``self``."""
        if not self._previous and _main_thread():
            self._previous = {s: signal.signal(s, self._record) for s in STOP_SIGNALS
                              if signal.getsignal(s) is not signal.SIG_IGN}
        return self

    def end(self) -> None:
        """Put back the handlers that :meth:`start` replaced (idempotent)."""
        previous, self._previous = self._previous, {}
        for s, handler in previous.items():
            signal.signal(s, handler)

    def deliver(self) -> None:
        """:meth:`end`, then act on the first signal received, once, as its handler outside
        would (``KeyboardInterrupt``, :class:`Terminated`, or the default action); no-op
        without one. Inside another deferral (its handler is back), the signal is raised here
        as ``KeyboardInterrupt`` or :class:`Terminated`: recorded again, it would be lost to
        this caller."""
        self.end()
        if not self.received:
            return
        signum = self.received[0]
        self.received.clear()
        if isinstance(getattr(signal.getsignal(signum), "__self__", None), Deferred):
            raise KeyboardInterrupt if signum == signal.SIGINT else Terminated(signum)
        signal.raise_signal(signum)


@contextmanager
def deferred_stop_signals() -> Iterator[Deferred]:
    """Remember the stop signals that arrive while the block runs instead of acting on them.

    Yields
    ------
    Deferred
        Its ``received`` list says which arrived; call :meth:`Deferred.deliver` once what the
        block started is stopped (or kept).
    """
    deferred = Deferred().start()
    try:
        yield deferred
    finally:
        deferred.end()


def ignore_sigint() -> None:
    """Ignore SIGINT in this process (a worker: its parent stops it); no-op outside the main
    thread, where handlers cannot be set."""
    if _main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
