"""Expressions (of references and disturbances), parsed safely, with exact derivatives.

An expression is a string such as ``"sin(0.5*pi*t)"`` or ``"sin(10*x1) + cos(x2)"``. It is
parsed with :mod:`ast` and accepted only if every node is on a whitelist: numbers, the names
``t`` (and ``x1, x2`` for disturbances), the constants ``pi`` and ``e``, the arithmetic
operators ``+ - * / **`` and calls of the named math functions in :data:`FUNCTIONS`. Nothing
else (attributes, subscripts, lambdas, comprehensions, keywords, imports, strings) gets
through. The accepted tree is translated node by node into a sympy expression (sympy's own
parser is never called on user text), differentiated exactly and compiled with
``sympy.lambdify`` into vectorised numpy functions. The same printed expression, checked once
more against a whitelist of what the printer may emit (:func:`kernel_expression`), is what the
compiled kernels of :mod:`ffntsm_cli.engine.kernels` evaluate on floats; the printed texts are
cached on disk by :mod:`ffntsm_cli.model.expression_cache`.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ffntsm_cli.model.errors import ExpressionError
from ffntsm_cli.model.folding import check_constants

#: Longest expression accepted, in characters.
MAX_LENGTH = 500
#: Largest number of AST nodes accepted.
MAX_NODES = 200
#: Largest absolute numeric literal accepted.
MAX_LITERAL = 1e12
#: Largest literal exponent accepted in ``a ** n`` (towers are refused outright).
MAX_EXPONENT = 100

#: Whitelisted functions (name -> sympy attribute).
FUNCTIONS = {
    "sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos", "atan": "atan",
    "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "exp": "exp", "log": "log",
    "sqrt": "sqrt", "abs": "Abs", "sign": "sign",
}
CONSTANTS = ("pi", "e")

_BINOPS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)
_UNARY = (ast.UAdd, ast.USub)
#: The names ``sympy.lambdify(modules="numpy")`` prints for :data:`FUNCTIONS` and
#: :data:`CONSTANTS` (bound to numpy's functions; ``abs`` is ``numpy.absolute``).
PRINTED_NAMES = ("sin", "cos", "tan", "arcsin", "arccos", "arctan", "sinh", "cosh", "tanh",
                 "exp", "log", "sqrt", "sign", "abs", "pi", "e")


def _refuse(source: str, node: ast.AST | None, what: str) -> ExpressionError:
    where = ""
    if node is not None and hasattr(node, "col_offset"):
        seg = ast.get_source_segment(source, node) or ""
        where = f" at column {node.col_offset + 1}" + (f" ({seg[:40]!r})" if seg else "")
    return ExpressionError(f"expression {source[:60]!r}: {what}{where}")


def _literal_value(node: ast.AST) -> float | None:
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return float(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, _UNARY):
        v = _literal_value(node.operand)
        return None if v is None else (-v if isinstance(node.op, ast.USub) else v)
    return None


def check_expression(source: str, variables: tuple[str, ...]) -> ast.Expression:
    """Parse ``source`` and check every node against the whitelist.

    Parameters
    ----------
    source : str
        The expression text.
    variables : tuple of str
        Names of the free variables allowed (e.g. ``("t",)``).

    Returns
    -------
    ast.Expression
        The parsed, accepted tree.

    Raises
    ------
    ExpressionError
        Naming the refused token and its column.
    """
    if not isinstance(source, str):
        raise ExpressionError(f"expression must be a string, got {type(source).__name__}")
    if len(source) > MAX_LENGTH:
        raise ExpressionError(
            f"expression is {len(source)} characters long; at most {MAX_LENGTH} are allowed")
    if not source.strip():
        raise ExpressionError("expression is empty")
    try:
        tree = ast.parse(source.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(
            f"expression {source[:60]!r}: syntax error at column {exc.offset}") from None
    nodes = list(ast.walk(tree))
    if len(nodes) > MAX_NODES:
        raise ExpressionError(
            f"expression {source[:60]!r} has {len(nodes)} nodes; at most {MAX_NODES} are allowed")
    src = source.strip()
    allowed_names = set(variables) | set(CONSTANTS)
    callee = {id(n.func) for n in nodes if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
              and n.func.id in FUNCTIONS}
    for node in nodes:
        if id(node) in callee:
            continue
        if isinstance(node, ast.Expression | ast.Load):
            continue
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise _refuse(src, node, "only numeric literals are allowed")
            if not math.isfinite(node.value) or abs(node.value) > MAX_LITERAL:
                raise _refuse(src, node, f"numeric literal larger than {MAX_LITERAL:g} refused")
        elif isinstance(node, ast.Name):
            if node.id not in allowed_names:
                hint = ", ".join(sorted(allowed_names))
                raise _refuse(src, node, f"name {node.id!r} is not allowed (allowed: {hint})")
        elif isinstance(node, ast.BinOp):
            if not isinstance(node.op, _BINOPS):
                raise _refuse(src, node, f"operator {type(node.op).__name__} is not allowed")
            if isinstance(node.op, ast.Pow):
                if isinstance(node.right, ast.BinOp) and isinstance(node.right.op, ast.Pow):
                    raise _refuse(src, node, "exponent towers (a ** b ** c) are refused")
                v = _literal_value(node.right)
                if v is not None and abs(v) > MAX_EXPONENT:
                    raise _refuse(src, node, f"exponent larger than {MAX_EXPONENT} refused")
        elif isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, _UNARY):
                raise _refuse(src, node, f"operator {type(node.op).__name__} is not allowed")
        elif isinstance(node, ast.operator | ast.unaryop):
            continue
        elif isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                raise _refuse(src, node.func,
                              f"{type(node.func).__name__} is not allowed (only named functions)")
            if node.func.id not in FUNCTIONS:
                raise _refuse(src, node, f"function {node.func.id!r} is not allowed "
                                         f"(allowed: {', '.join(sorted(FUNCTIONS))})")
            if node.keywords or len(node.args) != 1:
                raise _refuse(src, node, "functions take exactly one positional argument")
        else:
            raise _refuse(src, node, f"{type(node).__name__} is not allowed")
    check_constants(tree, lambda node, what: _refuse(src, node, what))
    return tree


def _check_finite(source: str, expr, what: str = "it"):
    """``expr`` (sympy), unless it holds an infinity, NaN or the imaginary unit: sympy folds
    ``log(t - t)`` to ``zoo``, which no numeric function can evaluate."""
    import sympy as sp

    for atom, name in ((sp.zoo, "an infinity"), (sp.oo, "an infinity"), (-sp.oo, "an infinity"),
                       (sp.nan, "NaN"), (sp.I, "a complex number")):
        if expr.has(atom):
            raise ExpressionError(f"expression {source[:60]!r}: {what} folds to {name} "
                                  f"({str(expr)[:60]!r}); use an expression that is finite "
                                  "and real")
    return expr


def _to_sympy(node: ast.AST, symbols: dict):
    import sympy as sp

    if isinstance(node, ast.Expression):
        return _to_sympy(node.body, symbols)
    if isinstance(node, ast.Constant):
        v = node.value
        return sp.Integer(v) if isinstance(v, int) else sp.Float(repr(v))
    if isinstance(node, ast.Name):
        if node.id == "pi":
            return sp.pi
        if node.id == "e":
            return sp.E
        return symbols[node.id]
    if isinstance(node, ast.UnaryOp):
        v = _to_sympy(node.operand, symbols)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp):
        a, b = _to_sympy(node.left, symbols), _to_sympy(node.right, symbols)
        op = node.op
        if isinstance(op, ast.Add):
            return a + b
        if isinstance(op, ast.Sub):
            return a - b
        if isinstance(op, ast.Mult):
            return a * b
        if isinstance(op, ast.Div):
            return a / b
        return a**b
    if isinstance(node, ast.Call):
        return getattr(sp, FUNCTIONS[node.func.id])(_to_sympy(node.args[0], symbols))
    raise AssertionError(f"unchecked node {node!r}")  # check_expression ran first


@dataclass(frozen=True)
class Expression:
    """A checked expression in the given variables, compiled lazily.

    Parameters
    ----------
    source : str
        The expression text (already accepted by :func:`check_expression`).
    variables : tuple of str
        The free variables, in the order the compiled functions take them.
    """

    source: str
    variables: tuple[str, ...]

    @classmethod
    def parse(cls, source: str, variables: tuple[str, ...]) -> Expression:
        """Check ``source`` and return the expression (see :func:`check_expression`)."""
        check_expression(source, variables)
        return cls(source.strip(), tuple(variables))

    @cached_property
    def sympy(self):
        """The sympy expression built from the checked tree."""
        import sympy as sp

        symbols = {v: sp.Symbol(v, real=True) for v in self.variables}
        return _check_finite(self.source, _to_sympy(check_expression(self.source,
                                                                     self.variables), symbols))

    def derivative(self, var: str, order: int = 1):
        """Exact symbolic derivative with respect to ``var`` (a sympy expression)."""
        import sympy as sp

        return sp.diff(self.sympy, sp.Symbol(var, real=True), order)

    def _lambdify(self, expr=None):
        import sympy as sp

        expr = self.sympy if expr is None else _check_finite(self.source, expr, "a derivative")
        syms = [sp.Symbol(v, real=True) for v in self.variables]
        return sp.lambdify(syms, expr, modules="numpy")

    def printed(self, expr=None) -> str | None:
        """The expression as the numpy function of :meth:`compile` evaluates it (Python text
        over :data:`PRINTED_NAMES` and :attr:`variables`), or None when the printed text is
        not a plain expression that :func:`kernel_expression` accepts."""
        import inspect

        try:
            text = inspect.getsource(self._lambdify(expr))
        except (OSError, TypeError):  # pragma: no cover - lambdify always registers its source
            return None
        body = text.strip().splitlines()
        if len(body) != 2 or not body[1].strip().startswith("return "):
            return None
        return kernel_expression(body[1].strip()[len("return "):], self.variables)

    def compile(self, expr=None):
        """Vectorised numpy function of :attr:`variables` for ``expr`` (default: itself)."""
        return _vectorised(self._lambdify(expr))

    def compile_text(self, text: str):
        """Vectorised numpy function of :attr:`variables` evaluating a printed ``text``.

        The names are bound as ``sympy.lambdify(modules="numpy")`` binds them, so the values
        are those of :meth:`compile` bit for bit.
        """
        checked = kernel_expression(text, self.variables)
        if checked is None:
            raise ValueError(f"not a printed expression: {text!r}")
        source = f"lambda {', '.join(self.variables)}: {checked}"
        return _vectorised(eval(source, printed_namespace()))


def _vectorised(fn):
    """``fn`` returning a float array of the broadcast shape of its arguments."""

    def evaluate(*args):
        out = fn(*args)
        if isinstance(out, np.ndarray) and out.dtype == float and all(
                a.shape == out.shape for a in args if isinstance(a, np.ndarray) and a.ndim):
            return out  # the common case: already an array of the right shape
        shape = np.broadcast(*[np.asarray(a) for a in args]).shape
        return np.broadcast_to(np.asarray(out, dtype=float), shape).astype(float)

    evaluate.raw = fn  # the function itself: a caller that writes its value into a float
    return evaluate    # array of the right shape needs no broadcast (the same values)


def printed_namespace() -> dict:
    """:data:`PRINTED_NAMES` bound to numpy's functions and constants (no builtins)."""
    return {"__builtins__": {}, **{n: getattr(np, n) for n in PRINTED_NAMES}}


