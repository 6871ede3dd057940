"""Figure file names: the formats a figure can be written in and the check of a file name.

Shared by ``output.figures`` (:mod:`ffntsm_cli.config.models`) and ``uncertainty.figures``
(:mod:`ffntsm_cli.config.uncertainty`).
"""

from __future__ import annotations

import re

#: Formats a figure can be written in: its file name's extension, or ``output.format``.
FIGURE_FORMATS = ("png", "pdf", "svg")
FIGURE_NAME = re.compile(r"^[A-Za-z0-9_.-]+\.(" + "|".join(FIGURE_FORMATS) + r")$")


def bad_figure_names(figures: dict) -> list[tuple[tuple, str]]:
    """The entries of a ``kind -> file name`` map whose name is not a figure file name, each
    as a :class:`~ffntsm_cli.config.field_errors.FieldErrors` item at ``(kind,)``."""
    ends = ", ".join("." + f for f in FIGURE_FORMATS)
    return [((k,), f"{name!r} is not a figure file name: letters, digits, '_', '.', '-' "
                   f"ending in {ends}")
            for k, name in figures.items() if not FIGURE_NAME.match(str(name))]
