"""The reference ``x1d(t)`` and the disturbance ``d(t, x1, x2)`` of an experiment, given as
expressions (:mod:`ffntsm_cli.model.expressions`) whose printed texts are cached
(:mod:`ffntsm_cli.model.expression_cache`).

Both may use the experiment's named constants (``parameters: {D: 1}``): they are free
variables of the expression after ``t`` (and ``x1, x2``), in the order of the map, so that
the printed texts keep them as names and the engine gives their values per trajectory
(:attr:`ffntsm_cli.engine.parameters.ParameterBlock.expression`). Called without values, a
signal uses the file's (:attr:`Reference.values`).
"""

from __future__ import annotations

import functools

import numpy as np

from ffntsm_cli.model.errors import ExpressionError
from ffntsm_cli.model.expression_cache import derivative_texts, printed_cache_path
from ffntsm_cli.model.expressions import (
    Expression,
    check_expression,
    kernel_expression,
    printed_namespace,
    whitelist_version,
)

__all__ = ["Reference", "Disturbance", "reference_texts", "check_disturbance",
           "DISTURBANCE_VARIABLES", "Expression", "check_expression", "kernel_expression",
           "printed_cache_path", "whitelist_version"]

#: Why a one-joint file cannot say ``disturbance_enters: input`` (n joints:
#: :class:`ffntsm_cli.model.joint_signals.JointDisturbance`'s ``enters``).
ONE_JOINT_ENTERS = ("on a plant of one joint the disturbance is an acceleration (x2' = f + b u "
                    "+ d): 'acceleration' only ('input' is for plants of n > 1 joints); write "
                    "an input disturbance as b times it")


@functools.lru_cache(maxsize=64)
def reference_texts(source: str, names: tuple[str, ...] = ()) -> tuple[str, str, str]:
    """The printed ``x1d``, ``x1d'``, ``x1d''`` of a reference expression in ``t`` (and the
    named constants ``names``).

    Raises
    ------
    ExpressionError
        When the expression is refused (:func:`check_expression`), or when it or one of its
        two derivatives is not an ordinary function of ``t`` (``abs`` and ``sign`` give a
        Dirac delta): the controllers need ``x1d''`` (eq. (16)).
    """
    ex = Expression.parse(source, ("t", *names))
    texts = derivative_texts(ex, "t", (0, 1, 2))
    if texts is not None:
        return texts
    for order, name in ((0, "value"), (1, "first derivative"), (2, "second derivative")):
        expr = ex.derivative("t", order) if order else ex.sympy
        if ex.printed(expr) is None:
            raise ExpressionError(
                f"expression {source[:60]!r}: its {name} {str(expr)[:60]!r} is not an ordinary "
                "function of t; the controllers need x1d, x1d' and x1d'' (eq. (16)), so use "
                "a twice-differentiable reference")
    raise AssertionError("unreachable: derivative_texts failed but every text printed")


def check_disturbance(source: str, names: tuple[str, ...] = ()) -> None:
    """Refuse a disturbance expression in ``t, x1, x2`` (and the named constants ``names``)
    that :func:`check_expression` refuses or that folds to an infinity, NaN or a complex
    number (the printed text is cached, as :class:`Disturbance` needs it)."""
    derivative_texts(Expression.parse(source, (*DISTURBANCE_VARIABLES, *names)), "t", (0,))


def _constants(parameters) -> tuple[tuple[str, ...], tuple[float, ...]]:
    items = dict(parameters or {})
    return tuple(items), tuple(float(v) for v in items.values())


#: The variables of a disturbance ``d(t, x1, x2)``.
DISTURBANCE_VARIABLES = ("t", "x1", "x2")


class Reference:
    """Desired trajectory ``x1d(t)`` with exact first and second derivatives.

    Parameters
    ----------
    source : str
        Expression in ``t`` (and the names of ``parameters``).
    parameters : dict of str to float, optional
        The named constants the expression may use, with the file's values.

    Attributes
    ----------
    names, values : tuple
        The constants' names and the file's values, in the order of ``parameters``.
    """

    def __init__(self, source: str, parameters: dict | None = None):
        self.names, self.values = _constants(parameters)
        self.expression = ex = Expression.parse(source, ("t", *self.names))
        self.value, self.first, self.second = (
            ex.compile_text(x) for x in reference_texts(ex.source, self.names))

    def uses(self) -> tuple[str, ...]:
        """The constants the expression names (a subset of :attr:`names`)."""
        return _names_used(self.expression, self.names)

    def __call__(self, t, *values):
        """``(x1d, x1d', x1d'')`` at times ``t`` (array), with the constants ``values`` (one
        per :attr:`names`; default the file's).

        Where the expression is not defined (``sqrt(t - 1)`` before ``t = 1``, ``log(t)`` at 0)
        the values are NaN or Inf, without numpy's warnings: the simulation reports them
        (:func:`ffntsm_cli.engine.simulate.simulate`).
        """
        w = values or self.values
        with np.errstate(all="ignore"):
            return self.value(t, *w), self.first(t, *w), self.second(t, *w)


def _names_used(expression: Expression, names: tuple[str, ...]) -> tuple[str, ...]:
    import ast

    seen = {n.id for n in ast.walk(ast.parse(expression.source, mode="eval"))
            if isinstance(n, ast.Name)}
    return tuple(n for n in names if n in seen)


class Disturbance:
    """Matched disturbance ``d(t, x1, x2)``.

    Parameters
    ----------
    source : str
        Expression in ``t, x1, x2`` (and the names of ``parameters``).
    parameters : dict of str to float, optional
        The named constants the expression may use, with the file's values.

    Attributes
    ----------
    names, values : tuple
        As for :class:`Reference`.
    """

    def __init__(self, source: str, parameters: dict | None = None):
        self.names, self.values = _constants(parameters)
        self.expression = ex = Expression.parse(source, (*DISTURBANCE_VARIABLES, *self.names))
        texts = derivative_texts(ex, "t", (0,))
        self._printed = texts[0] if texts is not None else None
        self._fn = ex.compile() if texts is None else ex.compile_text(texts[0])

    def __call__(self, t, x1, x2, *values):
        """``d`` evaluated elementwise, with the constants ``values`` (one per :attr:`names`;
        default the file's)."""
        return self._fn(t, x1, x2, *(values or self.values))

    def scalar(self):
        """``d(t, x1, x2, w=())`` as a plain Python function of floats (the printed expression
        over numpy's functions, the constants ``w``, by default the file's; no broadcasting
        wrapper), or None (see :meth:`kernel_source`)."""
        text = self.kernel_source()
        if text is None:
            return None
        args = "".join(f", {c}" for c in self.names)
        fn = eval(f"lambda t, x1, x2{args}: float({text})",  # checked by kernel_expression
                  {**printed_namespace(), "float": float})
        if not self.names:
            return lambda t, x1, x2, w=(): fn(t, x1, x2)
        values = self.values
        return lambda t, x1, x2, w=(): fn(t, x1, x2, *(w or values))

    def kernel_source(self) -> str | None:
        """The printed expression of ``d(t, x1, x2)`` for a compiled kernel, or None (see
        :meth:`Expression.printed`)."""
        return self._printed
