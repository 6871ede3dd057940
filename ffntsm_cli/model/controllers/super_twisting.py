"""The super-twisting controller (A. Levant, "Sliding order and sliding accuracy in sliding mode
control", IJC 58(6), 1993): the usual continuous sliding-mode baseline, with an internal state.

Tracking-error form (31): ``e1' = e2``, ``e2' = f - x1d'' + b u + d``. With the linear surface
``s = e2 + c e1`` and the integral state ``v``::

    u  = -b^-1 [ f - x1d'' + c e2 + k1 |s|^(1/2) sign(s) - v ]
    v' = -k2 sign(s)

the closed loop is, with ``w = v + d``::

    s' = -k1 |s|^(1/2) sign(s) + w
    w' = -k2 sign(s) + d'

the super-twisting algorithm, which brings ``s`` and ``s'`` to 0 in finite time when the
disturbance's derivative is bounded, ``|d'| <= C``; on ``s = 0``, ``e1' = -c e1`` (exponential,
not finite-time) and ``v = -d``: the integral state estimates the disturbance. The input is
continuous in time (the discontinuous ``sign`` acts on ``u'`` only).

Gain conditions (``C`` bounds ``|d'|``):

* Levant's sufficient condition (A. Levant, "Robust exact differentiation via sliding mode
  technique", Automatica 34(3), 379-384, 1998, for the same closed loop written as a
  differentiator): ``k2 > C`` and ``k1^2 >= 4 C (k2 + C)/(k2 - C)``
  (:func:`super_twisting_condition`; :func:`super_twisting_rate_bound` is the largest ``C``
  it admits for given gains);
* J. A. Moreno and M. Osorio, "Strict Lyapunov functions for the super-twisting algorithm",
  IEEE TAC 57(4), 1035-1040, 2012, prove the finite-time convergence with quadratic strict
  Lyapunov functions (for any ``k1, k2 > 0`` without disturbance; with perturbations under
  conditions on the gains given there) and estimate the convergence time;
* Levant (2003, "Higher-order sliding modes, differentiation and output-feedback control",
  IJC 76(9-10)) recommends ``k1 = 1.5 C^(1/2)``, ``k2 = 1.1 C``, outside the 1998 set.

The convergence time depends on the initial state (finite-time, not fixed-time): there is no
bound independent of it, so :meth:`SuperTwisting.bound` is None. Defaults ``c = 2, k1 = 15,
k2 = 10`` satisfy Levant's condition for ``|d'| <= super_twisting_rate_bound(15, 10)``
(about 7.6).

The law :func:`super_twisting_law` is pure and in ufunc style (:mod:`ffntsm_cli.model.jit`),
with the signature the engine calls a stateful law with:
``law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b, z) -> (u, s, dz)`` where ``z = (v,)`` is
the state and ``dz = (v',)`` its derivative; the fixed-step engine (``rk4``, ``euler``)
carries ``v`` per trajectory and integrates it with the plant's state
(:mod:`ffntsm_cli.engine.loop`: with sampled control ``v`` is a discrete-time integrator on
the sample clock, with continuous control one more RK4 state) and records it
(``Trajectory.state["v"]``); the adaptive integrator refuses it. Registered as
``super_twisting``. Overview: docs/robustness.md#the-super-twisting-controller.

:class:`SuperTwistingDiscrete` (``super_twisting_discrete``) is the same law with ``v`` a
discrete state, advanced by one explicit Euler step per control sample
(:func:`super_twisting_discrete_law`; docs/robustness.md#discrete-controller-states).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from ffntsm_cli.model.controllers.base import Controller, ControllerParams
from ffntsm_cli.model.differentiator import levant_condition
from ffntsm_cli.model.elementary import sig
from ffntsm_cli.model.jit import jitable
from ffntsm_cli.model.params import positive

SRC = "super-twisting, Levant 1998"

#: The parameter vector of :func:`super_twisting_law`: these fields of
#: :class:`SuperTwistingParams`, in order.
LAW_FIELDS = ("c", "k1", "k2")
C, K1, K2 = range(len(LAW_FIELDS))


class SuperTwistingParams(ControllerParams):
    """Surface slope ``c`` and the gains ``k1`` (of ``|s|^(1/2)``), ``k2`` (of ``v'``)."""

    c: positive("c", "surface s = e2 + c e1") = 2.0
    k1: positive("k1", f"{SRC}: k1^2 >= 4 C (k2 + C)/(k2 - C)") = 15.0
    k2: positive("k2", f"{SRC}: k2 > C = sup|d'|") = 10.0


@jitable
def super_twisting_law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b, z):
    """``(u, s, dz)``: the input, the surface ``s = e2 + c e1`` and ``dz = (-k2 sign(s),)``,
    the derivative of the state ``z = (v,)`` (module docstring)."""
    s = e2 + p[C] * e1
    v = z[0]
    u = -(f - ddx1d + p[C] * e2 + p[K1] * sig(s, 0.5) - v) / b
    return u, s, (-p[K2] * np.sign(s),)


def super_twisting_condition(k1: float, k2: float, rate: float) -> bool:
    """Levant's (1998) sufficient condition for ``|d'| <= rate``:
    ``k2 > rate`` and ``k1^2 >= 4 rate (k2 + rate)/(k2 - rate)`` (any positive gains when
    ``rate = 0``)."""
    if rate == 0.0:
        return k1 > 0.0 and k2 > 0.0
    return levant_condition(k1 / math.sqrt(rate), k2 / rate)  # k1 = lambda1 C^(1/2), k2 = lambda0 C


