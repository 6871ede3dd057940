"""What ``ffntsm bench`` reports: its timed rows and its targets with their verdicts.

A target compares a number measured in the run (a ratio of two times of the same run, so that
it does not depend on the machine) with a limit; :func:`meets` is the verdict. No verdict is
given on an absolute number (seconds, steps per second): such numbers depend on the machine and
are printed as information only (:func:`information`), beside the CPU's name.
"""

from __future__ import annotations

import math
import operator
import resource
import time
from dataclasses import dataclass, field
from typing import NamedTuple

#: The comparisons a target may use.
OPERATORS = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt}


@dataclass
class Row:
    """One timed method."""

    method: str
    horizon: float
    seconds: float
    per_10s: float
    final: tuple[float, float] = (math.nan, math.nan)
    tv: float = math.nan
    note: str = ""
    extra: dict = field(default_factory=dict)


class Target(NamedTuple):
    """A measured number against its goal: ``ok`` is None when no goal is set."""

    name: str
    value: float
    goal: str
    ok: bool | None

    @property
    def verdict(self) -> str:
        """``YES``, ``NO``, or ``—`` without a goal."""
        return "—" if self.ok is None else "YES" if self.ok else "NO"


def meets(value: float, op: str, limit: float) -> bool:
    """Whether ``value OP limit`` holds (never for a NaN value).

    Raises
    ------
    ValueError
        For an operator outside :data:`OPERATORS`.
    """
    if op not in OPERATORS:
        raise ValueError(f"unknown comparison {op!r}; use one of {', '.join(OPERATORS)}")
    return not math.isnan(value) and bool(OPERATORS[op](value, limit))


def target(name: str, value: float, op: str | None = None, limit: float = math.nan) -> Target:
    """The :class:`Target` ``value OP limit`` (no goal when ``op`` is None)."""
    if op is None:
        return Target(name, value, "none set", None)
    return Target(name, value, f"{op} {limit:g}", meets(value, op, limit))


def ratio(numerator: float, denominator: float) -> float:
    """``numerator / denominator``, NaN when the denominator is not a positive number."""
    return numerator / denominator if denominator > 0 else math.nan


#: Issue 15: one trajectory at most this many times the bare compiled loop ...
SINGLE_TARGET = 1.2
#: ... and a batch of 10^4 at least this fraction of the bare compiled batch loop's speed.
BATCH_TARGET = 0.9


def information(name: str, value: float, machine: str = "") -> Target:
    """An absolute number printed without a verdict (it depends on the machine, named by
    ``machine``)."""
    return Target(name, value, f"none (absolute{', ' + machine if machine else ''})", None)


def engine_targets(single: float, bare: float, batch: float, bare_batch: float,
                   batch_cpu: float = math.nan, bare_batch_cpu: float = math.nan) -> list[Target]:
    """The engine's targets from the seconds of one run.

    Parameters
    ----------
    single, bare : float
        Seconds of one trajectory through ffntsm and through the bare compiled loop.
    batch, bare_batch : float
        Wall seconds of the same batch through ffntsm and through the bare compiled batch loop
        (``prange`` over the trajectories); ``batch_cpu``, ``bare_batch_cpu``: their CPU
        seconds (all threads), for the same ratio on CPU time.

    Returns
    -------
    list of Target
        ``single / bare <= SINGLE_TARGET``; the batch's speed over the bare batch loop's
        speed, ``bare_batch / batch >= BATCH_TARGET``, on wall and on CPU time.
    """
    return [target("single trajectory / bare compiled loop", ratio(single, bare), "<=",
                   SINGLE_TARGET),
            target("batch speed / bare compiled batch loop (wall)", ratio(bare_batch, batch),
                   ">=", BATCH_TARGET),
            target("  same, from CPU time", ratio(bare_batch_cpu, batch_cpu), ">=",
                   BATCH_TARGET)]


def best(fn, repeat: int):
    """``(seconds, result)``: the least wall time of ``repeat`` calls of ``fn`` (at least one)
    and the last call's result."""
    least, out = math.inf, None
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        out = fn()
        least = min(least, time.perf_counter() - t0)
    return least, out


def traced_peak(fn) -> int:
    """The peak of the memory Python allocates while ``fn()`` runs (tracemalloc), bytes: a
    run of its own, since tracing every allocation slows what it traces (the timed runs and
    the bare loops they are compared with run without it)."""
    import tracemalloc

    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def cpu_seconds() -> float:
    """CPU seconds of this process (all threads)."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime
