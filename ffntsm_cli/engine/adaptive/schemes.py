"""The embedded schemes of the adaptive integrator: one step of each trajectory of a batch.

* Dormand-Prince 5(4) (``ode45``, scipy's ``RK45``): local extrapolation, first-same-as-last,
  quartic dense output.
* ROS3, an L-stable Rosenbrock method of order 3(2) with a forward-difference Jacobian, for the
  stiff stretches (Zuo's law near ``|e1| ~ 1e3`` has ``h |lambda| ~ 1e11``). ``method = "auto"``
  moves a trajectory between the two with DOPRI5's stiffness test
  (:func:`ffntsm_cli.engine.adaptive.stepper._switch`).

Both return ``(y_new, f_new, err, q, h_lambda)``: the local error estimate, the coefficients of
the dense output (:func:`_dense`) and an estimate of ``h |lambda|`` for the stiffness test.
"""

from __future__ import annotations

import numpy as np

# Dormand-Prince 5(4): nodes, stage matrix, 5th-order weights, error weights (y5 - y4, with the
# FSAL stage) and the quartic dense-output matrix (Hairer, Norsett and Wanner; scipy's RK45).
C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
A = [np.array(r) for r in (
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
)]
B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933,
     87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408,
     701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])

# ROS3: L-stable Rosenbrock method of order 3 with an embedded order-2 estimate, 3 stages and 2
# function evaluations (Sandu et al., Atmos. Environ. 31 (1997); Hairer and Wanner, Solving ODEs
# II, Sec. IV.7). Stage 3 reuses stage 2's evaluation (A31 = 1, A32 = 0, alpha3 = alpha2).
ROS_A21 = 1.0
ROS_C = np.array([-1.0156171083877702091975600115545, 4.0759956452537699824805835358067,
                  9.2076794298330791242156818474003])
ROS_M = np.array([1.0, 6.1697947043828245592553615689730, -0.42772256543218573326238373806514])
ROS_E = np.array([0.5, -2.9079558716805469821718236208017, 0.22354069897811569627360909276199])
ROS_ALPHA = np.array([0.0, 0.43586652150845899941601945119356,
                      0.43586652150845899941601945119356])
ROS_GAMMA = np.array([0.43586652150845899941601945119356, 0.24291996454816804366592249683314,
                      2.1851380027664058511513169485832])
#: Relative increment of the forward-difference Jacobian.
_FD = 1.4901161193847656e-08


def _combine(weights, k):
    """``sum_j weights[j] k[j]`` over the leading axis (shape ``(m, n)``)."""
    return np.tensordot(weights, k[: len(weights)], axes=(0, 0))


def _size(y):
    """The size of each state: the largest ``|component|`` (shape ``(n,)``)."""
    return np.max(np.abs(y), axis=0)


def _norm(v, scale):
    """``max_i |v_i| / scale`` per trajectory (``scale`` of shape ``(n,)``)."""
    return _size(v) / scale


def _dense(y, h, q, theta):
    """Dense output ``y + h sum_j q[j] theta^(j+1)`` at fractions ``theta`` of each step."""
    powers = np.stack([theta, theta**2, theta**3, theta**4])  # (4, n)
    return y + h * np.einsum("jmn,jn->mn", q, powers)


def _rate(loop, t, y, u):
    out = np.empty_like(y)
    loop.rate(t, y, out, u)
    return out


def _dp5(loop, t, y, f, h, t_new, u):
    """One Dormand-Prince 5(4) step of each trajectory.

    Returns ``(y_new, f_new, err, q, h_lambda)``: the local error estimate ``y5 - y4``, the
    quartic dense-output coefficients and Hairer's estimate of ``h |lambda|`` (DOPRI5's
    stiffness test: ``h |k7 - k6| / |y7 - y6|``, both stages at ``t + h``).
    """
    k = np.empty((7, *y.shape))
    k[0] = f
    for i in range(1, 6):
        stage = y + h * _combine(A[i], k)
        loop.rate(t + C[i] * h, stage, k[i], u)
    y_new = y + h * _combine(B, k)
    loop.rate(t_new, y_new, k[6], u)
    err = h * _combine(E, k)
    q = np.tensordot(P.T, k, axes=(1, 0))
    num, den = _size(k[6] - k[5]), _size(y_new - stage)
    h_lambda = np.where(den > 0, h * num / np.where(den > 0, den, 1.0), 0.0)
    h_lambda = np.where(np.isnan(h_lambda), np.inf, h_lambda)
    return y_new, k[6], err, q, h_lambda


