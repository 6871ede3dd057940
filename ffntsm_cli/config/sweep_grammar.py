"""The grammar of a sweep spec (``sweep:`` in an experiment file, ``ffntsm sweep --over``).

A spec (:class:`ffntsm_cli.config.models.SweepConfig`) maps dot paths to values: ``over``,
combined by ``mode`` (``grid``: the product; ``zip``: equal-length axes side by side;
``random``: ``samples`` draws from ``numpy.random.default_rng(seed)``).
:func:`parse_axis` reads one axis with a whitelist parser (``ast``: list literals, numbers,
``linspace logspace uniform loguniform``; nothing else), :func:`spec_problems` lists every
problem of a spec (the schema's validator raises them, each at its field) and :func:`expand`
lists the points. Running them is :mod:`ffntsm_cli.app.sweep`.
"""

from __future__ import annotations

import ast
import itertools
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ffntsm_cli.config.ast_text import parse_expression
from ffntsm_cli.model.joint_metrics import ERROR_METRICS, INPUT_METRICS, joint_metric_columns
from ffntsm_cli.model.metrics import METRIC_COLUMNS, TEXT_COLUMNS

#: The functions a spec string may call.
SPEC_FUNCTIONS = ("linspace", "logspace", "uniform", "loguniform")
#: Functions that draw random values (``mode: random`` only).
RANDOM_FUNCTIONS = ("uniform", "loguniform")
#: Most points a sweep may have.
MAX_POINTS = 1_000_000
#: Longest spec string accepted, in characters.
MAX_SPEC_LENGTH = 100_000
#: Numeric metrics of metrics.csv.
METRICS = tuple(c for c in METRIC_COLUMNS if c not in TEXT_COLUMNS)



def sweep_metrics(joints=None) -> tuple[str, ...]:
    """The metrics a sweep may summarise and plot: the numeric columns of ``metrics.csv``.

    Parameters
    ----------
    joints : sequence of str, optional
        The joints of an n-joint plant: its ``metrics.csv`` also has the per-joint
        ``<metric>_<joint>`` and per-input ``<metric>_u<i>`` columns
        (:func:`ffntsm_cli.model.joint_metrics.joint_metric_columns`).

    Returns
    -------
    tuple of str
    """
    return METRICS if joints is None else METRICS + tuple(joint_metric_columns(joints))


def _metric_problem(metric: str, joints) -> str:
    """Why ``metric`` is not a column of the (n-joint, with ``joints``) metrics.csv, in one
    line: the part of a ``<metric>_<joint>`` or ``<metric>_<input>`` name that is wrong."""
    whole = ", ".join(METRICS)
    if joints is None:
        return f"unknown metric {metric!r} (one of {whole})"
    inputs = tuple(f"u{i + 1}" for i in range(len(joints)))
    base, _, name = metric.rpartition("_")
    if name in joints:
        return (f"{base!r} is not a per-joint metric (per joint: {', '.join(ERROR_METRICS)}; "
                f"per input <metric>_u<i>: {', '.join(INPUT_METRICS)})")
    if name in inputs:
        return f"{base!r} is not a per-input metric (per input: {', '.join(INPUT_METRICS)})"
    if base in ERROR_METRICS and name not in joints:
        return f"unknown joint {name!r} in metric {metric!r} (joints: {', '.join(joints)})"
    if base in INPUT_METRICS and name not in inputs:
        return f"unknown input {name!r} in metric {metric!r} (inputs: {', '.join(inputs)})"
    return (f"unknown metric {metric!r} (the whole plant's: {whole}; or per joint "
            f"<metric>_<joint>, joints {', '.join(joints)}; or per input <metric>_<input>, "
            f"inputs {', '.join(inputs)})")


SPEC_HELP = ("a list [a, b, ...], a number, linspace(a, b, n), logspace(a, b, n), "
             "uniform(a, b) or loguniform(a, b)")


# --------------------------------------------------------------------------------------------
# the spec grammar


@dataclass(frozen=True)
class Axis:
    """One swept field.

    Attributes
    ----------
    key : str
        The dot path as written (``controllers.0.alpha1``); the column name in sweep.csv.
    path : tuple
        The path, list indices as ints.
    values : tuple or None
        The values (lists, numbers, ``linspace``, ``logspace``).
    draw : {"uniform", "loguniform"} or None
        A random draw between ``low`` and ``high`` instead of values.
    low, high : float
        Bounds of the draw.
    """

    key: str
    path: tuple
    values: tuple | None = None
    draw: str | None = None
    low: float = math.nan
    high: float = math.nan

    @property
    def initial(self) -> bool:
        """True for a field of ``initial_state`` (batched with the engine's x0 of shape (N, 2))."""
        return self.path[0] == "initial_state"


