"""The ``ffntsm bench`` command: runs :func:`ffntsm_cli.app.bench.run_bench` (what is timed and
how is described there) and renders its tables with rich."""

from __future__ import annotations

import math
import os
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from ffntsm_cli.app.bench import Sizes, at_horizon, run_bench
from ffntsm_cli.app.machine import summary_line
from ffntsm_cli.cli.console import err, make_console


def render(result: dict, console) -> None:
    """Print the bench's tables (the result of :func:`ffntsm_cli.app.bench.run_bench`) with
    rich."""
    single = result["single"]
    speed = Table(title="Simulation 2, proposed controller, RK4, dt = 1e-4: time per 10 s of "
                        "simulated time")
    for head in ("method", "horizon (s)", "wall (s)", "per 10 s (s)", "ratio to ffntsm",
                 "note"):
        speed.add_column(head, justify="left" if head in ("method", "note") else "right")
    agree = Table(title="Agreement at each method's horizon with ffntsm's sampled-u and "
                        "continuous-u runs")
    for head in ("method", "final x1", "final x2", "|dx| vs ffntsm", "|dx| vs continuous",
                 "TV(u)", "TV ffntsm"):
        agree.add_column(head, justify="left" if head == "method" else "right")
    for row in result["rows"]:
        ratio = row.per_10s / single.per_10s if math.isfinite(row.per_10s) else math.nan
        speed.add_row(row.method, _g(row.horizon), f"{row.seconds:.3g}", _g(row.per_10s),
                      _g(ratio), row.note)
        fin = np.array(row.final)
        if not np.all(np.isfinite(fin)):
            continue
        (x_s, tv_ref), (x_c, _) = (at_horizon(result[k], row.horizon)
                                   for k in ("sampled", "continuous"))
        agree.add_row(row.method, _g(row.final[0], 8), _g(row.final[1], 8),
                      _g(float(np.max(np.abs(fin - np.array(x_s)))), 2),
                      _g(float(np.max(np.abs(fin - np.array(x_c)))), 2), _g(row.tv, 6),
                      _g(tv_ref, 6))
    console.print(speed)
    console.print(agree)
    goals = Table(title="Targets: ratios of two times of this run (absolute numbers: "
                        "information, no verdict)")
    for head in ("target", "measured", "goal", "met"):
        goals.add_column(head)
    for t in result["targets"]:
        goals.add_row(t.name, _g(t.value), t.goal, t.verdict)
    console.print(goals)
    mem = ", ".join(f"{k}: {v / 2**20:.1f} MiB" for k, v in result["memory"].items())
    console.print(f"peak memory (tracemalloc per ffntsm run; RSS for the process): {mem}",
                  highlight=False)
    note, sec = result["compile"]
    console.print(f"kernel {note} in {sec:.2f} s", highlight=False)
    console.print(summary_line(result["machine"]), highlight=False)
    a, b = (" / ".join(f"{v:.2f}" for v in load) for load in result["load"])
    console.print(f"load average (1 / 5 / 15 min) {a} at the start, {b} at the end, "
                  f"{os.cpu_count()} CPUs: other processes share the cores when it is near or "
                  "above their count; the CPU-time lines say what idle cores would give",
                  highlight=False)


def _g(v, digits=3) -> str:
    return "—" if not (isinstance(v, float | int) and math.isfinite(v)) else f"{v:.{digits}g}"


def bench(quick: Annotated[bool, typer.Option("--quick", help="Shorter horizons, a 10^3 sweep "
                                                                "(about a minute).")] = False,
          no_control: Annotated[bool, typer.Option("--no-control",
                                                   help="Skip python-control.")] = False,
          no_scipy: Annotated[bool, typer.Option("--no-scipy", help="Skip scipy.")] = False,
          no_sweep: Annotated[bool, typer.Option("--no-sweep",
                                                 help="Skip the 10^4 sweep.")] = False,
          no_run: Annotated[bool, typer.Option(
              "--no-run", help="Skip timing `ffntsm run configs/sip_compare.yaml`.")] = False,
          evidence: Annotated[bool, typer.Option(
              "--evidence", help="Also time the evidence of configs/fixed_time_evidence.yaml "
                                 "against the ideal fixed-step batch (a minute or more).")
          ] = False,
          study: Annotated[bool, typer.Option(
              "--study", help="Also time `ffntsm run configs/sip_robustness.yaml` (the Monte "
                              "Carlo study and ablation) against the bare batch loop (a few "
                              "minutes).")] = False,
          ) -> None:
    """Time the engine on Simulation 2 against python-control, scipy and plain Python.

    python-control comes with pip install 'ffntsm_cli\\[bench]'.
    """
    result = run_bench(Sizes.quick() if quick else Sizes(), control=not no_control,
                       scipy=not no_scipy, sweep=not no_sweep, run_command=not no_run,
                       evidence=evidence, study=study, log=lambda m: err.print(m, highlight=False))
    render(result, make_console(pipe_width=150))  # the speed table is wider than 120


def main() -> None:
    """``python benchmarks/bench.py``: the same as ``ffntsm bench``."""
    typer.run(bench)
