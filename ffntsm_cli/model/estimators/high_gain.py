"""The linear high-gain observer as an estimator plugin (``type: high_gain``).

For ``y = x1`` with ``x1' = x2`` (H. K. Khalil, *Nonlinear Systems*, 3rd ed., Prentice Hall
2002, sec. 14.5, the observer of the double integrator chain)::

    z0' = z1 + (a1/eps) (y - z0)
    z1' =      (a2/eps^2) (y - z0)

with ``a1, a2 > 0`` (``s^2 + a1 s + a2`` Hurwitz) and a small ``eps > 0``: the estimation error
decays like ``exp(-t/eps)`` (its poles are ``mu/eps``, ``mu`` the roots of
``mu^2 + a1 mu + a2``), and for a bounded ``x1''`` its steady part is ``O(eps)``. From ``y`` to
``z1`` the observer is the filtered derivative

    G(s) = (a2/eps^2) s / (s^2 + (a1/eps) s + a2/eps^2),

so a ramp ``y = a t`` gives ``z1 -> a`` exactly, a sine its derivative through ``G(j omega)``.
The defaults ``a1 = 2, a2 = 1`` put both poles at ``-1/eps``.

Sampled form (:func:`high_gain_update`): one **explicit Euler** step per control sample of
length ``h`` with this sample's ``y`` held, ``z_m = z_{m-1} + h F(z_{m-1}, y_m)`` (as Levant's
differentiator is sampled). With ``r = h/eps`` its matrix has the eigenvalues ``1 + r mu``;
they lie inside the unit circle (Jury's conditions on
``zeta^2 + (a1 r - 2) zeta + (1 - a1 r + a2 r^2)``) if and only if

    r < a1/a2,    a2 r^2 - a1 r + 2 > 0,    a2 r^2 - 2 a1 r + 4 > 0

(for ``a1 = 2, a2 = 1``: ``h/eps < 2``). :meth:`HighGain.problems` refuses a file whose
control period breaks them (:func:`euler_stable`). ``start``: ``z0 = y``, ``z1 = 0``.
"""

from __future__ import annotations

from ffntsm_cli.model.estimators.base import Estimator
from ffntsm_cli.model.jit import jitable
from ffntsm_cli.model.params import Strict, positive

SRC = "Khalil 2002, sec. 14.5"

#: Indices into the parameter vector.
EPS, A1, A2 = range(3)


class HighGainParams(Strict):
    """``eps`` (s, the observer's time scale) and the Hurwitz coefficients ``a1, a2``."""

    eps: positive("eps", f"{SRC}: the error decays like exp(-t/eps)")
    a1: positive("a1", f"{SRC}: s^2 + a1 s + a2 Hurwitz") = 2.0
    a2: positive("a2", f"{SRC}: s^2 + a1 s + a2 Hurwitz") = 1.0


def euler_stable(r: float, a1: float, a2: float) -> bool:
    """True when the explicit Euler step with ``r = h/eps`` is stable (module docstring)."""
    return r < a1 / a2 and a2 * r * r - a1 * r + 2.0 > 0.0 and a2 * r * r - 2.0 * a1 * r + 4.0 > 0.0


@jitable
def high_gain_derivative(z0, z1, y, p):
    """``(z0', z1')`` of the observer at the measurement ``y`` (module docstring)."""
    eps = p[EPS]
    e = y - z0
    return z1 + (p[A1] / eps) * e, (p[A2] / (eps * eps)) * e


@jitable
def high_gain_start(y1, p):
    """``(z0, z1) = (y1, 0)`` at the first sample."""
    return y1 + 0.0 * y1, 0.0 * y1


@jitable
def high_gain_update(z, y1, h, p):
    """One explicit Euler step of length ``h`` with the sample ``y1`` held;
    ``p = [eps, a1, a2]``."""
    d0, d1 = high_gain_derivative(z[0], z[1], y1, p)
    return z[0] + h * d0, z[1] + h * d1


class HighGain(Estimator):
    """``estimator: {type: high_gain, eps, a1, a2}``: Khalil's linear high-gain observer."""

    Params = HighGainParams
    n_states = 2
    x2_index = 1
    start = staticmethod(high_gain_start)
    update = staticmethod(high_gain_update)

    def problems(self, h: float) -> list[tuple[str, str]]:
        """The explicit step's stability at the control period ``h`` (module docstring)."""
        c = self.config
        if euler_stable(h / c.eps, c.a1, c.a2):
            return []
        bound = " (h/eps < 2 for a1 = 2, a2 = 1)" if (c.a1, c.a2) == (2.0, 1.0) else ""
        return [("eps", f"the explicit step is unstable at the control period h = {h:g} s: "
                        f"h/eps = {h / c.eps:g} breaks h/eps < a1/a2, a2 (h/eps)^2 - a1 h/eps "
                        f"+ 2 > 0 and a2 (h/eps)^2 - 2 a1 h/eps + 4 > 0{bound}; raise eps or "
                        f"shorten control.period")]
