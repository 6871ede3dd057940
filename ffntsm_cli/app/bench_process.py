"""``ffntsm bench``: the commands timed as new processes, against the import of their
dependencies in a new process, in the same run.

* ``ffntsm run configs/sip_compare.yaml``: cold (the kernel cache, ``FFNTSM_KERNEL_CACHE``,
  an empty temporary directory: every kernel compiled, by child processes:
  :mod:`ffntsm_cli.engine.compile_ahead`), warm (the same cache again, best of the reruns),
  and cold again without the children (``FFNTSM_COMPILE_WORKERS=0``, :data:`SERIAL`);
* the import of ffntsm's dependencies (:data:`DEPENDENCIES`) by a new Python process, best of
  :data:`FLOOR_REPEAT`: the yardstick of the warm run (:data:`WARM_TARGET`);
* ``ffntsm sweep`` of 10^4 initial states (:data:`SWEEP_ARGS`), with the full sweep;
* writing Figures 3-6 in the bench's process (:mod:`ffntsm_cli.app.figure_timing`).

The targets are ratios of two times of the same run: warm run / import floor
<= :data:`WARM_TARGET`, cold run / warm run <= :data:`COLD_TARGET`; the sweep's seconds are
information (no verdict on an absolute number).
"""

from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

from ffntsm_cli.app.bench_table import Row, information, ratio, target
from ffntsm_cli.engine import compile_ahead

#: What the dependency floor imports, in a new process (matplotlib: what ffntsm draws with).
DEPENDENCIES = ("import numpy, matplotlib.figure, matplotlib.backends.backend_agg, pydantic, "
                "yaml, rich, typer, numba")
#: Best of this many imports.
FLOOR_REPEAT = 5
#: Issue 15: a warm ``ffntsm run configs/sip_compare.yaml`` at most this many times the floor ...
WARM_TARGET = 1.5
#: ... and a cold one at most this many times the warm one.
COLD_TARGET = 2.0
#: The environment of the cold run without child processes (the build before issue 15).
SERIAL = {"FFNTSM_COMPILE_WORKERS": "0"}
#: ``ffntsm sweep`` over a 100 x 100 grid of initial states of Simulation 2, 10 s at 1 ms.
SWEEP_ARGS = ["--workers", "2", "--over", "initial_state.x1=linspace(-1.2, 1.2, 100)",
              "--over", "initial_state.x2=linspace(-1, 1, 100)",
              "--set", "simulation.dt=0.001", "--set", "simulation.t_final=10", "--no-plot",
              "--force"]


def find_config(name: str = "sip_compare.yaml") -> Path | None:
    """``configs/<name>`` of the repository this package runs from, else of the current
    directory (None when neither has it)."""
    for base in (Path(__file__).resolve().parents[2], Path.cwd()):
        if (base / "configs" / name).is_file():
            return base / "configs" / name
    return None


class Timing(NamedTuple):
    """Wall seconds and CPU seconds (user + system, the process and every descendant it
    waited for) of one command."""

    wall: float
    cpu: float


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def best(timings) -> Timing:
    """The least wall and the least CPU seconds of several timings (each its own best)."""
    timings = list(timings)
    return Timing(min(t.wall for t in timings), min(t.cpu for t in timings))


