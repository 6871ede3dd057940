"""The ``uncertainty:`` section: its grammar, and a pure sampler of its draws.

``samples: N``, ``seed: S`` and ``vary:``, a map from dot paths to distributions written as a
call and read with :mod:`ast` (a whitelist: one call of a known name with numeric literals,
nothing evaluated): ``uniform(a, b)`` (``a < b``), ``normal(mu, sigma)`` (``sigma > 0``),
``relative(r)`` (``r > 0``: uniform between ``x (1 - r)`` and ``x (1 + r)``, ``x`` the file's
value), e.g. ``vary: {plant.m: relative(0.2), initial_state.x1: normal(1.0, 0.1)}``.

:func:`draw_samples` draws ``samples`` values per path, each path from its own generator,
``numpy.random.default_rng(SeedSequence(seed, spawn_key=key(path)))`` with ``key(path)`` four
32-bit words of the SHA-256 of the path: numpy's spawn mechanism keyed by the path's name
rather than by its position, so adding, removing or reordering paths never changes the other
paths' draws. A draw outside the field's valid range (:class:`ValidRange`, given by the
caller from the experiment's schema) is redrawn (a normal is thus truncated to the range) and
counted; a distribution that falls in the range with probability below
:data:`MIN_ACCEPTANCE` (never, in particular) is an error. Integer fields (seeds) take integer
draws: ``uniform(a, b)`` the integers from ``a`` to ``b`` inclusive, ``normal`` and
``relative`` rounded to the nearest one (exact up to 2^53).

Errors: :class:`~ffntsm_cli.config.models.FieldErrors`, one line each, at ``("vary", path)``.
"""

from __future__ import annotations

import ast
import difflib
import hashlib
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ffntsm_cli.config.ast_text import parse_expression
from ffntsm_cli.config.field_errors import FieldErrors
from ffntsm_cli.config.figure_names import bad_figure_names
from ffntsm_cli.model.params import Strict

#: The distributions and their arguments.
DISTRIBUTIONS = {"uniform": ("a", "b"), "normal": ("mu", "sigma"), "relative": ("r",)}
HELP = "uniform(a, b), normal(mu, sigma) or relative(r)"
#: Most samples a study may draw.
MAX_SAMPLES = 1_000_000
MAX_TEXT = 200  # the longest distribution text, in characters
#: Least probability of a draw falling in the valid range (below it redraws would not end).
MIN_ACCEPTANCE = 1e-3
#: Most rounds of redraws (at MIN_ACCEPTANCE, a sample stays undrawn with probability < 1e-43).
MAX_ROUNDS = 100_000


@dataclass(frozen=True)
class Distribution:
    """One parsed distribution: ``kind`` and its arguments in the order of the text."""

    kind: str
    args: tuple[float, ...]

    def text(self) -> str:
        """The distribution as written, ``uniform(0.4, 0.6)``."""
        return f"{self.kind}({', '.join(f'{a:g}' for a in self.args)})"


def _hint(name: str, choices) -> str:
    close = difflib.get_close_matches(name, sorted(choices), n=1)
    return f" (did you mean {close[0]}?)" if close else ""


def _literal(node: ast.AST, kind: str) -> float:
    try:
        value = ast.literal_eval(node)  # a literal (with a sign), or ValueError
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        value = None
    if type(value) not in (int, float) or not math.isfinite(value):
        raise ValueError(f"{kind}: the arguments must be finite numbers, got "
                         f"{ast.unparse(node)[:40]!r}")
    return float(value)


def parse_distribution(text) -> Distribution:
    """Read a distribution text (module docstring); a ValueError says, in one line, what is
    wrong and what is allowed."""
    if not isinstance(text, str):
        raise ValueError(f"expected a distribution: {HELP}")
    node = parse_expression(text, MAX_TEXT, f"longer than {MAX_TEXT} characters: expected {HELP}",
                            f"not a distribution: expected {HELP}")
    if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Name):
        raise ValueError(f"not a distribution: expected {HELP}")
    kind = node.func.id
    if kind not in DISTRIBUTIONS:
        raise ValueError(f"unknown distribution {kind!r}{_hint(kind, DISTRIBUTIONS)}; "
                         f"allowed: {HELP}")
    names = DISTRIBUTIONS[kind]
    if node.keywords or len(node.args) != len(names):
        raise ValueError(f"{kind} takes {len(names)} positional argument(s): "
                         f"{kind}({', '.join(names)})")
    args = tuple(_literal(a, kind) for a in node.args)
    first, last = args[0], args[-1]  # (a, b), (mu, sigma), (r,)
    ok = (first < last and math.isfinite(last - first)) if kind == "uniform" else last > 0
    if not ok:
        need = {"uniform": "a < b (b - a finite)", "normal": "sigma > 0", "relative": "r > 0"}
        raise ValueError(f"{kind}({', '.join(names)}) needs {need[kind]}, got "
                         f"{Distribution(kind, args).text()}")
    return Distribution(kind, args)


