"""The ``ffntsm sweep`` command: a thin command around :func:`ffntsm_cli.app.sweep.run_sweep`.

It parses the options, shows a progress bar (points done, elapsed, ETA) on a terminal, calls
the library and renders a summary table of the chosen metric per controller. Errors are one
screen on stderr with exit code 1 (also when a point of some controller failed: its row in
sweep.csv says why); an interruption leaves no run directory and exits with 130 (Ctrl-C), or
128 + the signal's number for SIGTERM and SIGHUP (handled like Ctrl-C: the workers are stopped).
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from ffntsm_cli.app.interrupts import signals_interrupt
from ffntsm_cli.cli.console import err, out
from ffntsm_cli.cli.console import fail as _fail
from ffntsm_cli.cli.console import interrupted as _interrupted
from ffntsm_cli.cli.console import num as _num
from ffntsm_cli.model.errors import FfntsmError


def summary_table(result) -> Table:
    """Per controller: points ok/failed, and min/median/max of the metric with its best point."""
    metric = result.spec.metric
    table = Table(title=f"{result.experiment.name}: {metric} over {result.points} point(s) "
                        f"({result.run_dir}/sweep.csv)")
    for head in ("label", "ok", "failed", "min", "median", "max", "point of min"):
        table.add_column(head, justify="left" if head == "label" else "right")
    from ffntsm_cli.app.sweep import controller_labels

    for label in controller_labels(result.experiment):
        rows = [r for r in result.rows if r["label"] == label]
        vals = [(r[metric], r) for r in rows
                if r["status"] == "ok" and isinstance(r[metric], float)
                and math.isfinite(r[metric])]
        ok = sum(r["status"] == "ok" for r in rows)
        if vals:
            vs = sorted(v for v, _ in vals)
            best = min(vals, key=lambda p: p[0])[1]
            where = ", ".join(f"{k}={_num(best[k])}" for k in result.info["axes"])
            cells = [_num(vs[0]), _num(statistics.median(vs)), _num(vs[-1]),
                     f"{best['point']} ({where})"]
        else:
            cells = ["—"] * 4
        table.add_row(label, str(ok), str(len(rows) - ok), *cells)
    return table


def sweep(
    config: Annotated[Path, typer.Argument(help="Experiment file (YAML); its sweep: section is "
                                                "the default spec.")],
    over: Annotated[list[str] | None, typer.Option(
        "--over", help="Swept field PATH=SPEC: a list \\[a,b], a number, linspace(a,b,n), "
                       "logspace(a,b,n), uniform(a,b) or loguniform(a,b) (repeatable; replaces "
                       "the file's over).")] = None,
    mode: Annotated[str | None, typer.Option(
        help="grid (product), zip (side by side) or random (samples draws).")] = None,
    samples: Annotated[int | None, typer.Option(help="Points of a random sweep.")] = None,
    seed: Annotated[int | None, typer.Option(
        help="Seed of a random sweep (default: drawn, and recorded).")] = None,
    metric: Annotated[str | None, typer.Option(
        help="Metric to summarise and plot (a numeric column of metrics.csv).")] = None,
    plot: Annotated[bool | None, typer.Option(
        "--plot/--no-plot", help="Write figures/sweep_<metric>.png.")] = None,
    workers: Annotated[int | None, typer.Option(
        min=1, help="Worker processes (default: every core).")] = None,
    executor: Annotated[str, typer.Option(
        help="process (a process pool), local (this process) or dask.")] = "process",
    scheduler: Annotated[str | None, typer.Option(
        help="Dask scheduler address (default: start a LocalCluster).")] = None,
    chunk: Annotated[int | None, typer.Option(
        min=1, help="Initial states per batch (default: ~10^6 trajectory-steps, at most 1000).")
    ] = None,
    out_dir: Annotated[Path | None, typer.Option(
        "--out", help="Run directory (default output.directory/<name>_sweep).")] = None,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a field of the base config: PATH=VALUE (repeatable).")] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing run.")] = False,
    dry_run: Annotated[bool, typer.Option(
        "--dry-run", help="Validate every point and print the plan; run and write nothing.")
    ] = False,
) -> None:
    """Run an experiment over many values of its fields; write sweep.csv and a figure."""
    if dry_run:
        _dry_run(config, set_ or [], over or [], mode=mode, samples=samples, seed=seed,
                 metric=metric, plot=plot, out_dir=out_dir, force=force, chunk=chunk)
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from ffntsm_cli.app.sweep import run_sweep

    try:
        with signals_interrupt(), \
                Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                      TextColumn("points"), TimeElapsedColumn(), TextColumn("ETA"),
                      TimeRemainingColumn(), console=err, transient=True,
                      disable=not err.is_terminal) as bar:
            task = bar.add_task("sweep", total=None)

            def progress(done, total):
                bar.update(task, completed=done, total=total)

            result = run_sweep(config, set_ or [], over or [], mode=mode, samples=samples,
                               seed=seed, metric=metric, plot=plot, out=out_dir, force=force,
                               executor=executor, workers=workers, scheduler=scheduler,
                               chunk_size=chunk, progress=progress)
    except FfntsmError as exc:
        _fail(exc)
    except KeyboardInterrupt as exc:
        _interrupted(exc)
    out.print(summary_table(result))
    info = result.info
    seed_text = f", seed {info['seed']}" if info["mode"] == "random" else ""
    out.print(f"{info['points']} point(s) ({info['mode']}{seed_text}), {info['tasks']} "
              f"task(s) on {info['executor']} with {info['workers']} worker(s), "
              f"{info['wall_time_s']['total']:.3g} s", highlight=False, markup=False)
    if result.spec.plot and info.get("figure") is None:
        out.print(f"no figure: {result.spec.metric} is NaN at every point", highlight=False,
                  markup=False)
    if not result.ok:
        err.print(f"error: {result.failed} of {len(result.rows)} row(s) failed (status and "
                  f"error in {result.run_dir}/sweep.csv)", markup=False, highlight=False,
                  soft_wrap=True)
        raise typer.Exit(1)


def _dry_run(config, overrides, over, *, mode, samples, seed, metric, plot, out_dir, force,
             chunk) -> None:
    """``ffntsm sweep --dry-run``: the plan of :func:`ffntsm_cli.app.sweep.plan_sweep`."""
    from ffntsm_cli.app.sweep import plan_sweep

    try:
        sp = plan_sweep(config, overrides, over, mode=mode, samples=samples, seed=seed,
                        metric=metric, plot=plot, out=out_dir, force=force,
                        chunk_size=chunk)
    except FfntsmError as exc:
        _fail(exc)
    table = Table(title=f"{sp.experiment.name}: {len(sp.points)} point(s), {sp.spec.mode} "
                        "(dry run: nothing is run or written)")
    for head in ("axis", "values", "first", "last"):
        table.add_column(head, justify="left" if head == "axis" else "right")
    for k, axis in enumerate(sp.axes):
        column = [p[k] for p in sp.points]
        distinct = len({repr(v) for v in column})
        table.add_row(axis.key, str(distinct), _num(column[0]) if column else "—",
                      _num(column[-1]) if column else "—")
    out.print(table)
    seed_text = f", seed {sp.spec.seed}" if sp.spec.mode == "random" else ""
    from ffntsm_cli.app.sweep import controller_labels

    labels = ", ".join(controller_labels(sp.experiment))
    out.print(f"{len(sp.points)} point(s){seed_text} x {len(sp.experiment.controllers)} "
              f"controller(s) ({labels}) in {len(sp.groups)} group(s), {len(sp.tasks)} "
              f"task(s); every point is valid; it would write {sp.run_dir}/sweep.csv",
              highlight=False, markup=False)
