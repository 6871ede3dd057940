"""A run's missing kernels compiled in child processes while the main process goes on (issue 15).

A cold run (an empty kernel cache) used to spend nearly all its time compiling its kernels one
after another on one core. :func:`ahead` takes the kernels a run will need, known before it
runs (:func:`ffntsm_cli.engine.kernel_choice.kernel_need`,
:func:`ffntsm_cli.engine.joint_kernels.kernel_need`: each a
:class:`~ffntsm_cli.engine.kernels.Need`, the generated module's name and source and its
warm-up), drops those already in the cache, and hands the others to at most
:func:`workers` child processes (``python -m ffntsm_cli.engine.compile_ahead``), in the order
the run needs them, dealt out in turn. Each child builds its share with the very call the main
process would make, :func:`ffntsm_cli.engine.kernels.load_source` (same source, same warm-up,
the kernel's cross-process lock :func:`ffntsm_cli.model.cache.building` held while it writes
the cache) and says ``done <name>`` after each. The main process runs on; when it needs a
kernel a child is building, :func:`~ffntsm_cli.engine.kernels.load_source` waits for that
child's word (:data:`ffntsm_cli.engine.kernels.PENDING`), then takes the lock and loads the
kernel from the cache. The kernels are the same files a serial run writes, so the results are
the same bytes.

A child that fails, is killed or never starts gives its remaining kernels back: the main
process then compiles them itself, as without children, and the run goes on. Leaving the
block (the end of the run, an error, Ctrl-C, SIGTERM) stops every child still running and
waits for it, so no process is left behind. When every kernel is cached (a warm run) no child
is started. By default there is one child per idle core (measured over 0.1 s when kernels are
missing: :func:`idle_cores`), and none when fewer than two cores are idle: on busy cores a
child's start-up (a Python with numpy and numba, 1.5-2 s of CPU) is only added to the same
compile work (with Linux's autogroup scheduling the cores are shared between sessions, not
processes: on a busy machine a run's children get no more CPU than the run alone).
``FFNTSM_COMPILE_WORKERS=0`` turns this off (every kernel compiled by the main process, one
after another); ``FFNTSM_COMPILE_WORKERS=N`` starts up to N children whatever the load.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import os
import pickle
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from ffntsm_cli.engine import kernels
from ffntsm_cli.model import cache

#: Environment variable: the most child processes compiling kernels (``0``: none, the main
#: process compiles every kernel itself; default: the idle cores, :func:`workers`).
WORKERS_ENV = "FFNTSM_COMPILE_WORKERS"
#: Without ``$FFNTSM_COMPILE_WORKERS``, children only when at least this many cores are idle.
MIN_IDLE = 2
#: The command of a child (it reads its kernels on stdin); tests replace it.
COMMAND = (sys.executable, "-m", "ffntsm_cli.engine.compile_ahead")


def workers(needed: int) -> int:
    """How many children compile ``needed`` kernels: ``$FFNTSM_COMPILE_WORKERS`` when set (0,
    or not a whole number: none), else the idle cores now (:func:`idle_cores`), rounded, or
    none when fewer than :data:`MIN_IDLE` are idle (children on busy cores only add their
    start-up to the work: the main process compiles as fast alone); at most ``needed``."""
    if needed <= 0:
        return 0
    text = os.environ.get(WORKERS_ENV, "").strip()
    if text:
        try:
            most = int(text)
        except ValueError:
            most = 0
    else:
        most = math.floor(idle_cores() + 0.5)
        most = most if most >= MIN_IDLE else 0
    return max(0, min(most, needed))


def idle_cores(seconds: float = 0.1) -> float:
    """The cores idle over the next ``seconds`` (Linux: ``/proc/stat``'s idle and iowait
    share of all CPU time, times ``os.cpu_count()``; elsewhere ``os.cpu_count()`` less the
    1-minute load average). The load average lags a minute behind: a command just ended would
    make idle cores look busy; the sample does not."""
    cores = os.cpu_count() or 1
    first = _cpu_times()
    if first is not None:
        time.sleep(seconds)
        second = _cpu_times()
        if second is not None and second[1] > first[1]:
            return cores * (second[0] - first[0]) / (second[1] - first[1])
    try:
        return cores - os.getloadavg()[0]
    except (AttributeError, OSError):  # pragma: no cover - not POSIX
        return float(cores)


def _cpu_times() -> tuple[int, int] | None:
    """``(idle + iowait, total)`` jiffies of all CPUs from ``/proc/stat``, or None."""
    try:
        with open("/proc/stat", encoding="ascii") as f:
            fields = [int(v) for v in f.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    return (fields[3] + fields[4], sum(fields)) if len(fields) == 8 else None


def cached(base: Path, name: str) -> bool:
    """True when the kernel module ``name`` and numba's index of it are in the cache ``base``
    (a damaged entry is repaired by the process that loads it, as always)."""
    return (base / f"{name}.py").is_file() and any((base / "__pycache__").glob(f"{name}.*.nbi"))


@contextlib.contextmanager
def ahead(needs):
    """Compile the kernels ``needs`` (:class:`~ffntsm_cli.engine.kernels.Need` or None, in the
    order the run needs them) that the cache lacks in child processes, while the block runs.

    Yields
    ------
    list of Child
        The children started (empty for a warm run, or with ``FFNTSM_COMPILE_WORKERS=0``).
    """
    children = []
    try:
        children = _start(needs)
        yield children
    finally:
        for child in children:
            child.stop()


def _start(needs) -> list:
    seen, todo = set(), []
    for need in needs:
        if need is not None and need.name not in seen:
            seen.add(need.name)
            todo.append(need)
    if not todo or os.environ.get(WORKERS_ENV, "").strip() == "0":
        return []
    try:
        base = kernels.cache_dir()
    except cache.CacheError:
        return []  # the main process reports it when it loads its first kernel
    todo = [need for need in todo if not cached(base, need.name)]
    n = workers(len(todo))  # a warm run (nothing missing) does not even sample the cores
    return [Child(todo[i::n], base) for i in range(n)]


class Child:
    """One child process compiling ``share`` (a list of Need) into the cache ``base``.

    Each kernel of the share has an event in :data:`ffntsm_cli.engine.kernels.PENDING`, set
    when the child says it is done with it, or when the child ends without a word on it.
    """

    def __init__(self, share, base: Path):
        self.share = list(share)
        self.events = {need.name: threading.Event() for need in self.share}
        self.built: list[str] = []
        for name, event in self.events.items():
            kernels.PENDING[name] = event
        env = dict(os.environ, **{cache.CACHE_ENV: str(base), WORKERS_ENV: "0"})
        try:
            self.process = subprocess.Popen(COMMAND, stdin=subprocess.PIPE,
                                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                            env=env)
        except OSError:
            self.process = None
            self._release()
            return
        self.thread = threading.Thread(target=self._talk, daemon=True)
        self.thread.start()

    def _talk(self) -> None:
        """Send the share, then read the child's words until it ends."""
        try:
            payload = [(need.name, need.src, need.warm, need.key) for need in self.share]
            pickle.dump(list(sys.path), self.process.stdin)
            pickle.dump(payload, self.process.stdin)
            self.process.stdin.close()
            for line in self.process.stdout:
                word, _, name = line.decode(errors="replace").strip().partition(" ")
                if word in ("done", "failed"):
                    if word == "done":
                        self.built.append(name)
                    self._release(name)
        except (OSError, pickle.PicklingError, ValueError):
            pass  # the child died, or a warm-up cannot be sent: the main process builds it
        finally:
            self._release()

    def _release(self, name: str | None = None) -> None:
        """Set the event of ``name`` (all of them: None) and drop it from PENDING."""
        for key in [name] if name is not None else list(self.events):
            event = self.events.get(key)
            if event is not None:
                if kernels.PENDING.get(key) is event:
                    del kernels.PENDING[key]
                event.set()

    def stop(self) -> None:
        """Terminate the child if it still runs, wait for it, release its kernels."""
        if self.process is not None:
            if len(self.built) == len(self.share):  # all done: let it exit by itself
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self.process.wait(2.0)
            if self.process.poll() is None:
                self.process.terminate()
                try:
                    self.process.wait(5.0)
                except subprocess.TimeoutExpired:
                    self.process.kill()
                    self.process.wait()
            self.thread.join(5.0)
            for stream in (self.process.stdin, self.process.stdout):
                with contextlib.suppress(OSError):
                    stream.close()
        self._release()


def main() -> int:
    """A child: read ``sys.path`` and the kernels on stdin, build each
    (:func:`~ffntsm_cli.engine.kernels.load_source`), print ``done <name>`` or
    ``failed <name>`` after each."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the terminal's Ctrl-C: the parent stops us
    stdin = sys.stdin.buffer
    path = pickle.load(stdin)
    sys.path[:0] = [p for p in path if p not in sys.path]
    from ffntsm_cli.model import jit

    for name, src, warm, key in pickle.load(stdin):
        try:
            for used in sorted(set(re.findall(r"^from ([\w.]+) import", src, re.MULTILINE))):
                importlib.import_module(used)  # the plugin's jitable helpers register on import
            jit.register_all()  # what the main process had done before it loaded a kernel
            module, why = kernels.load_source(name, src, warm, key)
        except Exception as exc:  # noqa: BLE001 - the parent compiles it itself
            module, why = None, repr(exc)
        if module is None:
            print(f"{name}: {why}", file=sys.stderr, flush=True)
        print("done" if module is not None else "failed", name, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
