"""Plants of n joints, ``q'' = F(q, q') + B(q) u + d`` with ``q`` in R^n (issue 13).

A :class:`JointPlant` is a :class:`~ffntsm_cli.model.plants.base.Plant` whose :attr:`dof` is
``n`` and whose model is a pair of pure functions of a parameter vector ``p``
(:func:`ffntsm_cli.model.jit.jitable`, ufunc style, one copy for numpy and numba):

* ``joint_terms(p, t, q_1, ..., q_n, dq_1, ..., dq_n) -> (F_1, ..., F_n, B_11, B_12, ...,
  B_nn)``, ``B`` row-major;
* ``joint_valid(p, q_1, ..., q_n, dq_1, ..., dq_n) -> bool``, the valid region (where ``B``
  is invertible and the model holds).

The one-joint interface of eq. (3) (:meth:`Plant.fb`, :meth:`Plant.kernel`) is not theirs:
:attr:`Plant.terms` stays None and :meth:`fb` and :meth:`valid` refuse, so the single-joint
engine can never integrate an n-joint plant by mistake. The n-joint engine is
:mod:`ffntsm_cli.engine.multi_joint`. The built-in ones are registered as ``ffntsm.plants``
entry points; a file that names one is validated by the n-joint schema
(:mod:`ffntsm_cli.config.joint_models`), never the one-joint one (docs/multi_joint.md).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numpy as np

from ffntsm_cli.model.plants.base import Plant


class JointPlant(Plant):
    """Base class of plants of :attr:`dof` joints (see the module docstring).

    A subclass sets :attr:`Params`, :attr:`dof`, :attr:`joints`, :attr:`valid_region`,
    :attr:`joint_terms`, :attr:`joint_valid` and implements :meth:`kernel_params`.

    Parameters
    ----------
    params : PlantParams
        Validated parameters.
    """

    #: Pure ``joint_terms(p, t, *q, *dq) -> (*F, *B row-major)``, as ``staticmethod(fn)``.
    joint_terms: ClassVar[Callable | None] = None
    #: Pure ``joint_valid(p, *q, *dq) -> bool``, as ``staticmethod(fn)``.
    joint_valid: ClassVar[Callable | None] = None

    def parameter_vector(self) -> np.ndarray:
        """The parameter vector ``p`` of :attr:`joint_terms` (float64, read-only)."""
        return self._kernel_params

    def drift_gain(self, q, dq, t: float = 0.0):
        """``F(q, q')`` and ``B(q)`` on a batch.

        Parameters
        ----------
        q, dq : ndarray, shape (N, n)
            Joint positions and rates.
        t : float
            Time, s (unused by the built-in plants).

        Returns
        -------
        F : ndarray, shape (N, n)
        B : ndarray, shape (N, n, n)
        """
        n = self.dof
        out = type(self).joint_terms(self._kernel_params, t, *q.T, *dq.T)
        N = q.shape[0]
        F, B = np.empty((N, n)), np.empty((N, n * n))
        for i in range(n):
            F[:, i] = out[i]
        for i in range(n * n):
            B[:, i] = out[n + i]
        return F, B.reshape(N, n, n)

    def inside(self, q, dq):
        """Boolean mask (N,): where ``(q, q')`` lies in the valid region."""
        mask = type(self).joint_valid(self._kernel_params, *q.T, *dq.T)
        return np.broadcast_to(np.asarray(mask, dtype=bool), (q.shape[0],))

    def kernel(self):
        """None: the one-joint kernel of eq. (3) does not apply (module docstring)."""
        return None

    def _refuse(self, *args):
        raise NotImplementedError(
            f"{type(self).__name__} has {self.dof} joints ({', '.join(self.joints)}); the "
            "single-joint engine cannot run it: use ffntsm_cli.engine.multi_joint")

    fb = _refuse
    valid = _refuse
    rate = _refuse

    def validate_initial_state(self, x1, x2) -> str | None:
        """A message when ``q(0) = x1``, ``q'(0) = x2`` (sequences of :attr:`dof`) is outside
        the valid region or of the wrong length, else None."""
        q, dq = np.atleast_1d(np.asarray(x1, float)), np.atleast_1d(np.asarray(x2, float))
        if q.shape != (self.dof,) or dq.shape != (self.dof,):
            return (f"initial state: {self.dof} positions and {self.dof} rates for the joints "
                    f"{', '.join(self.joints)}")
        if not bool(self.inside(q[None, :], dq[None, :])[0]):
            return f"initial state must lie in the valid region {self.valid_region}"
        return None