def parse_path(key: str) -> tuple:
    """``controllers.0.alpha1`` -> ``("controllers", 0, "alpha1")``; an index may also be
    written in brackets, as the error lines print paths (``controllers[0].alpha1[1]`` is
    ``controllers.0.alpha1.1``).

    Raises
    ------
    ValueError
        For an empty path or an empty part.
    """
    parts = re.sub(r"\[\s*(\d+)\s*\]", r".\1", str(key).strip()).split(".")
    if not str(key).strip() or any(not p.strip() for p in parts):
        raise ValueError("empty field path (expected a dot path such as controllers.0.alpha1)")
    path = tuple(int(p) if p.strip().isdigit() else p.strip() for p in parts)
    if path[0] == "sweep":
        raise ValueError("the sweep section itself cannot be swept")
    return path


def _number(node: ast.AST) -> float | int | None:
    """The value of a numeric literal (with an optional sign), else None."""
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float) and not isinstance(
            node.value, bool):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.UAdd | ast.USub):
        v = _number(node.operand)
        if v is not None:
            return -v if isinstance(node.op, ast.USub) else v
    return None


def _finite(v):
    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError("values must be finite numbers")
    return v


def _count(name: str, node: ast.AST) -> int:
    n = _number(node)
    if not isinstance(n, int) or not 1 <= n <= MAX_POINTS:
        raise ValueError(f"{name}: n must be a whole number from 1 to {MAX_POINTS}")
    return n


def _call(node: ast.Call) -> dict:
    if not isinstance(node.func, ast.Name) or node.func.id not in SPEC_FUNCTIONS:
        name = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
        raise ValueError(f"unknown function {name!r} (allowed: {', '.join(SPEC_FUNCTIONS)})")
    name = node.func.id
    if node.keywords:
        raise ValueError(f"{name} takes positional arguments only")
    want = 3 if name in ("linspace", "logspace") else 2
    if len(node.args) != want:
        sig = "(start, stop, n)" if want == 3 else "(low, high)"
        raise ValueError(f"{name} takes {sig}, got {len(node.args)} argument(s)")
    nums = [_number(a) for a in node.args[:2]]
    if any(v is None for v in nums):
        raise ValueError(f"{name}: the bounds must be numbers")
    a, b = (_finite(float(v)) for v in nums)
    if name == "linspace":
        return {"values": tuple(np.linspace(a, b, _count(name, node.args[2])).tolist())}
    if name == "logspace":
        if max(a, b) > 300 or min(a, b) < -300:
            raise ValueError("logspace: the exponents must lie in [-300, 300]")
        return {"values": tuple(np.logspace(a, b, _count(name, node.args[2])).tolist())}
    if not a < b:
        raise ValueError(f"{name}(low, high) needs low < high")
    if not math.isfinite(b - a):  # numpy's uniform draws low + (high - low) * u
        raise ValueError(f"{name}(low, high): high - low = inf; the range must be finite "
                         "(at most about 1.8e308)")
    if name == "loguniform" and a <= 0:
        raise ValueError("loguniform(low, high) needs 0 < low < high")
    return {"draw": name, "low": a, "high": b}


def _parse_text(text: str) -> dict:
    node = parse_expression(text, MAX_SPEC_LENGTH,
                            f"spec longer than {MAX_SPEC_LENGTH} characters",
                            f"not a valid spec: expected {SPEC_HELP}")
    if isinstance(node, ast.List | ast.Tuple):
        values = []
        for item in node.elts:
            v = _number(item)
            if v is None and isinstance(item, ast.Constant) and isinstance(item.value, str):
                v = item.value
            if v is None:
                raise ValueError(f"list items must be numbers or quoted strings, got "
                                 f"{ast.unparse(item)[:40]!r}")
            values.append(_finite(v))
        if not values:
            raise ValueError("the list is empty")
        return {"values": tuple(values)}
    if isinstance(node, ast.Call):
        return _call(node)
    v = _number(node)
    if v is not None:
        return {"values": (_finite(v),)}
    if isinstance(node, ast.Name):
        raise ValueError(f"unknown name {node.id!r}: expected {SPEC_HELP} (quote strings in "
                         "a list: ['sign', 'smooth'])")
    raise ValueError(f"{type(node).__name__.lower()} is not allowed: expected {SPEC_HELP}")


