"""The planar two-link manipulator ``M(q) q'' + C(q, q') q' + g(q) = u + d``, as pure functions.

Joint ``q1`` is the angle of link 1 from the horizontal, ``q2`` the angle of link 2 relative to
link 1 (gravity along ``-y``); ``u`` are the joint torques (N m). Both parametrisations of the
literature reduce to four inertial constants and two gravity constants, the *parameter vector*
``q = [th1, th2, th3, th4, gc1, gc2]`` (indices :data:`TH1` ... :data:`GC2`) of every function
below::

    M(q)  = [[th1 + 2 th2 cos q2,  th3 + th2 cos q2],
             [th3 + th2 cos q2,    th4             ]]
    C(q, q') = [[h q2',  h (q1' + q2')],
                [-h q1', 0            ]],        h = -th2 sin q2
    g(q)  = [gc1 cos q1 + gc2 cos(q1 + q2),  gc2 cos(q1 + q2)]

``C`` is the Christoffel-symbol form, so ``M' - 2C`` is skew-symmetric, and ``g`` is the
gradient of the potential ``gc1 sin q1 + gc2 sin(q1 + q2)``.

* ``form: rigid_links`` -- link masses ``m1, m2`` (kg), lengths ``l1, l2`` (m), centres of mass
  ``lc1, lc2`` (m from the joint), inertias ``I1, I2`` about the centres (kg m^2), gravity ``g``
  (m/s^2, both forms; 0 for an arm moving in a horizontal plane) (Spong, Hutchinson &
  Vidyasagar, *Robot Modeling and Control*, Wiley 2006, ch. 7, the planar elbow manipulator)::

      th1 = m1 lc1^2 + m2 (l1^2 + lc2^2) + I1 + I2,  th2 = m2 l1 lc2,
      th3 = th4 = m2 lc2^2 + I2,  gc1 = (m1 lc1 + m2 l1) g,  gc2 = m2 lc2 g

* ``form: point_masses`` -- point masses ``m1, m2`` at the link ends, link lengths ``r1, r2``,
  rotor inertias ``J1, J2`` acting on each joint's own rate (Feng, Yu & Man, "Non-singular
  terminal sliding mode control of rigid manipulators", Automatica 38 (2002) 2159-2167)::

      th1 = (m1 + m2) r1^2 + m2 r2^2 + J1,  th2 = m2 r1 r2,  th3 = m2 r2^2,
      th4 = m2 r2^2 + J2,  gc1 = (m1 + m2) r1 g,  gc2 = m2 r2 g

  i.e. the rigid-link model with ``lc = l = r``, ``I = 0`` and ``diag(J1, J2)`` added to M.
  Several public MATLAB reproductions of that benchmark write ``(m1 + m2) r1 g cos q2`` in
  ``g1``; only ``cos q1`` is the gradient of the potential (with ``cos q2`` the unforced arm
  does not conserve energy), so this module uses ``cos q1``.

The engine form (issue 13) is ``q'' = F(q, q') + B(q) u + d`` with ``F = -M^-1 (C q' + g)`` and
``B = M^-1`` (:func:`arm_drift`, :func:`arm_input_gain`, both in :func:`arm_terms`); there
``d`` is an acceleration: a torque disturbance ``tau_d`` of the equation above is
``d = B tau_d``. Every function is a :func:`ffntsm_cli.model.jit.jitable` ufunc-style function:
floats or broadcasting arrays, one copy for numpy and numba.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import model_serializer, model_validator

from ffntsm_cli.model.jit import jitable, parameter_vector
from ffntsm_cli.model.params import between, positive
from ffntsm_cli.model.plants.base import PlantParams
from ffntsm_cli.model.plants.joints import JointPlant

#: Indices into the parameter vector.
TH1, TH2, TH3, TH4, GC1, GC2 = range(6)
#: Joints, their units and the valid region (for plugin metadata and messages).
JOINT_NAMES = ("q1", "q2")
UNITS = ("rad", "rad/s", "N m")
VALID_REGION = "det M(q) > 0 and finite states (all of R^4 for physical parameters)"

PHYS = "physics"
#: The fields of each form and their defaults (the forms share ``m1``, ``m2`` and ``g``).
FORM_FIELDS = {"rigid_links": ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2"),
               "point_masses": ("m1", "m2", "r1", "r2", "J1", "J2")}
#: ``rigid_links``: unit masses and lengths, uniform slender rods (``lc = l/2``,
#: ``I = m l^2/12`` unless given): a neutral arm, not a particular robot.
#: ``point_masses``: the numbers of the simulation example of Feng, Yu & Man (2002).
FORM_DEFAULTS = {"rigid_links": {"m1": 1.0, "m2": 1.0, "l1": 1.0, "l2": 1.0},
                 "point_masses": {"m1": 0.5, "m2": 1.5, "r1": 1.0, "r2": 0.8, "J1": 5.0,
                                  "J2": 5.0}}


def _nonnegative(symbol: str):
    return between(symbol, 0.0, None, PHYS, lo_open=False)


class TwoLinkArmParams(PlantParams):
    """Parameters of the two-link arm in either form (see the module docstring).

    Fields of the other form are refused; absent fields of the chosen form take
    :data:`FORM_DEFAULTS`. In ``rigid_links`` an absent ``lc_i`` or ``I_i`` stays absent and
    means a uniform rod (``lc_i = l_i/2``, ``I_i = m_i l_i^2/12``: :meth:`centre`,
    :meth:`inertia`), so that a case or sweep changing ``m_i`` or ``l_i`` changes them too.
    """

    form: Literal["rigid_links", "point_masses"] = "rigid_links"
    g: _nonnegative("g") = 9.8
    m1: positive("m1", PHYS) | None = None
    m2: positive("m2", PHYS) | None = None
    l1: positive("l1", PHYS) | None = None
    l2: positive("l2", PHYS) | None = None
    lc1: positive("lc1", PHYS) | None = None
    lc2: positive("lc2", PHYS) | None = None
    I1: _nonnegative("I1") | None = None
    I2: _nonnegative("I2") | None = None
    r1: positive("r1", PHYS) | None = None
    r2: positive("r2", PHYS) | None = None
    J1: _nonnegative("J1") | None = None
    J2: _nonnegative("J2") | None = None

    @model_validator(mode="before")
    @classmethod
    def _fill_form(cls, data):
        if not isinstance(data, dict) or data.get("form", "rigid_links") not in FORM_FIELDS:
            return data  # the field validation reports it
        data = dict(data)
        form = data.get("form", "rigid_links")
        other = next(f for f in FORM_FIELDS if f != form)
        foreign = [k for k in FORM_FIELDS[other]
                   if k not in FORM_FIELDS[form] and data.get(k) is not None]
        if foreign:
            raise ValueError(
                f"{', '.join(foreign)}: field(s) of form: {other}; form: {form} takes "
                f"{', '.join(FORM_FIELDS[form])} and g")
        for key, value in FORM_DEFAULTS[form].items():
            if data.get(key) is None:
                data[key] = value
        return data

    @model_validator(mode="after")
    def _centres_on_links(self):
        if self.form == "rigid_links":
            for i in (1, 2):
                if self.centre(i) > getattr(self, f"l{i}"):
                    raise ValueError(
                        f"lc{i} = {self.centre(i):g}: must satisfy 0 < lc{i} <= l{i} = "
                        f"{getattr(self, f'l{i}'):g} (the centre of mass lies on the link)")
        return self

    def centre(self, i: int) -> float:
        """``lc_i`` (``rigid_links``): as given, else ``l_i / 2`` (a uniform rod)."""
        lc = getattr(self, f"lc{i}")
        return getattr(self, f"l{i}") / 2.0 if lc is None else lc

    def inertia(self, i: int) -> float:
        """``I_i`` (``rigid_links``): as given, else ``m_i l_i^2 / 12`` (a uniform rod)."""
        inertia = getattr(self, f"I{i}")
        return getattr(self, f"m{i}") * getattr(self, f"l{i}") ** 2 / 12.0 if inertia is None \
            else inertia

    @model_serializer(mode="wrap")
    def _without_other_form(self, handler):
        return {k: v for k, v in handler(self).items() if v is not None}


def arm_parameter_vector(p: TwoLinkArmParams) -> np.ndarray:
    """The parameter vector ``[th1, th2, th3, th4, gc1, gc2]`` of validated parameters.

    Parameters
    ----------
    p : TwoLinkArmParams
        Either form (the module docstring gives both maps).

    Returns
    -------
    ndarray of float64
        Read-only, shape (6,).
    """
    if p.form == "point_masses":
        th1 = (p.m1 + p.m2) * p.r1**2 + p.m2 * p.r2**2 + p.J1
        th2, th3 = p.m2 * p.r1 * p.r2, p.m2 * p.r2**2
        return parameter_vector([th1, th2, th3, th3 + p.J2, (p.m1 + p.m2) * p.r1 * p.g,
                                 p.m2 * p.r2 * p.g])
    lc1, lc2 = p.centre(1), p.centre(2)
    th1 = p.m1 * lc1**2 + p.m2 * (p.l1**2 + lc2**2) + p.inertia(1) + p.inertia(2)
    th3 = p.m2 * lc2**2 + p.inertia(2)
    return parameter_vector([th1, p.m2 * p.l1 * lc2, th3, th3,
                             (p.m1 * lc1 + p.m2 * p.l1) * p.g, p.m2 * lc2 * p.g])


@jitable
def arm_mass(q, q1, q2):
    """Inertia matrix ``M(q)`` (symmetric): ``(m11, m12, m22)``, kg m^2 (``q1`` unused)."""
    c2 = np.cos(q2)
    return q[TH1] + 2.0 * q[TH2] * c2, q[TH3] + q[TH2] * c2, q[TH4] + 0.0 * c2


@jitable
def arm_coriolis(q, q1, q2, dq1, dq2):
    """Coriolis and centrifugal matrix ``C(q, q')`` (Christoffel form):
    ``(c11, c12, c21, c22)``, row-major."""
    h = -q[TH2] * np.sin(q2)
    return h * dq2, h * (dq1 + dq2), -h * dq1, 0.0 * h


@jitable
def arm_gravity(q, q1, q2):
    """Gravity torques ``g(q)`` (N m): ``(g1, g2)``."""
    c12 = np.cos(q1 + q2)
    return q[GC1] * np.cos(q1) + q[GC2] * c12, q[GC2] * c12


@jitable
def arm_input_gain(q, q1, q2):
    """``B(q) = M(q)^-1``, closed-form 2x2 inverse (symmetric): ``(b11, b12, b22)``."""
    m11, m12, m22 = arm_mass(q, q1, q2)
    det = m11 * m22 - m12 * m12
    return m22 / det, -m12 / det, m11 / det


@jitable
def _drift_with(q, q1, q2, dq1, dq2, b11, b12, b22):
    """``F = -B (C q' + g)`` with ``B = M^-1 = (b11, b12, b22)`` given."""
    c11, c12, c21, c22 = arm_coriolis(q, q1, q2, dq1, dq2)
    g1, g2 = arm_gravity(q, q1, q2)
    w1 = c11 * dq1 + c12 * dq2 + g1
    w2 = c21 * dq1 + c22 * dq2 + g2
    return -(b11 * w1 + b12 * w2), -(b12 * w1 + b22 * w2)


@jitable
def arm_drift(q, q1, q2, dq1, dq2):
    """``F(q, q') = -M^-1 (C(q, q') q' + g(q))`` (rad/s^2): ``(f1, f2)``."""
    b11, b12, b22 = arm_input_gain(q, q1, q2)
    return _drift_with(q, q1, q2, dq1, dq2, b11, b12, b22)


@jitable
def arm_terms(q, t, q1, q2, dq1, dq2):
    """The engine form ``q'' = F + B u + d``: ``(f1, f2, b11, b12, b21, b22)`` (``B``
    row-major; ``t`` unused); ``M^-1`` computed once for both."""
    b11, b12, b22 = arm_input_gain(q, q1, q2)
    f1, f2 = _drift_with(q, q1, q2, dq1, dq2, b11, b12, b22)
    return f1, f2, b11, b12, b12, b22


@jitable
def arm_valid(q, q1, q2, dq1, dq2):
    """Valid region: ``M(q)`` positive definite (``m11 > 0``, ``det M > 0``) and a finite
    state. With physical parameters ``M`` is positive definite at every ``q``."""
    m11, m12, m22 = arm_mass(q, q1, q2)
    det = m11 * m22 - m12 * m12
    finite = np.isfinite(q1) & np.isfinite(q2) & np.isfinite(dq1) & np.isfinite(dq2)
    return finite & (m11 > 0.0) & (det > 0.0) & np.isfinite(det)


class TwoLinkArm(JointPlant):
    """The planar two-link manipulator as an n = 2 plant ``q'' = F + B u + d`` (module
    docstring): ``F = -M^-1 (C q' + g)``, ``B = M^-1``, joints ``q1, q2``, inputs the joint
    torques. Entry point ``two_link_arm`` (:mod:`ffntsm_cli.model.plants.joints`)."""

    Params = TwoLinkArmParams
    dof = 2
    joints = JOINT_NAMES
    valid_region = VALID_REGION
    units = UNITS
    #: The unit of each input, the joint torques (figures and tables of n-joint runs).
    input_units = (UNITS[2], UNITS[2])
    state_names = ("angle", "angular velocity")
    joint_terms = staticmethod(arm_terms)
    joint_valid = staticmethod(arm_valid)

    def kernel_params(self):
        """``[th1, th2, th3, th4, gc1, gc2]`` (:func:`arm_parameter_vector`)."""
        return arm_parameter_vector(self.params)
