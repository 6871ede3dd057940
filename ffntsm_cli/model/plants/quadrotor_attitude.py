"""A quadrotor's attitude: roll, pitch and yaw as a three-joint plant, as pure functions.

The state is the Z-Y-X Euler angles ``eta = (phi, theta, psi)`` (roll about x, pitch about y,
yaw about z; ``R = Rz(psi) Ry(theta) Rx(phi)``) and their rates. The body rates are
``w = W(eta) eta'`` with::

    W(eta) = [[1,  0,         -sin theta         ],
              [0,  cos phi,    sin phi cos theta ],
              [0, -sin phi,    cos phi cos theta ]],     det W = cos theta

and the body obeys Euler's equations with the rotors' gyroscopic torque,
``J w' = tau - w x (J w) - w x (Jr Omega_r e3)``, ``J = diag(Ix, Iy, Iz)``. The inputs follow
Bouabdallah & Siegwart ("Backstepping and sliding-mode techniques applied to an indoor micro
quadrotor", ICRA 2005; S. Bouabdallah, "Design and control of quadrotors with application to
autonomous flying", PhD thesis, EPFL, 2007): ``u = (U2, U3, U4)``, the roll and pitch thrust
differences (N) acting at the arm ``l`` and the yaw torque (N m), so ``tau = (l U2, l U3, U4)``;
``Omega_r`` is the residual rotor speed ``Omega2 + Omega4 - Omega1 - Omega3`` (rad/s), held
constant here (a parameter: the plant must be affine in ``u``). The engine form is::

    eta'' = F(eta, eta') + B(eta) u + d,
    F = W^-1 (J^-1 (-w x J w - w x Jr Omega_r e3) - (dW/dt) eta'),
    B = W^-1 J^-1 diag(l, l, 1)

``B`` is invertible exactly where ``W`` is, ``|theta| < pi/2``: the valid region.

``kinematics: full`` (the default) uses this ``W(eta)``; ``kinematics: small_angle`` sets
``w = eta'`` (``W = I``), which gives Bouabdallah's printed model (``phi'' = theta' psi'
(Iy - Iz)/Ix - Jr/Ix theta' Omega_r + l/Ix U2`` and its two companions). The full map is the
default because it is the rigid body's exact model at any attitude with ``|theta| < pi/2``
(where the stated valid region comes from) and it costs a few trigonometric terms; the
small-angle one is the literature's benchmark, an approximation near level attitude, kept to
compare with published results. Both conserve the kinetic energy of the unforced body, and in
both the gyroscopic term does no work. The parameter vector is
``[Ix, Iy, Iz, l, Jr, Omega_r, full]`` (indices :data:`IX` ... :data:`FULL`, ``full`` 1 or 0).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import model_validator

from ffntsm_cli.model.jit import jitable, parameter_vector
from ffntsm_cli.model.params import Number, between, positive
from ffntsm_cli.model.plants.base import PlantParams
from ffntsm_cli.model.plants.joints import JointPlant

#: Indices into the parameter vector.
IX, IY, IZ, ARM, JR, OMEGA_R, FULL = range(7)
#: Joints, units of (angle, rate) and of the three inputs, and the valid region.
JOINT_NAMES = ("phi", "theta", "psi")
UNITS = ("rad", "rad/s")
INPUT_UNITS = ("N", "N", "N m")
VALID_REGION = "|theta| < pi/2 (pitch), finite states"

#: Where the default numbers come from.
SOURCE = "Bouabdallah & Siegwart 2005 (OS4 quadrotor)"


class QuadrotorAttitudeParams(PlantParams):
    """Principal inertias ``Ix, Iy, Iz`` (kg m^2), arm ``l`` (m), rotor inertia ``Jr``
    (kg m^2), residual rotor speed ``omega_r`` (rad/s) and the Euler-rate map.

    Defaults: the OS4 quadrotor of Bouabdallah & Siegwart (2005) and Bouabdallah's thesis
    (2007): ``Ix = Iy = 7.5e-3``, ``Iz = 1.3e-2``, ``l = 0.23``, ``Jr = 6e-5``. ``omega_r = 0``
    (balanced rotors: no gyroscopic torque) because those sources give no value; near OS4's
    hover speed ``Omega_h = sqrt(m g / (4 b)) = 226 rad/s`` (``m = 0.65 kg``,
    ``b = 3.13e-5 N s^2``) a yaw torque ``U4 = d (Omega2^2 + Omega4^2 - Omega1^2 - Omega3^2)``
    needs ``omega_r = U4 / (2 d Omega_h)``, 30 rad/s for 0.01 N m (``d = 7.5e-7 N m s^2``).
    The inertias must be those of a rigid body: each at most the sum of the other two.
    """

    Ix: positive("Ix", SOURCE) = 7.5e-3
    Iy: positive("Iy", SOURCE) = 7.5e-3
    Iz: positive("Iz", SOURCE) = 1.3e-2
    l: positive("l", SOURCE) = 0.23
    Jr: between("Jr", 0.0, None, SOURCE, lo_open=False) = 6e-5
    omega_r: Number = 0.0
    kinematics: Literal["full", "small_angle"] = "full"

    @model_validator(mode="after")
    def _rigid_body(self):
        i = {"Ix": self.Ix, "Iy": self.Iy, "Iz": self.Iz}
        for name, value in i.items():
            rest = [k for k in i if k != name]
            if value > i[rest[0]] + i[rest[1]]:
                raise ValueError(
                    f"{name} = {value:g}: must satisfy {name} <= {rest[0]} + {rest[1]} = "
                    f"{i[rest[0]] + i[rest[1]]:g} (principal inertias of a rigid body)")
        return self


def quadrotor_parameter_vector(p: QuadrotorAttitudeParams) -> np.ndarray:
    """The parameter vector ``[Ix, Iy, Iz, l, Jr, omega_r, full]`` of validated parameters.

    Parameters
    ----------
    p : QuadrotorAttitudeParams

    Returns
    -------
    ndarray of float64
        Read-only, shape (7,).
    """
    return parameter_vector([p.Ix, p.Iy, p.Iz, p.l, p.Jr, p.omega_r,
                             float(p.kinematics == "full")])


@jitable
def quadrotor_body_rates(q, phi, theta, dphi, dtheta, dpsi):
    """Body rates ``w = W(eta) eta'`` (rad/s): ``(wx, wy, wz)`` (``eta'`` itself when
    ``kinematics: small_angle``)."""
    a, b = phi * q[FULL], theta * q[FULL]
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    return dphi - dpsi * sb, dtheta * ca + dpsi * sa * cb, -dtheta * sa + dpsi * ca * cb


@jitable
def quadrotor_drift(q, phi, theta, psi, dphi, dtheta, dpsi):
    """``F = W^-1 (J^-1 (-w x J w - w x Jr Omega_r e3) - (dW/dt) eta')`` (rad/s^2):
    ``(f_phi, f_theta, f_psi)`` (``psi`` unused)."""
    wx, wy, wz = quadrotor_body_rates(q, phi, theta, dphi, dtheta, dpsi)
    h = q[JR] * q[OMEGA_R]  # the rotors' angular momentum along the body z axis
    ax = (wy * wz * (q[IY] - q[IZ]) - h * wy) / q[IX]  # Euler's equations, body frame
    ay = (wz * wx * (q[IZ] - q[IX]) + h * wx) / q[IY]
    az = wx * wy * (q[IX] - q[IY]) / q[IZ]
    a, b = phi * q[FULL], theta * q[FULL]
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    # (dW/dt) eta' (zero when W = I)
    vx = -dpsi * dtheta * cb * q[FULL]
    vy = (-dtheta * dphi * sa + dpsi * dphi * ca * cb - dpsi * dtheta * sa * sb) * q[FULL]
    vz = (-dtheta * dphi * ca - dpsi * dphi * sa * cb - dpsi * dtheta * ca * sb) * q[FULL]
    ex, ey, ez = ax - vx, ay - vy, az - vz
    return (ex + (sa * ey + ca * ez) * sb / cb, ca * ey - sa * ez, (sa * ey + ca * ez) / cb)


@jitable
def quadrotor_input_gain(q, phi, theta, psi):
    """``B(eta) = W^-1 J^-1 diag(l, l, 1)``: ``(b11, b12, b13, b21, ..., b33)``, row-major
    (``psi`` unused)."""
    a, b = phi * q[FULL], theta * q[FULL]
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    kx, ky, kz = q[ARM] / q[IX], q[ARM] / q[IY], 1.0 / q[IZ]
    zero = 0.0 * ca
    return (kx + zero, sa * sb / cb * ky, ca * sb / cb * kz,
            zero, ca * ky, -sa * kz,
            zero, sa / cb * ky, ca / cb * kz)


@jitable
def quadrotor_terms(q, t, phi, theta, psi, dphi, dtheta, dpsi):
    """The engine form ``eta'' = F + B u + d``: ``(f1, f2, f3, b11, ..., b33)`` (``B``
    row-major; ``t`` unused)."""
    f1, f2, f3 = quadrotor_drift(q, phi, theta, psi, dphi, dtheta, dpsi)
    b11, b12, b13, b21, b22, b23, b31, b32, b33 = quadrotor_input_gain(q, phi, theta, psi)
    return f1, f2, f3, b11, b12, b13, b21, b22, b23, b31, b32, b33


@jitable
def quadrotor_valid(q, phi, theta, psi, dphi, dtheta, dpsi):
    """Valid region: ``|theta| < pi/2`` (where ``W`` and ``B`` are invertible; also the
    range of the Z-Y-X angles) and a finite state."""
    finite = np.isfinite(phi) & np.isfinite(psi) & np.isfinite(dphi) & np.isfinite(dtheta)
    return finite & np.isfinite(dpsi) & (np.abs(theta) < np.pi / 2)


class QuadrotorAttitude(JointPlant):
    """A quadrotor's roll, pitch and yaw as an n = 3 plant ``eta'' = F + B u + d`` (module
    docstring), joints ``phi, theta, psi``, inputs ``(U2, U3, U4)``. Entry point
    ``quadrotor_attitude`` (:mod:`ffntsm_cli.model.plants.joints`)."""

    Params = QuadrotorAttitudeParams
    dof = 3
    joints = JOINT_NAMES
    valid_region = VALID_REGION
    units = (*UNITS, "N")
    #: The unit of each input (figures and tables of n-joint runs).
    input_units = INPUT_UNITS
    state_names = ("angle", "angular velocity")
    joint_terms = staticmethod(quadrotor_terms)
    joint_valid = staticmethod(quadrotor_valid)

    def kernel_params(self):
        """``[Ix, Iy, Iz, l, Jr, omega_r, full]`` (:func:`quadrotor_parameter_vector`)."""
        return quadrotor_parameter_vector(self.params)
