"""Compare two run directories file by file: identical, identical within rounding, or
different (which file, which column or line, by how much). ``ffntsm verify`` uses it.

Numbers are compared as numbers wherever they are written: CSV cells, and the numbers inside
the text of Markdown, LaTeX and YAML files (the words around them must be equal). Two numbers
``a`` and ``b`` are the same within rounding when

    |a - b| <= rtol * max(|a|, |b|) + (unit(a) + unit(b)) / 2

where ``unit`` is one unit in the last digit as printed (``0.01`` for ``1.32`` in Markdown or
LaTeX; 0 for an integer), or one ulp for the shortest round-trip text of a double that the CSV
and JSON files hold (which names the double exactly), and ``rtol`` comes from the arithmetic of
the run (:func:`ffntsm_cli.app.verify.reduction_rtol`). In
``manifest.json`` the timings and the fields that name where and when the run was made are
excluded by name (:data:`VOLATILE`); the software and machine fields (:data:`ENVIRONMENT`) are
reported when they differ, as the likely cause of a difference, but are not one themselves.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

#: manifest.json keys that differ between any two runs: excluded by name.
VOLATILE = ("wall_time_s", "command", "config", "overrides", "config_git", "git_sha")
#: manifest.json keys that describe the software, the machine and the engine that ran (a
#: cache hit or a fresh compile; the outputs are compared anyway): reported, not compared.
ENVIRONMENT = ("platform", "python", "packages", "libraries", "plugins", "cpu", "ffntsm",
               "engines")
#: Folders of a run directory that are not outputs of the run (``ffntsm export`` writes there).
NOT_OUTPUTS = ("export",)
#: Files compared as text with numbers in them.
TEXT_SUFFIXES = (".md", ".tex", ".yaml", ".yml", ".txt")
#: Vector figures whose creation date is not part of the figure.
_DATES = (re.compile(rb"/CreationDate \(D:[^)]*\)"), re.compile(rb"<dc:date>[^<]*</dc:date>"))
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf")
#: How many differences of one file are kept for the report.
KEEP = 5

IDENTICAL, ROUNDING, DIFFERENT = "identical", "identical within rounding", "different"


@dataclass
class Difference:
    """One value that differs.

    Attributes
    ----------
    where : str
        ``row 3 (zuo), column tv``, ``line 12``, ``key controllers.li``.
    old, new : str
        The text in the run directory and in the re-run.
    rel : float
        ``|old - new| / max(|old|, |new|)`` for numbers (NaN for text).
    """

    where: str
    old: str
    new: str
    rel: float = math.nan


@dataclass
class FileComparison:
    """The verdict on one file.

    Attributes
    ----------
    name : str
        Path relative to the run directory.
    verdict : str
        :data:`IDENTICAL`, :data:`ROUNDING` or :data:`DIFFERENT`.
    largest_rel : float
        The largest relative difference of a number (0 when identical).
    largest_where : str
        Where it is.
    differences : list of Difference
        The first :data:`KEEP` values beyond rounding.
    count : int
        How many values differ beyond rounding.
    notes : list of str
        What was excluded or differs only in the environment.
    """

    name: str
    verdict: str = IDENTICAL
    largest_rel: float = 0.0
    largest_where: str = ""
    differences: list[Difference] = field(default_factory=list)
    count: int = 0
    notes: list[str] = field(default_factory=list)

    def number(self, where: str, old: str, new: str, rtol: float, printed: bool) -> None:
        """Compare two numbers' texts (or any two cells) and record the outcome
        (``printed``: see :func:`same_number`)."""
        if old == new:
            return
        close, rel = same_number(old, new, rtol, printed)
        if close:
            if self.verdict == IDENTICAL:
                self.verdict = ROUNDING
            if rel > self.largest_rel:
                self.largest_rel, self.largest_where = rel, where
        else:
            self.differ(where, old, new, rel)

    def differ(self, where: str, old: str, new: str, rel: float = math.nan) -> None:
        """Record a difference beyond rounding."""
        self.verdict = DIFFERENT
        self.count += 1
        if len(self.differences) < KEEP:
            self.differences.append(Difference(where, old, new, rel))


class Comparer(Protocol):
    """How one kind of file is compared: the ``compare_*`` functions of this module, one
    per kind, which :func:`compare_dirs` picks by the file's name (:func:`comparer`).

    Parameters
    ----------
    name : str
        The file's path relative to the run directory (for the report).
    old, new : Path
        The file in the run directory and in the re-run.
    rtol : float
        Relative tolerance of the arithmetic.

    Returns
    -------
    FileComparison
        The verdict on the file.
    """

    def __call__(self, name: str, old: Path, new: Path, rtol: float) -> FileComparison: ...


def unit(text: str) -> float:
    """One unit in the last printed digit of a number's text (0 for an integer).

    >>> unit("1.32"), unit("1.5e-05"), unit("200")
    (0.01, 1e-06, 0.0)
    """
    t = text.strip().lower().lstrip("+-")
    mant, _, exp = t.partition("e")
    if "." not in mant:
        return 0.0 if not exp else 10.0 ** int(exp)
    decimals = len(mant.split(".", 1)[1])
    return 10.0 ** (int(exp or 0) - decimals)


def same_number(old: str, new: str, rtol: float, printed: bool = True) -> tuple[bool, float]:
    """Whether two cells hold the same number within rounding, and their relative difference.

    Texts that are not both numbers are the same only when equal.

    Parameters
    ----------
    old, new : str
        The two texts.
    rtol : float
        Relative tolerance of the arithmetic.
    printed : bool
        True for numbers printed to a chosen precision (``1.32``: half a :func:`unit` of
        each is allowed besides ``rtol``); False for the shortest round-trip text of a double
        (the CSV files, JSON), which is exact: half an ulp of each.

    Returns
    -------
    (bool, float)
        The verdict and ``|a - b| / max(|a|, |b|)`` (NaN when not numbers, inf when one is
        NaN and the other not).
    """
    try:
        a, b = float(old), float(new)
    except ValueError:
        return old == new, math.nan
    if not (math.isfinite(a) and math.isfinite(b)):
        same = a == b or (math.isnan(a) and math.isnan(b))
        return same, 0.0 if same else math.inf
    scale = max(abs(a), abs(b))
    diff = abs(a - b)
    rel = diff / scale if scale else 0.0
    last = unit(old) + unit(new) if printed else math.ulp(a) + math.ulp(b)
    return diff <= rtol * scale + last / 2, rel


def _rows(path: Path) -> list[list[str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.reader(fh))


def compare_csv(name: str, old: Path, new: Path, rtol: float) -> FileComparison:
    """Cell by cell, under the same header; rows named by their ``label`` (or first) cell.

    A :class:`Comparer`.
    """
    res = FileComparison(name)
    a, b = _rows(old), _rows(new)
    if not a or not b or a[0] != b[0]:
        ha, hb = (a[0] if a else []), (b[0] if b else [])
        res.differ("header", ",".join(ha), ",".join(hb))
        return res
    header = a[0]
    if len(a) != len(b):
        res.differ("number of rows", str(len(a) - 1), str(len(b) - 1))
    key = header.index("label") if "label" in header else 0
    for i, (ra, rb) in enumerate(zip(a[1:], b[1:], strict=False), start=1):
        row = f"row {i} ({ra[key]})" if len(ra) > key else f"row {i}"
        if len(ra) != len(rb):
            res.differ(f"{row}, number of cells", str(len(ra)), str(len(rb)))
            continue
        for col, x, y in zip(header, ra, rb, strict=False):
            res.number(f"{row}, column {col}", x, y, rtol, printed=False)
    return res


def _split_numbers(text: str) -> tuple[list[str], list[str]]:
    """The words between the numbers, and the numbers."""
    return _NUMBER.split(text), _NUMBER.findall(text)


def compare_text(name: str, old: Path, new: Path, rtol: float) -> FileComparison:
    """Line by line: the words must be equal, the numbers the same within rounding.

    A :class:`Comparer`.
    """
    res = FileComparison(name)
    a = old.read_text(encoding="utf-8").splitlines()
    b = new.read_text(encoding="utf-8").splitlines()
    if len(a) != len(b):
        res.differ("number of lines", str(len(a)), str(len(b)))
    for i, (la, lb) in enumerate(zip(a, b, strict=False), start=1):
        if la == lb:
            continue
        (wa, na), (wb, nb) = _split_numbers(la), _split_numbers(lb)
        if wa != wb or len(na) != len(nb):
            res.differ(f"line {i}", la, lb)
            continue
        for x, y in zip(na, nb, strict=True):
            res.number(f"line {i}", x, y, rtol, printed=True)
    return res


def _flat(data, prefix=""):
    if isinstance(data, dict) and data:
        out = {}
        for k, v in data.items():
            out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: data}


def compare_manifest(name: str, old: Path, new: Path, rtol: float) -> FileComparison:
    """Key by key, without :data:`VOLATILE`; :data:`ENVIRONMENT` keys become notes.

    A :class:`Comparer`.
    """
    res = FileComparison(name)
    a = _flat(json.loads(old.read_text(encoding="utf-8")))
    b = _flat(json.loads(new.read_text(encoding="utf-8")))

    def top(key):
        return key.split(".", 1)[0]

    res.notes.append("excluded by name: " + ", ".join(VOLATILE) + ", ffntsm.git, "
                     "*.wall_time_s")
    env, unrecorded = [], set()
    for key in sorted(set(a) | set(b), key=lambda k: (top(k), k)):
        if (top(key) in VOLATILE or key.startswith("ffntsm.git.")
                or key.rsplit(".", 1)[-1] == "wall_time_s"):  # a study's, an ablation's
            continue
        if top(key) in ENVIRONMENT:
            if key not in a or key not in b:
                unrecorded.add(top(key))
            elif a[key] != b[key]:
                env.append(f"{key}: {a[key]} -> {b[key]}")
            continue
        if key not in a:
            res.notes.append(f"{key}: recorded by the re-run only")
        elif key not in b:
            res.differ(f"key {key}", json.dumps(a[key]), "missing")
        else:
            res.number(f"key {key}", json.dumps(a[key]), json.dumps(b[key]), rtol,
                       printed=False)
    if env:
        more = f"; and {len(env) - KEEP} more" if len(env) > KEEP else ""
        res.notes.append("environment differs (not compared): " + "; ".join(env[:KEEP]) + more)
    if unrecorded:
        res.notes.append("recorded by one manifest only (not compared): "
                         + ", ".join(sorted(unrecorded)))
    return res


def compare_binary(name: str, old: Path, new: Path, rtol: float = 0.0) -> FileComparison:
    """Byte by byte (a PDF's or SVG's creation date left out); a PNG that differs is decoded
    and its pixels counted.

    A :class:`Comparer` (``rtol`` is not used: bytes and pixels are equal or not).
    """
    res = FileComparison(name)
    x, y = old.read_bytes(), new.read_bytes()
    if old.suffix in (".pdf", ".svg"):
        for pattern in _DATES:
            x, y = pattern.sub(b"", x), pattern.sub(b"", y)
    if x == y:
        return res
    detail = f"{len(x)} bytes vs {len(y)} bytes"
    if old.suffix == ".png":
        import numpy as np
        from matplotlib.image import imread

        p, q = imread(io.BytesIO(x)), imread(io.BytesIO(y))
        if p.shape != q.shape:
            detail = f"image {p.shape[1]}x{p.shape[0]} vs {q.shape[1]}x{q.shape[0]}"
        else:
            changed = np.any(p != q, axis=-1) if p.ndim == 3 else p != q
            if not changed.any():
                res.notes.append("PNG bytes differ, pixels identical")
                return res
            detail = (f"{int(changed.sum())} of {changed.size} pixels differ "
                      f"(largest change {float(np.abs(p - q).max()):.3g} of full scale)")
    res.differ("content", "", detail)
    return res


def comparer(name: str) -> Comparer:
    """The :class:`Comparer` of a file, by its path relative to the run directory.

    >>> comparer("metrics.csv").__name__, comparer("export/a.json").__name__
    ('compare_csv', 'compare_text')
    """
    suffix = Path(name).suffix
    if suffix == ".csv":
        return compare_csv
    if name == "manifest.json":
        return compare_manifest
    if suffix in TEXT_SUFFIXES or suffix == ".json":
        return compare_text
    return compare_binary


def _files(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*")
            if p.is_file() and p.relative_to(root).parts[0] not in NOT_OUTPUTS}


def compare_dirs(old: Path, new: Path, rtol: float) -> tuple[list[FileComparison], list[str]]:
    """Compare every output of run directory ``old`` with the re-run ``new``.

    Parameters
    ----------
    old, new : Path
        The run directory and the re-run.
    rtol : float
        Relative tolerance of the arithmetic (see the module docstring).

    Returns
    -------
    (list of FileComparison, list of str)
        One verdict per file of ``old`` (missing from the re-run: different), and the files
        that only the re-run wrote (not in ``old``, so not compared: the time series that a
        checkout does not keep).
    """
    a, b = _files(old), _files(new)
    out = []
    for name in sorted(a):
        p, q = old / name, new / name
        if name not in b:
            res = FileComparison(name)
            res.differ("file", "present", "not written by the re-run")
        else:
            res = comparer(name)(name, p, q, rtol)
        out.append(res)
    return out, sorted(b - a)