def _jacobian(loop, t, y, f, h, u):
    """Forward-difference Jacobian ``df/dy`` (shape ``(m, m, n)``) and ``df/dt``."""
    m = y.shape[0]
    jac = np.empty((m, m, y.shape[1]))
    for j in range(m):
        d = _FD * np.maximum(np.abs(y[j]), _FD)
        yp = y.copy()
        yp[j] += d
        jac[:, j] = (_rate(loop, t, yp, u) - f) / d
    dt = _FD * np.maximum(np.abs(t), h)
    return jac, (_rate(loop, t + dt, y, u) - f) / dt


def _dense_solver(g, jac):
    """``r -> (g I - J)^-1 r`` and the spectral radius of ``J`` (shape ``(m, m, N)``, ``m > 2``:
    the states of an n-joint plant). A trajectory whose matrix is not finite or singular gets
    NaN (its step is rejected) and an infinite radius."""
    m = jac.shape[0]
    mats = np.moveaxis(g * np.eye(m)[:, :, None] - jac, 2, 0)  # (N, m, m)
    with np.errstate(all="ignore"):
        good = np.isfinite(mats).all(axis=(1, 2))
        good &= np.abs(np.linalg.det(np.where(good[:, None, None], mats, np.eye(m)))) > 0
        safe = np.where(good[:, None, None], mats, np.eye(m))
        inv = np.linalg.inv(safe)
        inv[~good] = np.nan
        eig = np.linalg.eigvals(np.where(good[:, None, None], np.moveaxis(jac, 2, 0), 0.0))
    radius = np.where(good, np.abs(eig).max(axis=1), np.inf)

    def solve(r):
        return np.einsum("nij,jn->in", inv, r)

    return solve, radius


def _ros3(loop, t, y, f, h, t_new, u):
    """One step of the L-stable Rosenbrock method ROS3 of each trajectory.

    ``(I/(h g1) - J) K_i = F(t + a_i h, y + sum_j A_ij K_j) + sum_j (C_ij/h) K_j + g_i h f_t``,
    ``y_new = y + sum M_i K_i``, error ``sum E_i K_i``. Returns ``(y_new, f_new, err, q,
    h_lambda)`` with the cubic Hermite dense output and ``h`` times the spectral radius of
    ``J``.
    """
    jac, ft = _jacobian(loop, t, y, f, h, u)
    g = 1.0 / (h * ROS_GAMMA[0])
    if y.shape[0] == 1:
        piv = g - jac[0, 0]

        def solve(r):
            return r / piv

        radius = np.abs(jac[0, 0])
    elif y.shape[0] > 2:
        solve, radius = _dense_solver(g, jac)
    else:
        a, b, c, d = g - jac[0, 0], -jac[0, 1], -jac[1, 0], g - jac[1, 1]
        det = a * d - b * c

        def solve(r):
            return np.stack([(d * r[0] - b * r[1]) / det, (a * r[1] - c * r[0]) / det])

        tr = jac[0, 0] + jac[1, 1]
        dj = jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]
        root = np.sqrt((0.25 * tr * tr - dj).astype(complex))
        radius = np.maximum(np.abs(0.5 * tr + root), np.abs(0.5 * tr - root))
    k1 = solve(f + ROS_GAMMA[0] * h * ft)
    f2 = _rate(loop, t + ROS_ALPHA[1] * h, y + ROS_A21 * k1, u)
    k2 = solve(f2 + (ROS_C[0] / h) * k1 + ROS_GAMMA[1] * h * ft)
    k3 = solve(f2 + (ROS_C[1] * k1 + ROS_C[2] * k2) / h + ROS_GAMMA[2] * h * ft)
    y_new = y + ROS_M[0] * k1 + ROS_M[1] * k2 + ROS_M[2] * k3
    err = ROS_E[0] * k1 + ROS_E[1] * k2 + ROS_E[2] * k3
    f_new = _rate(loop, t_new, y_new, u)
    slope = (y_new - y) / h
    q = np.stack([f, 3 * slope - 2 * f - f_new, f + f_new - 2 * slope, np.zeros_like(f)])
    return y_new, f_new, err, q, h * radius
