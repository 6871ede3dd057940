"""The ``ffntsm`` command: thin typer commands that parse options, call the library and render
the result with rich. Errors go to stderr as one-screen messages with exit code 1."""

from __future__ import annotations

import atexit
import contextlib
import os
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from ffntsm_cli.app.interrupts import STOP_SIGNALS, signals_interrupt
from ffntsm_cli.cli.console import err, out, printable
from ffntsm_cli.cli.console import fail as _fail
from ffntsm_cli.cli.console import interrupted as _interrupted
from ffntsm_cli.cli.console import num as _num
from ffntsm_cli.model.errors import FfntsmError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Experiment runner for fast fixed-time nonsingular terminal "
                       "sliding-mode control (FFNTSM).")

ConfigArg = Annotated[Path, typer.Argument(help="Experiment file (YAML).")]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", help="Override a field: PATH=VALUE, e.g. controllers.0.alpha1=2.5 (repeatable).")]


@contextlib.contextmanager
def _progress_bars():
    """``progress(label, fraction)`` drawing one transient bar per label on stderr when it is
    a terminal; None (no progress reported) otherwise, without importing rich.progress (about
    0.1 s of a run)."""
    if not err.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn(),
                  console=err, transient=True) as bar:
        tasks = {}

        def progress(label, frac):
            if label not in tasks:
                tasks[label] = bar.add_task(label, total=1.0)
            bar.update(tasks[label], completed=frac)

        yield progress


@app.command()
def run(config: ConfigArg,
        out_dir: Annotated[Path | None, typer.Option("--out", help="Run directory.")] = None,
        set_: SetOpt = None,
        force: Annotated[bool, typer.Option("--force", help="Replace an existing run.")] = False,
        workers: Annotated[int | None, typer.Option(
            min=1, help="Monte Carlo study (uncertainty:): worker processes (default: every "
                        "core).")] = None,
        executor: Annotated[str, typer.Option(
            help="Monte Carlo study: process (a process pool), local (this process) or "
                 "dask.")] = "process",
        scheduler: Annotated[str | None, typer.Option(
            help="Monte Carlo study: Dask scheduler address (default: a LocalCluster).")
        ] = None,
        chunk: Annotated[int | None, typer.Option(
            min=1, help="Monte Carlo study: samples per batch (default: ~10^6 "
                        "trajectory-steps, at most 1000).")] = None,
        ) -> None:
    """Run an experiment and write metrics, time series, figures and tables (and, with an
    uncertainty: section, robustness.csv and robustness_summary.csv)."""
    from ffntsm_cli.app.runner import run_experiment

    try:
        with signals_interrupt(), _progress_bars() as progress:
            result = run_experiment(config, set_ or [], out_dir, force, progress,
                                    executor=executor, workers=workers, scheduler=scheduler,
                                    chunk_size=chunk)
    except FfntsmError as exc:
        _fail(exc)
    except KeyboardInterrupt as exc:
        _interrupted(exc)
    table = Table(title=f"{result.experiment.name}: metrics ({result.run_dir}/metrics.csv)")
    cols = ["label", "status", "convergence_time", "t_max", "tv", "effort_l2_samples",
            "max_abs_u", "steady_rms_e1"]
    heads = ["label", "status", "T conv (s)", "T_max (s)", "TV", "effort", "max|u|", "rms e1"]
    for c, head in zip(cols, heads, strict=True):
        table.add_column(head, justify="left" if c in cols[:2] else "right")
    for row in result.rows:
        table.add_row(*[_num(row.get(c)) for c in cols])
    out.print(table)
    if result.robustness is not None:
        out.print(robustness_table(result.robustness))
    out.print(f"wrote {result.run_dir}: {written(result.run_dir)}", highlight=False,
              markup=False)
    for exc in result.failures.values():
        err.print(printable(f"error: {exc}"), markup=False, highlight=False, soft_wrap=True)
    if not result.ok:
        raise typer.Exit(1)


def robustness_table(study) -> Table:
    """The Monte Carlo summary per controller: samples, failures, the share held in the band,
    and the median and p95 of the convergence time."""
    table = Table(title=f"Monte Carlo: {study.samples} samples (robustness_summary.csv)")
    cols = ["label", "samples", "failed", "share_held", "convergence_time_p50",
            "convergence_time_p95", "tv_p50"]
    heads = ["label", "samples", "failed", "held in band", "T conv p50", "T conv p95",
             "TV p50"]
    for c, head in zip(cols, heads, strict=True):
        table.add_column(head, justify="left" if c == "label" else "right")
    for row in study.summary:
        table.add_row(*[_num(row.get(c)) for c in cols])
    return table