@functools.cache
def whitelist_version() -> str:
    """A digest of what :func:`check_expression` and :func:`kernel_expression` accept (the
    functions, constants, printed names, operators and limits): a change to the whitelist
    changes it, and so misses every cached expression."""
    rules = [FUNCTIONS, CONSTANTS, PRINTED_NAMES, [op.__name__ for op in _BINOPS + _UNARY],
             [MAX_LENGTH, MAX_NODES, MAX_LITERAL, MAX_EXPONENT]]
    return hashlib.sha256(json.dumps(rules, sort_keys=True).encode()).hexdigest()[:16]


def kernel_expression(text: str, variables: tuple[str, ...]) -> str | None:
    """``text`` when it is a plain arithmetic expression over ``variables``, numbers and the
    :data:`PRINTED_NAMES` (calls with one argument); None otherwise.

    This checks code that sympy generated from an accepted expression (never user text), before
    the kernel builder writes it into a module.
    """
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError:
        return None
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            if node.id not in (*variables, *PRINTED_NAMES):
                return None
        elif isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.keywords or len(node.args) != 1:
                return None
        elif isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                return None
        elif not isinstance(node, ast.Expression | ast.Load | ast.BinOp | ast.UnaryOp
                            | ast.operator | ast.unaryop):
            return None
    return text


