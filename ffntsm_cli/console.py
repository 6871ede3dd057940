"""The consoles and small renderers shared by the commands (stdout tables, stderr errors)."""

from __future__ import annotations

import math
import os

import typer
from rich.console import Console

from ffntsm_cli.errors import FfntsmError

#: Width of the tables written to a file or a pipe (a terminal uses its own width).
PIPE_WIDTH = 120


def make_console(pipe_width: int = PIPE_WIDTH, **kwargs) -> Console:
    """A rich Console that is ``pipe_width`` columns wide when it writes to a file or a pipe
    (rich would use 80 and cut table cells short); a terminal keeps its own width."""
    console = Console(**kwargs)
    if not console.is_terminal and "COLUMNS" not in os.environ:
        console.width = pipe_width
    return console


out = make_console()
err = make_console(stderr=True)


def fail(exc: FfntsmError) -> None:
    """Print an error on stderr, one screen, ``error:`` first, and exit with code 1."""
    for i, line in enumerate(exc.lines):
        err.print(("error: " if i == 0 else "  ") + line, markup=False, highlight=False,
                  soft_wrap=True)
    raise typer.Exit(1)


def num(v) -> str:
    """A table cell: 4 significant digits for floats, a dash for NaN."""
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.4g}"
    return str(v)
