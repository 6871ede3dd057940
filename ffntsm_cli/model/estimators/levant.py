"""Levant's robust exact differentiator as an estimator plugin (``type: levant``).

The math is :mod:`ffntsm_cli.model.differentiator` (its docstring gives the equations, gains
and accuracy); this module adapts it to the interface of
:mod:`ffntsm_cli.model.estimators.base`, with the same operations the loop ran before the
interface existed: ``start`` is ``levant_start(y1, 0)`` (``z0 = y1``, ``z1 = 0``), ``update``
one explicit Euler step of ``levant_update`` with the sample held; ``z1`` is the estimate.
"""

from __future__ import annotations

from ffntsm_cli.model.differentiator import LevantParams, levant_start, levant_update
from ffntsm_cli.model.estimators.base import Estimator
from ffntsm_cli.model.jit import jitable


@jitable
def levant_estimator_start(y1, p):
    """``(z0, z1) = (y1, 0)`` (:func:`~ffntsm_cli.model.differentiator.levant_start` with no
    prior guess of the rate)."""
    return levant_start(y1, 0.0 * y1)


@jitable
def levant_estimator_update(z, y1, h, p):
    """One sample: :func:`~ffntsm_cli.model.differentiator.levant_update` of ``z`` with
    ``y1`` held over ``h``; ``p = [L, lambda1, lambda0]``."""
    return levant_update(z[0], z[1], y1, h, p)


class Levant(Estimator):
    """``estimator: {type: levant, L, lambda1, lambda0}``: Levant (1998, 2003)."""

    Params = LevantParams
    n_states = 2
    x2_index = 1
    start = staticmethod(levant_estimator_start)
    update = staticmethod(levant_estimator_update)

    def values(self) -> list[float]:
        """``[L, lambda1, lambda0]`` (:meth:`~ffntsm_cli.model.differentiator.LevantParams.
        vector`)."""
        return [float(v) for v in self.config.vector()]