def time_command(args: list[str], cache: Path, ok_codes=(0,), env=None) -> Timing:
    """Wall and CPU seconds of ``python -m ffntsm_cli ARGS`` as a new process, with the kernel
    cache at ``cache`` (and the variables ``env`` set). The CPU seconds do not depend on what
    else the cores run (much less than the wall seconds do): they are what the command costs
    on idle cores (the kernels compiled by child processes included).

    Raises
    ------
    RuntimeError
        When the command exits with a code not in ``ok_codes`` (its last stderr line).
    """
    env = {**os.environ, **(env or {}), "FFNTSM_KERNEL_CACHE": str(cache)}
    t0, c0 = time.perf_counter(), _children_cpu()
    res = subprocess.run([sys.executable, "-m", "ffntsm_cli", *args], env=env,
                         capture_output=True, text=True)
    sec, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if res.returncode not in ok_codes:
        last = (res.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise RuntimeError(f"ffntsm {' '.join(args)} failed: {last}")
    return Timing(sec, cpu)


def time_run(config: Path, cache: Path, out: Path, env=None) -> Timing:
    """Wall and CPU seconds of ``ffntsm run CONFIG --out OUT --force`` (see
    :func:`time_command`)."""
    return time_command(["run", str(config), "--out", str(out), "--force"], cache, env=env)


def dependency_floor(repeat: int = FLOOR_REPEAT) -> Timing:
    """Best wall and best CPU seconds of a new process that imports :data:`DEPENDENCIES` (the
    environment of :func:`time_command`, threads as they come)."""
    from ffntsm_cli.app.figure_timing import import_floor

    return Timing(*import_floor(repeat, DEPENDENCIES, one_thread=False))


def process_targets(cold: Timing, warm: Timing, floor: Timing) -> list:
    """The targets of the warm and the cold run: warm / dependency import
    <= :data:`WARM_TARGET` and cold / warm <= :data:`COLD_TARGET`, on wall seconds and, the
    same limits, on CPU seconds (what idle cores would give: the wall ratios move with the
    load of the machine, the CPU ones much less)."""
    return [target("run sip_compare.yaml warm / dependency import", ratio(warm.wall, floor.wall),
                   "<=", WARM_TARGET),
            target("  same, from CPU time", ratio(warm.cpu, floor.cpu), "<=", WARM_TARGET),
            target("run sip_compare.yaml cold / warm", ratio(cold.wall, warm.wall), "<=",
                   COLD_TARGET),
            target("  same, from CPU time", ratio(cold.cpu, warm.cpu), "<=", COLD_TARGET)]


def process_part(config: Path, repeat: int, sweep: bool, log=print,
                 machine: str = "") -> tuple[list, list]:
    """The rows and targets of the commands timed as new processes, and of the figures.

    Parameters
    ----------
    config : Path
        ``configs/sip_compare.yaml`` (its ``sip_proposed.yaml`` beside it is swept).
    repeat : int
        Reruns of the warm run (at least 2) and of the figures.
    sweep : bool
        Also time ``ffntsm sweep`` of 10^4 initial states.
    log : callable
        Progress lines.
    machine : str
        The CPU's name, beside the absolute numbers (printed without a verdict).

    Returns
    -------
    (list of Row, list of Target)
    """
    proposed = config.with_name("sip_proposed.yaml")
    rows, targets = [], []
    with tempfile.TemporaryDirectory() as tmp:
        log("timing `ffntsm run` as a new process: cold, then warm")
        children = compile_ahead.workers(4)  # what the cold run starts at this load
        cold = time_run(config, Path(tmp) / "cache", Path(tmp) / "run")
        warm = best(time_run(config, Path(tmp) / "cache", Path(tmp) / "run")
                    for _ in range(max(2, repeat)))
        serial = time_run(config, Path(tmp) / "cache-serial", Path(tmp) / "run", SERIAL)
        floor = dependency_floor()
        swept = (time_command(["sweep", str(proposed), "--out", str(Path(tmp) / "sweep"),
                               *SWEEP_ARGS], Path(tmp) / "cache")
                 if sweep and proposed.is_file() else None)
    rows.append(Row("ffntsm run configs/sip_compare.yaml, cold", 10.0, cold.wall, math.nan,
                    note="a new process, FFNTSM_KERNEL_CACHE an empty temporary directory: "
                         f"4 kernels compiled, by {children} child processes (0: the "
                         f"cores are busy, compile_ahead.workers); CPU {cold.cpu:.2f} s"))
    rows.append(Row("ffntsm run configs/sip_compare.yaml, cold, serial", 10.0, serial.wall,
                    math.nan, note="the same with FFNTSM_COMPILE_WORKERS=0: the 4 kernels "
                                   f"compiled one after another; CPU {serial.cpu:.2f} s"))
    rows.append(Row("ffntsm run configs/sip_compare.yaml, warm", 10.0, warm.wall, math.nan,
                    note=f"a new process, kernels cached (best of {max(2, repeat)}); CPU "
                         f"{warm.cpu:.2f} s"))
    rows.append(Row("import of ffntsm's dependencies", math.nan, floor.wall, math.nan,
                    note=f"a new process, best of {FLOOR_REPEAT}: python -c '{DEPENDENCIES}'; "
                         f"CPU {floor.cpu:.2f} s"))
    targets += process_targets(cold, warm, floor)
    targets.append(information("run sip_compare.yaml cold serial / warm (wall)",
                               ratio(serial.wall, warm.wall)))
    if swept is not None:
        rows.append(Row("ffntsm sweep sip_proposed.yaml, 100 x 100 initial states", 10.0,
                        swept.wall, math.nan,
                        note="a new process: validation, 2 workers, sweep.csv; dt = 0.001"))
        targets.append(information("ffntsm sweep of 10^4 initial states x 10 s, wall (s)",
                                   swept.wall, machine))
    from ffntsm_cli.app import figure_timing as ft

    figs = ft.time_figures(config, repeat=repeat)
    (wall, cpu), (full, _), (_, floor) = figs["decimated"], figs["full"], figs["imports"]
    rows.append(Row(f"figures 3-6 ({figs['files']} PNG)", 10.0, wall, math.nan,
                    note=f"CPU {cpu:.2f} s = {cpu / floor:.2f}x the import of numpy + "
                    f"matplotlib + Pillow in a new process ({floor:.2f} s CPU); every "
                    f"sample drawn: {full:.2f} s; target {ft.TARGET_SECONDS:g} s where "
                    f"that import took {ft.FLOOR_SECONDS:g} s (2-core AMD EPYC)"))
    targets.append(target("figures 3-6 (4 PNG) CPU / import floor", cpu / floor, "<=",
                          ft.RATIO_TARGET))
    return rows, targets
