"""The disturbance of a plant of n joints: one expression per joint (issue 13).

Each joint's disturbance ``d_i(t, q, q')`` is an expression in ``t``, the joint positions by
name (``q1, q2``; ``phi, theta, psi``) and the joint rates by name with a ``d`` before it
(``dq1, dq2``; ``dphi, dtheta, dpsi``): :func:`disturbance_variables`. It is an acceleration on
that joint, ``q'' = F + B u + d`` (docs/multi_joint.md). The references are one
:class:`~ffntsm_cli.model.signals.Reference` per joint, as for one joint.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.model.expression_cache import derivative_texts
from ffntsm_cli.model.expressions import Expression


def disturbance_variables(joints) -> tuple[str, ...]:
    """``("t", q_1 .. q_n, "d" + q_1 .. "d" + q_n)``: the variables of a joint disturbance.

    Parameters
    ----------
    joints : sequence of str
        The plant's joint names.

    Returns
    -------
    tuple of str
    """
    return ("t", *joints, *(f"d{j}" for j in joints))


def check_joint_disturbance(source: str, joints) -> None:
    """Refuse a disturbance expression in :func:`disturbance_variables` that
    :func:`~ffntsm_cli.model.expressions.check_expression` refuses or that folds to an
    infinity, NaN or a complex number.

    Raises
    ------
    ExpressionError
    """
    derivative_texts(Expression.parse(source, disturbance_variables(joints)), "t", (0,))


class JointDisturbance:
    """``d(t, q, q')`` on every joint, one expression each.

    Parameters
    ----------
    sources : sequence of str
        One expression per joint, in joint order.
    joints : sequence of str
        The plant's joint names.
    """

    def __init__(self, sources, joints):
        variables = disturbance_variables(joints)
        self.sources = tuple(sources)
        self._fns = []
        for text in self.sources:
            ex = Expression.parse(text, variables)
            printed = derivative_texts(ex, "t", (0,))
            self._fns.append(ex.compile() if printed is None else ex.compile_text(printed[0]))

    def __call__(self, t, q, dq):
        """``d`` at time ``t`` for a batch of states.

        Parameters
        ----------
        t : float
        q, dq : ndarray, shape (N, n)

        Returns
        -------
        ndarray, shape (N, n)
        """
        args = (np.full(q.shape[0], float(t)), *q.T, *dq.T)
        out = np.empty(q.shape)
        for i, fn in enumerate(self._fns):
            out[:, i] = fn(*args)
        return out