def super_twisting_rate_bound(k1: float, k2: float) -> float:
    """The largest ``C = sup|d'|`` for which Levant's condition holds.

    ``k1^2 (k2 - C) >= 4 C (k2 + C)`` is ``4 C^2 + (4 k2 + k1^2) C - k1^2 k2 <= 0``, so
    ``C <= [sqrt((4 k2 + k1^2)^2 + 16 k1^2 k2) - (4 k2 + k1^2)]/8`` (below ``k2``).
    """
    a = 4.0 * k2 + k1 * k1
    return (math.sqrt(a * a + 16.0 * k1 * k1 * k2) - a) / 8.0


class SuperTwisting(Controller):
    """The super-twisting controller with the linear surface ``s = e2 + c e1``."""

    Params = SuperTwistingParams
    summary = "super-twisting (Levant), s = e2 + c e1, continuous input, integral state v"
    law = staticmethod(super_twisting_law)
    law_fields = LAW_FIELDS
    #: Names of the controller's states ``z``, integrated from :meth:`initial_state`.
    state_names: ClassVar[tuple[str, ...]] = ("v",)

    def initial_state(self):
        """``v(0) = 0``: no disturbance estimate yet."""
        return [0.0]

    def surface(self, e1, e2):
        """``s = e2 + c e1``."""
        return e2 + self.params.c * e1

    def control(self, c):
        """Not available: the law needs the state ``v``, which :class:`ControlInput
        <ffntsm_cli.model.controllers.base.ControlInput>` does not hold; the engine calls
        :func:`super_twisting_law` with the state it carries (:mod:`ffntsm_cli.engine.loop`)."""
        raise NotImplementedError(
            "the super-twisting controller has an internal state (v): its law is evaluated by "
            "the engine, which carries the state (law(..., z) -> (u, s, dz))")


@jitable
def super_twisting_discrete_law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b, z, zd, ts):
    """``(u, s, dz, zd_next)``: the input and surface of :func:`super_twisting_law` with
    ``v = zd[0]``, no continuous state (``dz = ()``), and the explicit Euler step
    ``v_{k+1} = v_k + T (-k2 sign(s_k))``, ``T = ts`` the control period
    (:class:`SuperTwistingDiscrete`)."""
    s = e2 + p[C] * e1
    v = zd[0]
    u = -(f - ddx1d + p[C] * e2 + p[K1] * sig(s, 0.5) - v) / b
    return u, s, (), (v + ts * (-p[K2] * np.sign(s)),)


class SuperTwistingDiscrete(SuperTwisting):
    """The discrete-time super-twisting controller: the explicit (forward) Euler
    discretisation of :class:`SuperTwisting`'s integral state on the control sample clock.

    At sample ``k`` (time ``t_k``, control period ``T``: ``control.period``, or
    ``simulation.dt`` without a control section)::

        s_k     = e2(t_k) + c e1(t_k)
        u_k     = -b^-1 [ f - x1d'' + c e2 + k1 |s_k|^(1/2) sign(s_k) - v_k ]
        v_{k+1} = v_k - T k2 sign(s_k),        v_0 = 0

    ``u_k`` held until the next sample (zero-order hold). ``v`` is a discrete state
    (:attr:`~ffntsm_cli.model.controllers.base.Controller.discrete_state_names`), recorded as
    ``Trajectory.state["v"]`` (the ``v_k`` that ``u_k`` used). This is the usual digital
    implementation of the super-twisting algorithm of A. Levant, "Sliding order and sliding
    accuracy in sliding mode control", IJC 58(6), 1247-1263, 1993, where its behaviour under
    sampling is analysed (the real-sliding accuracy ``|s| = O(T^2)`` with a sampling interval
    ``T``); the gains and their conditions are :class:`SuperTwisting`'s (module docstring).
    The explicit scheme chatters at the sampling frequency; the implicit discretisation of
    B. Brogliato, A. Polyakov and D. Efimov, "The implicit discretization of the
    super-twisting sliding-mode control algorithm", IEEE TAC 65(8), 3707-3713, 2020, reduces
    that chattering and is not implemented here.

    It is the engine's sampled super-twisting written as a discrete-time system: with
    ``control_update = "sampled"`` the engine integrates :class:`SuperTwisting`'s ``v`` with
    its derivative held over each step (:mod:`ffntsm_cli.engine.loop`), and over a control
    period of ``p`` steps adds ``dt (-k2 sign(s_k))`` ``p`` times where this adds
    ``T (-k2 sign(s_k))`` once: the two agree to rounding (the same operations, bit for bit,
    when every step is a sample). With ``control_update = "continuous"`` they differ: there
    :class:`SuperTwisting`'s ``v`` is one more RK4 state, while this ``v`` stays on the
    sample clock.
    """

    summary = ("super-twisting (Levant), explicit Euler discrete-time integral state v on the "
               "control sample clock")
    law = staticmethod(super_twisting_discrete_law)
    state_names: ClassVar[tuple[str, ...]] = ()
    #: The discrete state, updated at each control sample.
    discrete_state_names: ClassVar[tuple[str, ...]] = ("v",)

    def initial_state(self):
        """No continuous state."""
        return []

    def initial_discrete_state(self):
        """``v_0 = 0``: no disturbance estimate yet."""
        return [0.0]

    def control(self, c):
        """Not available: the law needs the discrete state ``v``, which the engine carries
        (``law(..., z, zd, ts) -> (u, s, dz, zd_next)``)."""
        raise NotImplementedError(
            "the discrete-time super-twisting controller has a discrete state (v): its law is "
            "evaluated by the engine, which carries it (law(..., z, zd, ts) -> (u, s, dz, zn))")