#: The study's figures (:mod:`ffntsm_cli.app.robustness_figures`): kind -> default file name
#: under ``figures/``.
STUDY_FIGURES = {"box": "robustness_box.png", "envelope": "robustness_envelope.png",
                 "cdf": "robustness_cdf.png"}
StudyFigureKind = Literal["box", "envelope", "cdf"]


class UncertaintyConfig(Strict):
    """The ``uncertainty:`` section (module docstring).

    ``figures`` maps each of the study's figure kinds (:data:`STUDY_FIGURES`) to its file name
    under ``figures/``, as ``output.figures`` does for the nominal run (its extension is the
    format; ``output.dpi`` and ``output.format`` apply); default: all three, ``{}``: none.
    """

    samples: int = Field(ge=1, le=MAX_SAMPLES)
    seed: int = Field(default=0, ge=0)
    vary: dict[str, Any] = Field(min_length=1)
    figures: dict[StudyFigureKind, str] = Field(default_factory=lambda: dict(STUDY_FIGURES))

    @model_validator(mode="after")
    def _grammar(self):
        problems = [(("figures", *k), msg) for k, msg in bad_figure_names(self.figures)]
        for key, text in self.vary.items():
            if not key.strip() or any(not p.strip() for p in key.split(".")):
                problems.append((("vary", key), "not a dot path such as plant.m"))
                continue
            try:
                parse_distribution(text)
            except ValueError as exc:
                problems.append((("vary", key), str(exc)))
        if problems:
            raise FieldErrors(problems)
        return self

    def distributions(self) -> dict[str, Distribution]:
        """The parsed distributions, by path (stripped; in the order of the file)."""
        return {key.strip(): parse_distribution(text) for key, text in self.vary.items()}


def unknown_paths(spec: UncertaintyConfig, valid_paths) -> list[tuple[tuple, str]]:
    """The paths of ``vary`` that are not in ``valid_paths``, each as a
    :class:`~ffntsm_cli.config.models.FieldErrors` item with the closest valid path."""
    valid = set(valid_paths)
    return [(("vary", key), f"unknown field {key.strip()!r}{_hint(key.strip(), valid)}: not a "
                            "number of this experiment that can vary")
            for key in spec.vary if key.strip() not in valid]


