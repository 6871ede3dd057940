"""The built-in laws on n joints: the paper's (33) in vector form (issue 13).

For ``q'' = F(q, q') + B(q) u + d`` with ``q`` in R^n, every built-in law runs per joint: the
surface ``s_i`` and the reaching terms on each channel, and::

    u = -B^-1 [ F - q''_d + bracket ],     bracket_i = the law's own bracket on joint i

(eq. (33) of the proposed controller, and the same form for the peers (34), (36), (39)). The
scalar law is reused as it is, one copy of each law: called on channel ``i`` with ``f = F_i``
and ``b = 1`` it returns ``v_i = -[F_i - q''_di + bracket_i]`` (division by 1 is exact), so
``u`` solves ``B u = v`` (:func:`solve`). For a diagonal ``B`` the solve is ``u_i = v_i / B_ii``,
the very operations of the scalar law's ``-bracket / b``: a decoupled plant gives, joint by
joint, the n = 1 results bit for bit.

Gains are per joint (:func:`joint_controllers`): a number applies to every joint, a list of n
numbers sets each. Everything here is pure numpy on batches (``(N, n)`` arrays).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import ValidationError

from ffntsm_cli.model import registry
from ffntsm_cli.model.errors import ConfigError


@dataclass(frozen=True)
class VectorLaw:
    """One controller on n joints.

    Attributes
    ----------
    label : str
        The controller's label.
    law : callable
        The built-in scalar law ``law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b) -> (u, s)``
        (:class:`~ffntsm_cli.model.controllers.base.ControllerKernel`).
    params : ndarray, shape (n, P)
        Row ``i``: joint ``i``'s parameter vector of ``law``.
    controllers : tuple of Controller
        Joint ``i``'s scalar controller (its surface, its bound).
    state_names : tuple of str
        The law's controller states per joint (``("v",)`` for super-twisting, empty for a
        stateless law); a stateful law is ``law(..., f, b, z) -> (u, s, dz)`` on each joint.
    z0 : ndarray, shape (n, nz)
        Row ``i``: joint ``i``'s initial controller state (:meth:`Controller.initial_state`).
    discrete_names : tuple of str
        The law's discrete states per joint (``("v",)`` for ``super_twisting_discrete``),
        updated at each control sample; such a law is ``law(..., f, b, z, zd, ts) -> (u, s,
        dz, zn)`` on each joint (:func:`ffntsm_cli.engine.steps.point`).
    zd0 : ndarray, shape (n, nzd)
        Row ``i``: joint ``i``'s discrete state at the first sample
        (:meth:`Controller.initial_discrete_state`).
    """

    label: str
    law: object
    params: np.ndarray
    controllers: tuple
    state_names: tuple = ()
    z0: np.ndarray | None = None
    discrete_names: tuple = ()
    zd0: np.ndarray | None = None

    @property
    def dof(self) -> int:
        """Number of joints."""
        return self.params.shape[0]

    @property
    def nz(self) -> int:
        """Number of controller states per joint (0 for a stateless law)."""
        return len(self.state_names)

    @property
    def nzd(self) -> int:
        """Number of discrete controller states per joint (0 without)."""
        return len(self.discrete_names)


def joint_controllers(config: dict, joints: tuple[str, ...]) -> VectorLaw:
    """A controller entry with per-joint gains, as one scalar controller per joint.

    Parameters
    ----------
    config : dict
        A controller entry (``type``, ``label``, gains...). Each numeric gain is a number
        (every joint) or a list of ``len(joints)`` numbers (one per joint); a setting that
        chooses the law (``switching``, ``derivative_term``...) stays one value.
    joints : tuple of str
        The plant's joint names.

    Returns
    -------
    VectorLaw

    Raises
    ------
    ConfigError
        A list of the wrong length or of non-numbers, a gain out of its range (the message
        names the field, the joint's index and name), an unknown controller, or one without a
        pure law.
    """
    config = dict(config)
    name = config.get("type")
    if name not in registry.plugins(registry.CONTROLLERS):
        raise ConfigError(f"controllers.type: unknown controller {name!r}")
    n = len(joints)
    where = "controllers"
    for key, value in config.items():
        if isinstance(value, (list, tuple)):
            if len(value) != n:
                raise ConfigError(
                    f"{where}.{key}: a list of {len(value)} for the {n} joints "
                    f"{', '.join(joints)}: give one number, or one per joint")
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                raise ConfigError(f"{where}.{key}: a list must hold numbers (one per joint); "
                                  "a setting that chooses the law takes one value")
    model = registry.config_model(registry.CONTROLLERS, name)
    per_joint = []
    for i, joint in enumerate(joints):
        entry = {k: (v[i] if isinstance(v, (list, tuple)) else v) for k, v in config.items()}
        try:
            params = model.model_validate(entry)
        except ValidationError as exc:
            err = exc.errors()[0]
            field = ".".join(str(x) for x in err["loc"])
            index = f"[{i}]" if isinstance(config.get(field), (list, tuple)) else ""
            raise ConfigError(f"{where}.{field}{index} ({joint}): {err['msg']}") from None
        per_joint.append(registry.create(registry.CONTROLLERS, params))
    first = per_joint[0]
    kernels = [c.kernel() for c in per_joint]
    if kernels[0] is None:
        raise ConfigError(f"{where}.type: {name} has no pure law; n joints need one")
    rows = np.array([k.params for k in kernels], dtype=np.float64)
    names = tuple(first.state_names)
    z0 = np.array([c.initial_state() if names else [] for c in per_joint],
                  dtype=np.float64).reshape(n, len(names))
    dnames = tuple(first.discrete_state_names)
    zd0 = np.array([c.initial_discrete_state() if dnames else [] for c in per_joint],
                   dtype=np.float64).reshape(n, len(dnames))
    return VectorLaw(first.label, kernels[0].law, rows, tuple(per_joint), names, z0, dnames,
                     zd0)


def joint_brackets(vlaw: VectorLaw, t, q, dq, r, dr, ddr, F, z=None, zd=None, ts=0.0):
    """Each joint's scalar law with ``f = F_i``, ``b = 1``: ``v_i = -[F_i - q''_di +
    bracket_i]`` and the surfaces ``s_i`` (and, for a stateful law, the derivatives ``dz`` of
    each joint's controller state).

    Parameters
    ----------
    vlaw : VectorLaw
    t : float
        Time, s.
    q, dq : ndarray, shape (N, n)
        Joint positions and rates.
    r, dr, ddr : sequence of n floats
        The references ``q_di`` and their derivatives at ``t``.
    F : ndarray, shape (N, n)
        The drift the law knows.
    z : ndarray, shape (N, n, nz), optional
        The controller states (a stateful law only): joint ``i``'s law gets the tuple
        ``(z[:, i, 0], ..., z[:, i, nz - 1])``, as the one-joint engine passes ``z``.
    zd : ndarray, shape (N, n, nzd), optional
        The discrete states at this sample (a law with discrete states only, with ``z``, of
        shape ``(N, n, 0)`` when it has no continuous ones), and ``ts`` the control period:
        joint ``i``'s law gets ``(z_i, zd_i, ts)`` as the one-joint engine passes them.

    Returns
    -------
    v, s : ndarray, shape (N, n)
    dz : ndarray, shape (N, n, nz)
        Only when ``z`` is given: each joint's ``dz`` from its law.
    zn : ndarray, shape (N, n, nzd)
        Only when ``zd`` is given: each joint's discrete state of the next sample.
    """
    N, n = q.shape
    v, s = np.empty((N, n)), np.empty((N, n))
    dz = None if z is None else np.empty(z.shape)
    zn = None if zd is None else np.empty(zd.shape)
    for i in range(n):
        x1, x2 = q[:, i], dq[:, i]
        args = (vlaw.params[i], t, x1, x2, x1 - r[i], x2 - dr[i], r[i], dr[i], ddr[i],
                F[:, i], 1.0)
        if z is None:
            ui, si = vlaw.law(*args)
        else:
            zi = tuple(z[:, i, c] for c in range(z.shape[2]))
            if zd is None:
                ui, si, dzi = vlaw.law(*args, zi)
            else:
                ui, si, dzi, zni = vlaw.law(*args, zi, tuple(zd[:, i, c]
                                                             for c in range(zd.shape[2])), ts)
                for c in range(zd.shape[2]):
                    zn[:, i, c] = zni[c]
            for c in range(z.shape[2]):
                dz[:, i, c] = dzi[c]
        v[:, i], s[:, i] = ui, si
    if z is None:
        return v, s
    return (v, s, dz) if zd is None else (v, s, dz, zn)


def solve(B, v):
    """``u`` with ``B u = v`` on a batch, by Gaussian elimination with partial pivoting.

    Written out (not LAPACK) so that a diagonal ``B`` gives ``u_i = v_i / B_ii`` exactly (the
    eliminations subtract ``0 * x``; the back substitution divides, as the scalar law does).

    Parameters
    ----------
    B : ndarray, shape (N, n, n)
    v : ndarray, shape (N, n)

    Returns
    -------
    u : ndarray, shape (N, n)
    pivot : ndarray, shape (N,)
        The smallest ``|pivot|`` of the elimination (``|b|`` for n = 1): 0 for a singular
        ``B``, NaN for a non-finite one.
    det : ndarray, shape (N,)
        ``det B``.
    """
    with np.errstate(all="ignore"):  # a singular B is reported by the pivot
        return _solve(np.array(B, dtype=float), np.array(v, dtype=float))


def _solve(A, x):
    N, n = x.shape
    rows = np.arange(N)
    sign = np.ones(N)
    for k in range(n - 1):
        p = k + np.argmax(np.abs(A[:, k:, k]), axis=1)
        swap = p != k
        if swap.any():
            sign = np.where(swap, -sign, sign)
            top, low = A[rows, k].copy(), A[rows, p].copy()
            A[rows, k], A[rows, p] = low, top
            top, low = x[rows, k].copy(), x[rows, p].copy()
            x[rows, k], x[rows, p] = low, top
        for i in range(k + 1, n):
            m = A[:, i, k] / A[:, k, k]
            A[:, i, k:] = A[:, i, k:] - m[:, None] * A[:, k, k:]
            x[:, i] = x[:, i] - m * x[:, k]
    u = np.empty((N, n))
    for k in range(n - 1, -1, -1):
        acc = x[:, k]
        for j in range(k + 1, n):
            acc = acc - A[:, k, j] * u[:, j]
        u[:, k] = acc / A[:, k, k]
    diag = np.abs(A[:, range(n), range(n)])
    pivot = np.where(np.isfinite(diag).all(axis=1), diag.min(axis=1), np.nan)
    return u, pivot, sign * np.prod(A[:, range(n), range(n)], axis=1)


def vector_control(vlaw: VectorLaw, t, q, dq, r, dr, ddr, F, B, z=None, zd=None, ts=0.0):
    """Eq. (33) in vector form: ``u = -B^-1 [F - q''_d + bracket]``.

    Parameters
    ----------
    vlaw : VectorLaw
    t, q, dq, r, dr, ddr, F, z, zd, ts
        As :func:`joint_brackets`.
    B : ndarray, shape (N, n, n)
        The input gain the law knows.

    Returns
    -------
    u, s : ndarray, shape (N, n)
        Inputs and surfaces.
    pivot, det : ndarray, shape (N,)
        :func:`solve`'s smallest pivot and ``det B``.
    dz : ndarray, shape (N, n, nz)
        Only when ``z`` is given (:func:`joint_brackets`).
    zn : ndarray, shape (N, n, nzd)
        Only when ``zd`` is given (:func:`joint_brackets`).
    """
    if z is None:
        v, s = joint_brackets(vlaw, t, q, dq, r, dr, ddr, F)
        u, pivot, det = solve(B, v)
        return u, s, pivot, det
    v, s, *more = joint_brackets(vlaw, t, q, dq, r, dr, ddr, F, z, zd, ts)
    u, pivot, det = solve(B, v)
    return (u, s, pivot, det, *more)


def control_with_states(vlaw: VectorLaw, t, q, dq, r, dr, ddr, F, B, z=None, zd=None,
                        ts=0.0):
    """:func:`vector_control` for any law, stateless or not: ``(u, s, pivot, det, dz, zn)``,
    ``dz`` None for a law without continuous states and ``zn`` None without discrete ones
    (a law with discrete states only gets an empty ``z``, as the one-joint engine passes it)."""
    if vlaw.nzd:
        zc = z if vlaw.nz else np.zeros((*q.shape, 0))
        u, s, pivot, det, dz, zn = vector_control(vlaw, t, q, dq, r, dr, ddr, F, B, zc, zd, ts)
        return u, s, pivot, det, (dz if vlaw.nz else None), zn
    if vlaw.nz:
        return (*vector_control(vlaw, t, q, dq, r, dr, ddr, F, B, z), None)
    return (*vector_control(vlaw, t, q, dq, r, dr, ddr, F, B), None, None)