def written(run_dir: Path) -> str:
    """What a run directory holds, for the line after the table: the files, then each
    folder with its number of files (``figures/ (4)``)."""
    entries = sorted(run_dir.iterdir(), key=lambda p: (p.is_dir(), p.name))
    return ", ".join(f"{p.name}/ ({sum(1 for _ in p.iterdir())})" if p.is_dir() else p.name
                     for p in entries)


@app.command()
def validate(config: ConfigArg, set_: SetOpt = None) -> None:
    """Check an experiment file without running it."""
    from ffntsm_cli.config import load_experiment

    try:
        exp, _ = load_experiment(config, set_ or [])
    except FfntsmError as exc:
        _fail(exc)
    out.print(f"{config}: valid ({len(exp.controllers)} controller(s), plant {exp.plant.type})",
              highlight=False)


@app.command("list")
def list_plugins() -> None:
    """List the installed plants, controllers, estimators (parameters, defaults) and report
    plugins."""
    from ffntsm_cli.model import registry

    try:
        groups = [(registry.PLANTS, "plant"), (registry.CONTROLLERS, "controller"),
                  (registry.ESTIMATORS, "estimator")]
        for group, kind in groups:
            table = Table(title=f"{kind}s ({group})")
            table.add_column("type")
            table.add_column("class")
            table.add_column("parameters (defaults)")
            for name, cls in registry.plugins(group).items():
                fields = []
                for fname, f in cls.Params.model_fields.items():
                    if fname in ("label", "source", "note"):
                        continue
                    key = f.alias or fname
                    default = f.get_default(call_default_factory=True)
                    shown = _num(default) if isinstance(default, float) else default
                    fields.append(key if f.is_required() else f"{key}={shown}")
                table.add_row(name, f"{cls.__module__}:{cls.__name__}", ", ".join(fields))
            out.print(table)
        table = Table(title=f"reports ({registry.REPORTS})")
        for head in ("name", "class", "writes"):
            table.add_column(head)
        for name, cls in registry.plugins(registry.REPORTS).items():
            table.add_row(name, f"{cls.__module__}:{cls.__name__}", cls.writes)
        out.print(table)
    except FfntsmError as exc:
        _fail(exc)


from ffntsm_cli.cli.bound import bound as _bound  # noqa: E402

app.command("bound")(_bound)
from ffntsm_cli.cli.sweep import sweep as _sweep  # noqa: E402

app.command("sweep")(_sweep)

from ffntsm_cli.cli.bench import bench as _bench  # noqa: E402

app.command("bench")(_bench)
from ffntsm_cli.cli.verify import verify as _verify  # noqa: E402

app.command("verify")(_verify)
from ffntsm_cli.cli.export import export as _export  # noqa: E402

app.command("export")(_export)


#: The exit codes of an interrupted command, ``128 + signum`` (130 for Ctrl-C); no other exit
#: uses them.
INTERRUPTED = frozenset(128 + s for s in STOP_SIGNALS)


def main() -> None:
    """Console-script entry point.

    An interrupted command (exit code in :data:`INTERRUPTED`) has stopped its workers and
    removed what it staged before it printed its one line; it then ends at once
    (:func:`_exit_now`). The interpreter's teardown collected a large sweep's objects for
    seconds on a loaded machine, and ran the ``__del__`` methods of a Dask client stopped
    mid-way (its close waited 60 s for a loop that the exit had stopped, then printed
    ``TimeoutError``).
    """
    try:
        app()
    except FfntsmError as exc:  # pragma: no cover - commands handle their own
        for line in exc.lines:
            print(line, file=sys.stderr)
        sys.exit(1)
    except SystemExit as exc:
        if exc.code in INTERRUPTED:
            _exit_now(exc.code)
        raise


def _exit_now(code: int) -> None:
    """End the process with ``code`` after the exit handlers (``atexit``: multiprocessing's
    clean-up of its semaphores and children, logging's flush), without the rest of the
    interpreter's teardown (joining threads, collecting objects): ``os._exit``."""
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more to write
            pass
    os._exit(code)