@dataclass(frozen=True)
class ValidRange:
    """A field's valid values: ``lo < x < hi`` (or ``<=`` where closed), whole numbers when
    ``integer``; ``source`` says where the range comes from (shown in messages)."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = True
    hi_open: bool = True
    integer: bool = False
    source: str = ""

    def contains(self, x) -> np.ndarray:
        """Elementwise: is ``x`` in the range."""
        x = np.asarray(x, dtype=float)
        ok = (x > self.lo) if self.lo_open else (x >= self.lo)
        return ok & ((x < self.hi) if self.hi_open else (x <= self.hi))

    def describe(self, name: str) -> str:
        """``0 < m``, ``0 <= seed (whole numbers)``, ``any value``, then ``(source)``."""
        lo = f"{self.lo:g} {'<' if self.lo_open else '<='} " if self.lo > -math.inf else ""
        hi = f" {'<' if self.hi_open else '<='} {self.hi:g}" if self.hi < math.inf else ""
        text = f"{lo}{name}{hi}" if lo or hi else "any value"
        text += " (whole numbers)" if self.integer else ""
        return text + (f" ({self.source})" if self.source else "")

    def whole(self) -> tuple[float, float]:
        """The least and the greatest whole number in the range (``inf`` when unbounded)."""
        lo, hi = self.lo, self.hi
        if math.isfinite(lo):
            lo = math.floor(lo) + 1 if self.lo_open else math.ceil(lo)
        if math.isfinite(hi):
            hi = math.ceil(hi) - 1 if self.hi_open else math.floor(hi)
        return lo, hi


def _interval(dist: Distribution, nominal: float | None) -> tuple[float, float]:
    """The support ``[a, b]`` of a uniform or relative distribution."""
    if dist.kind == "uniform":
        return dist.args
    return tuple(sorted((nominal * (1 - dist.args[0]), nominal * (1 + dist.args[0]))))


def acceptance(dist: Distribution, rng: ValidRange, nominal: float | None = None) -> float:
    """The probability that a draw of ``dist`` (rounded, for an integer field) is in ``rng``."""
    if not rng.integer:
        lo, hi = rng.lo, rng.hi
    else:
        lo, hi = rng.whole()
        if lo > hi:
            return 0.0
        if dist.kind == "uniform":  # the integers from ceil(a) to floor(b), equally likely
            ia, ib = math.ceil(dist.args[0]), math.floor(dist.args[1])
            both = min(ib, hi) - max(ia, lo) + 1
            return max(0.0, both) / (ib - ia + 1) if ib >= ia else 0.0
        lo, hi = lo - 0.5, hi + 0.5  # the reals that round into [lo, hi]
    if dist.kind == "normal":  # Phi((x - mu)/sigma) = erfc((mu - x)/(sigma sqrt 2))/2
        mu, sigma = dist.args
        if lo > mu:  # the upper tail, reflected about mu: no cancellation near 1
            lo, hi = 2 * mu - hi, 2 * mu - lo
        cdf = [0.5 * math.erfc((mu - x) / (sigma * math.sqrt(2.0))) for x in (lo, hi)]
        return max(0.0, cdf[1] - cdf[0])
    a, b = _interval(dist, nominal)
    return max(0.0, min(b, hi) - max(a, lo)) / (b - a)


def _raw(gen: np.random.Generator, dist: Distribution, n: int, integer: bool, nominal):
    if dist.kind == "normal":
        x = gen.normal(dist.args[0], dist.args[1], n)
    elif integer and dist.kind == "uniform":
        return gen.integers(math.ceil(dist.args[0]), math.floor(dist.args[1]), n,
                            endpoint=True).astype(np.float64)
    else:
        a, b = _interval(dist, nominal)
        x = gen.uniform(a, b, n)
    return np.rint(x) if integer else x


def path_generator(seed: int, key: str) -> np.random.Generator:
    """The generator of one path (module docstring)."""
    words = tuple(int(w) for w in np.frombuffer(hashlib.sha256(key.encode()).digest()[:16],
                                                 dtype="<u4"))
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=words))


@dataclass(frozen=True)
class Draws:
    """``values[path]``: the draws (float64; int64 for integer fields); ``redraws[path]``: how
    many draws fell outside the valid range and were drawn again."""

    values: dict[str, np.ndarray]
    redraws: dict[str, int]


def draw_samples(spec: UncertaintyConfig, valid_ranges=None, nominal=None) -> Draws:
    """Draw ``spec.samples`` values for every path of ``spec.vary`` (module docstring).

    Parameters
    ----------
    spec : UncertaintyConfig
        The section.
    valid_ranges : mapping of str to ValidRange, optional
        Each path's valid range (default: any real number).
    nominal : mapping of str to float, optional
        The file's value of each path (``relative`` needs it).

    Returns
    -------
    Draws

    Raises
    ------
    FieldErrors
        ``relative`` of a field without a value (or of 0); a distribution that falls in the
        valid range with a probability below :data:`MIN_ACCEPTANCE`.
    """
    valid_ranges, nominal = dict(valid_ranges or {}), dict(nominal or {})
    values, redraws, problems = {}, {}, []
    for key, dist in spec.distributions().items():
        try:
            values[key], redraws[key] = _draw_path(spec, key, dist,
                                                   valid_ranges.get(key, ValidRange()),
                                                   nominal.get(key))
        except ValueError as exc:
            problems.append((("vary", key), str(exc)))
    if problems:
        raise FieldErrors(problems)
    return Draws(values, redraws)


def _draw_path(spec, key: str, dist: Distribution, rng: ValidRange, x0):
    if dist.kind == "relative" and not x0:
        why = "has no value in the file" if x0 is None else "is 0 in the file"
        raise ValueError(f"relative(r) needs the field's own value, and {key} {why}: use "
                         "uniform(a, b)")
    p = acceptance(dist, rng, x0)
    if p < MIN_ACCEPTANCE:
        where = rng.describe(key.rsplit(".", 1)[-1])
        text = dist.text() + (f" of {x0:g}" if dist.kind == "relative" else "")
        raise ValueError(f"{text} can never fall in the valid range {where}" if p == 0.0 else
                         f"{text} falls in the valid range {where} with probability {p:.2g} "
                         f"only (at least {MIN_ACCEPTANCE:g} is needed)")
    gen = path_generator(spec.seed, key)
    x = _raw(gen, dist, spec.samples, rng.integer, x0)
    bad, count = ~rng.contains(x), 0
    for _ in range(MAX_ROUNDS):
        if not bad.any():
            break
        count += int(bad.sum())
        x[bad] = _raw(gen, dist, int(bad.sum()), rng.integer, x0)
        bad = ~rng.contains(x)
    if bad.any():
        raise ValueError(f"{dist.text()}: draws still outside the valid range after "
                         f"{MAX_ROUNDS} rounds of redraws")
    return (x.astype(np.int64) if rng.integer else x), count
