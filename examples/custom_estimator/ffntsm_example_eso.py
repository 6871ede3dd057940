"""An example estimator plugin: the linear extended state observer (ESO) of a double
integrator chain, with three states.

The ESO treats ``x1''`` (the input and the disturbance together) as a third state ``z2``
and observes ``y = x1`` with all three poles at ``-omega`` (Gao's bandwidth
parameterization, Z. Gao, "Scaling and bandwidth-parameterization based controller tuning",
ACC 2003)::

    z0' = z1 + 3 omega (y - z0)
    z1' = z2 + 3 omega^2 (y - z0)
    z2' =      omega^3 (y - z0)

``z1`` is the estimate of ``x2``. Sampled by one explicit Euler step per control sample of
length ``h``; the step's matrix has the triple eigenvalue ``1 - h omega``, so it is stable if
and only if ``h omega < 2`` (checked when the file is read). The two functions are pure and in
ufunc style, marked ``@jitable``: ffntsm runs them on numpy arrays and compiles the same
functions into its kernel.
"""

from __future__ import annotations

from ffntsm_cli.model.estimators.base import Estimator
from ffntsm_cli.model.jit import jitable
from ffntsm_cli.model.params import Strict, positive


class ESOParams(Strict):
    """The observer's bandwidth (rad/s)."""

    omega: positive("omega", "the ESO's poles, all at -omega")


@jitable
def eso_start(y1, p):
    """``(z0, z1, z2) = (y1, 0, 0)`` at the first sample."""
    return y1 + 0.0 * y1, 0.0 * y1, 0.0 * y1


@jitable
def eso_update(z, y1, h, p):
    """One explicit Euler step of length ``h`` with ``y1`` held; ``p = [omega]``."""
    w = p[0]
    e = y1 - z[0]
    return (z[0] + h * (z[1] + 3.0 * w * e),
            z[1] + h * (z[2] + 3.0 * w * w * e),
            z[2] + h * (w * w * w * e))


class ExtendedStateObserver(Estimator):
    """``estimator: {type: eso, omega}``: the linear ESO (module docstring)."""

    Params = ESOParams
    n_states = 3
    x2_index = 1
    start = staticmethod(eso_start)
    update = staticmethod(eso_update)

    def problems(self, h):
        """The explicit step's stability, ``h omega < 2``."""
        w = self.config.omega
        if h * w < 2.0:
            return []
        return [("omega", f"must satisfy h omega < 2 for the explicit step at the control "
                          f"period h = {h:g} s (got h omega = {h * w:g})")]
