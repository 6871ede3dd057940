"""The disturbance of an n-joint plant: one expression per joint (issue 13).

Each joint's disturbance ``d_i(t, q, q')`` is an expression (:mod:`ffntsm_cli.model.expressions`)
in ``t``, the joint positions by name and the joint rates by name with a ``d`` before it
(``t, q1, q2, dq1, dq2`` on the two-link arm, :func:`disturbance_variables`), an acceleration
on joint ``i`` (``q'' = F + B u + d``), or, with ``enters="input"``, a disturbance in the
input's units (``q'' = F + B (u + d)``: the joint torques of ``M q'' + C q' + g = u + d``).
:class:`JointDisturbance` evaluates them on a batch for
:func:`ffntsm_cli.engine.multi_joint.simulate_joints` and gives their printed texts to the
compiled engine (:mod:`ffntsm_cli.engine.joint_kernels`), which writes them into its module as
the one-joint kernels do (:meth:`ffntsm_cli.model.signals.Disturbance.kernel_source`).
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.model.errors import ExpressionError
from ffntsm_cli.model.expression_cache import derivative_texts
from ffntsm_cli.model.expressions import PRINTED_NAMES, Expression


def disturbance_variables(joints) -> tuple[str, ...]:
    """``("t", *joints, *("d" + j for j in joints))``, the variables of a joint's disturbance.

    Raises
    ------
    ExpressionError
        A joint name that is not an identifier, starts with ``_``, is ``t`` or shadows a
        function or constant of the expression grammar (``e``, ``pi``, ``exp``...), or two
        variables of the same name.
    """
    names = ("t", *joints, *(f"d{j}" for j in joints))
    for j in joints:
        if not str(j).isidentifier() or j.startswith("_") or j == "t" or j in PRINTED_NAMES:
            raise ExpressionError(f"joint name {j!r} cannot be a variable of a disturbance "
                                  "(an identifier other than t, _..., and the grammar's names)")
    if len(set(names)) != len(names):
        raise ExpressionError(f"joint names {', '.join(joints)}: their variables "
                              f"{', '.join(names)} repeat a name")
    return names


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
    """One disturbance expression per joint, ``d(t, q, q') -> (N, n)``.

    Parameters
    ----------
    sources : sequence of str
        One expression per joint (``"0"`` for none), in the variables of
        :func:`disturbance_variables`.
    joints : tuple of str
        The plant's joint names.
    enters : {"acceleration", "input"}
        Where ``d`` acts (:data:`ENTERS`, ``disturbance_enters``): an acceleration on each
        joint, or with the input, in its units; the engines then take ``B d`` with the ``B``
        of the point they integrate (:func:`ffntsm_cli.engine.multi_joint.disturbance_at`;
        the compiled engine's ``dist_into``).

    Raises
    ------
    ExpressionError
        An expression that is refused, or a number of expressions other than the joints'.
    ValueError
        ``enters`` not in :data:`ENTERS`.
    """

    def __init__(self, sources, joints, enters: str = "acceleration"):
        joints, sources = tuple(joints), tuple(sources)
        if len(sources) != len(joints):
            raise ExpressionError(f"disturbance: {len(sources)} expressions for the "
                                  f"{len(joints)} joints {', '.join(joints)}: give one per joint")
        if enters not in ENTERS:
            raise ValueError(f"enters must be one of {', '.join(ENTERS)}, got {enters!r}")
        self.joints, self.sources, self.enters = joints, sources, enters
        self.variables = disturbance_variables(joints)
        self.expressions = tuple(Expression.parse(s, self.variables) for s in sources)
        texts = [derivative_texts(ex, "t", (0,)) for ex in self.expressions]
        self._printed = tuple(None if tx is None else tx[0] for tx in texts)
        self._fns = tuple(ex.compile() if tx is None else ex.compile_text(tx[0])
                          for ex, tx in zip(self.expressions, texts, strict=True))

    def __call__(self, t, q, dq):
        """Every joint's ``d_i`` at time ``t`` (float) on the batch ``q``, ``dq`` (N, n):
        an array (N, n)."""
        q, dq = np.atleast_2d(q), np.atleast_2d(dq)
        columns = (*q.T, *dq.T)
        out = np.empty((q.shape[0], len(self._fns)))
        with np.errstate(all="ignore"):
            for j, fn in enumerate(self._fns):  # a constant in q, dq fills its column
                out[:, j] = fn.raw(t, *columns)
        return out

    def kernel_sources(self) -> tuple[str, ...] | None:
        """The printed expression of each joint for a compiled kernel, or None when one has
        none (:meth:`ffntsm_cli.model.expressions.Expression.printed`)."""
        return None if any(p is None for p in self._printed) else self._printed


#: Where a disturbance acts: ``acceleration`` (``q'' = F + B u + d``) or ``input``
#: (``q'' = F + B (u + d)``).
ENTERS = ("acceleration", "input")