def parse_axis(key: str, spec: Any) -> Axis:
    """Read one entry of ``over``.

    Parameters
    ----------
    key : str
        The dot path.
    spec : list, number or str
        A list of values (numbers, strings, booleans: what the field accepts), a single number,
        or a spec string: ``linspace(a, b, n)``, ``logspace(a, b, n)`` (``10**a`` to ``10**b``,
        as numpy), a list literal, ``uniform(a, b)`` or ``loguniform(a, b)`` (random draws).

    Returns
    -------
    Axis

    Raises
    ------
    ValueError
        For a bad path or spec; the message says what is allowed.
    """
    path = parse_path(key)
    if isinstance(spec, bool) or spec is None or isinstance(spec, dict):
        raise ValueError(f"expected {SPEC_HELP}")
    if isinstance(spec, int | float):
        return Axis(key, path, values=(_finite(spec),))
    if isinstance(spec, list):
        if not spec:
            raise ValueError("the list is empty")
        for v in spec:
            if isinstance(v, dict | list) or v is None:
                raise ValueError("list items must be numbers, strings or booleans")
            _finite(v)
        return Axis(key, path, values=tuple(spec))
    if isinstance(spec, str):
        return Axis(key, path, **_parse_text(spec))
    raise ValueError(f"expected {SPEC_HELP}")


def spec_problems(spec, joints=None) -> list[tuple[tuple, str]]:
    """Every problem of a sweep spec, each with the path of its field (for positioned errors).

    Called by :class:`~ffntsm_cli.config.models.SweepConfig`'s validator (this module does not
    import the schema, so that the schema can import it).

    Parameters
    ----------
    spec : SweepConfig
        The spec, its fields validated one by one.
    joints : sequence of str, optional
        The joints of an n-joint experiment, whose per-joint columns ``metric`` may name
        (:func:`sweep_metrics`).

    Returns
    -------
    list of (path, message)
    """
    problems, axes = [], []
    for key, value in spec.over.items():
        try:
            axes.append(parse_axis(key, value))
        except ValueError as exc:
            problems.append((("over", key), str(exc)))
    if spec.mode == "random":
        if spec.samples is None:
            problems.append((("mode",), "mode: random needs samples: N (and seed: S to "
                                        "repeat the draw)"))
    else:
        for name in ("samples", "seed"):
            if getattr(spec, name) is not None:
                problems.append(((name,), f"applies to mode: random only (mode is {spec.mode})"))
        for a in axes:
            if a.draw is not None:
                problems.append((("over", a.key), f"{a.draw}(...) draws random values: it "
                                                  "needs mode: random (with samples and seed)"))
    sized = [a for a in axes if a.values is not None]
    if spec.mode == "zip" and len({len(a.values) for a in sized}) > 1:
        lengths = ", ".join(f"{a.key} has {len(a.values)}" for a in sized)
        problems.append((("over",), f"mode: zip needs axes of equal length ({lengths})"))
    n = spec.samples or 0
    if spec.mode == "grid" and sized:
        n = math.prod(len(a.values) for a in sized)
    if n > MAX_POINTS:
        problems.append((("over",), f"{n} points: at most {MAX_POINTS} are allowed"))
    if spec.metric not in sweep_metrics(joints):
        problems.append((("metric",), _metric_problem(spec.metric, joints)))
    return problems


def axes_of(spec) -> list[Axis]:
    """The axes of a validated :class:`~ffntsm_cli.config.models.SweepConfig`, in the order
    of ``over``."""
    return [parse_axis(k, v) for k, v in spec.over.items()]


def expand(axes: list[Axis], mode: str, samples: int | None = None,
           seed: int | None = None) -> list[tuple]:
    """The points of a sweep: one tuple of values per point, aligned with ``axes``.

    Parameters
    ----------
    axes : list of Axis
        The swept fields.
    mode : {"grid", "zip", "random"}
        ``grid``: the product, the first axis varying slowest; ``zip``: the i-th value of every
        axis; ``random``: ``samples`` points, each axis drawn in turn from
        ``numpy.random.default_rng(seed)`` (uniform, log-uniform, or uniformly among its
        values).
    samples, seed : int, optional
        For ``random``.

    Returns
    -------
    list of tuple
    """
    if mode == "grid":
        return list(itertools.product(*(a.values for a in axes)))
    if mode == "zip":
        return list(zip(*(a.values for a in axes), strict=True))
    rng = np.random.default_rng(seed)
    columns = []
    for a in axes:
        if a.draw == "uniform":
            columns.append(rng.uniform(a.low, a.high, samples).tolist())
        elif a.draw == "loguniform":
            columns.append(np.exp(rng.uniform(math.log(a.low), math.log(a.high),
                                              samples)).tolist())
        else:
            columns.append([a.values[i] for i in rng.integers(0, len(a.values), samples)])
    return list(zip(*columns, strict=True))
