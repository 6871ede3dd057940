"""Error-controlled adaptive integration of the closed loop, every trajectory of a batch with
its own step size.

Schemes
-------
* Dormand-Prince 5(4) (``ode45``, scipy's ``RK45``): local extrapolation, first-same-as-last,
  quartic dense output, step control ``h <- h min(10, max(0.2, 0.9 err^(-1/5)))``.
* ROS3, an L-stable Rosenbrock method of order 3(2) with a forward-difference Jacobian, for the
  stiff stretches (Zuo's law near ``|e1| ~ 1e3`` has ``h |lambda| ~ 1e11``). ``method = "auto"``
  moves a trajectory between the two with DOPRI5's stiffness test (:func:`_switch`).

The error of a step is ``max_i |err_i| / (atol + rtol max(|y_old|, |y_new|)_inf)``: one scale
per state (the size of the state), so that a velocity crossing zero in a transient of size
``|x| ~ 1e4`` is not asked for an absolute accuracy of ``atol``. Steps are accepted or rejected
trajectory by trajectory (boolean masks), finished trajectories leave the working arrays.

Sliding motion
--------------
The laws switch with ``sign(s)`` (Polyakov, Zuo) or a ``tanh`` much steeper than the
tolerance resolves (Li's ``tanh(250 s)`` at ``|x| ~ 1e5``). A solver that evaluates them at
every stage chatters across ``s = 0`` with steps of about ``rtol |x| / gain``: tens of
thousands of steps per trajectory, and a settling time biased by the chattering (about
``1e-3`` s at ``rtol = 1e-4``). The closed loop's solution there is Filippov's: the sliding
motion on ``s = 0`` (Utkin's equivalent control), which :meth:`ClosedLoop.sliding_rate` gives
from the surface alone (``e2' = -(s_e1/s_e2) e2``). A trajectory that chatters, and where the
law points towards the surface from both sides (checked by evaluating it a few tolerances
either side, :meth:`ClosedLoop.attracts`), follows that motion and is projected back onto the
surface after every step; it leaves as soon as the check fails (a boundary layer the tolerance
resolves, or a gain that no longer dominates the disturbance). The check uses the law, the
plant and the disturbance; the motion only the surface. ``sliding=False`` turns this off.

Control updates
---------------
The law is evaluated at every stage (``control_update = "continuous"``), or computed at the
sample instants ``k dt`` and held over ``[k dt, (k+1) dt)`` (``"sampled"``: steps stop at every
sample instant, the rate is smooth between them, and there is no sliding motion).

Faults
------
Each stops only its trajectory, with a reason (:data:`FAILURES`):

* a stage that is not finite (an unstable trial step) makes the step rejected, never accepted;
* an accepted state that is not finite, beyond :data:`ffntsm_cli.simulate.BLOWUP`, outside the
  plant's valid region or where ``|b| < B_MIN`` ends the trajectory;
* a step below ``1e-14 max(1, |t|)`` (step-size underflow: "unstable or non-finite step") or
  more than ``max_steps`` attempts ends the trajectory.

Entry points
------------
:func:`simulate_adaptive` is the engine's ``integrator: adaptive``: the record is on the
uniform grid ``k dt record_every`` (dense output), so the metrics, which assume uniform
samples, apply unchanged; on the sliding motion the recorded ``u`` is the equivalent control.
Any fault raises :class:`~ffntsm_cli.errors.SimulationError`. :func:`settling_batch` is what the
fixed-time evidence uses: no record, a terminal event at the first entry into a band around the
origin of the tracking error (:class:`Band`, located on the dense output between steps), and a
status per trajectory instead of an exception.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ffntsm_cli.controllers.base import ControlInput
from ffntsm_cli.errors import FfntsmError, SimulationError
from ffntsm_cli.simulate import B_MIN, BLOWUP, RECORDED, Trajectory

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
#: Chattering: a decaying count of the sign changes of ``s`` at accepted steps (each step
#: multiplies it by ``CHATTER_DECAY``) reaching ``CHATTER`` starts the sliding check.
CHATTER, CHATTER_DECAY = 2.0, 0.8
#: Relative increment of the forward-difference Jacobian.
_FD = 1.4901161193847656e-08
#: DOPRI5's stiffness test: ``SWITCH`` explicit steps with ``h |lambda| > STIFF``, not
#: interrupted by ``CALM`` steps without, move a trajectory to ROS3; ``h rho(J) < NONSTIFF`` on
#: Rosenbrock steps moves it back by the same rule.
STIFF, NONSTIFF, SWITCH, CALM = 3.25, 1.0, 15, 6
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
#: A step below ``UNDERFLOW * max(1, |t|)`` is a step-size underflow.
UNDERFLOW = 1e-14
#: Default budget of step attempts per trajectory.
MAX_STEPS = 1_000_000
#: Sub-step points at which the dense output is probed for a band entry inside a step.
_PROBES = np.array([0.25, 0.5, 0.75, 1.0])
_BISECTIONS = 48

#: Per-trajectory outcomes: ``settled`` (entered the band), ``horizon`` (reached the end of the
#: horizon without entering it, or without a band) and the failures.
SETTLED, HORIZON = "settled", "horizon"
FAILURES = {
    "nonfinite": "state became NaN/Inf",
    "input": "non-finite control input (NaN/Inf) at a sample instant",
    "blowup": f"state blew up (|x| > {BLOWUP:g})",
    "region": "state left the valid region",
    "gain": f"input gain b vanished (|b| < {B_MIN:g})",
    "underflow": "unstable or non-finite step: step-size underflow",
    "budget": "step budget exhausted",
}


@dataclass(frozen=True)
class Band:
    """The settling band around the origin of the tracking error.

    Attributes
    ----------
    threshold : float
        Band on ``|e1|``.
    threshold2 : float or None
        Band on ``|e2|`` (second-order plants; a first-order plant has no ``e2`` state);
        ``None`` ignores ``e2``.
    """

    threshold: float
    threshold2: float | None = None

    def ratio(self, e1, e2):
        """``max(|e1|/threshold, |e2|/threshold2)``: at most 1 inside the band."""
        r = np.abs(e1) / self.threshold
        if self.threshold2 is not None and e2 is not None:
            r = np.maximum(r, np.abs(e2) / self.threshold2)
        return r

    def inside(self, e1, e2):
        """Boolean mask of the states inside the band."""
        return self.ratio(e1, e2) <= 1.0


@dataclass
class BatchResult:
    """Outcome of each trajectory of a batch (arrays of length ``N``).

    Attributes
    ----------
    status : ndarray of str
        ``"settled"``, ``"horizon"`` or a key of :data:`FAILURES`.
    reason : list of str
        ``""`` or the failure's text, with the time.
    t_settle : ndarray
        Instant of the first entry into the band (interpolated), NaN when none.
    t_end : ndarray
        Where the integration of the trajectory stopped.
    x_end : ndarray, shape (N, 2)
        State there (``(x1, x1')`` for a first-order plant).
    steps, rejected : ndarray of int
        Accepted and rejected steps.
    sliding_steps : ndarray of int
        Accepted steps taken on the sliding motion.
    closest : ndarray
        Smallest :meth:`Band.ratio` over the accepted states (how near the band a trajectory
        came; ``<= 1`` once settled), NaN without a band.
    """

    status: np.ndarray
    reason: list
    t_settle: np.ndarray
    t_end: np.ndarray
    x_end: np.ndarray
    steps: np.ndarray
    rejected: np.ndarray
    sliding_steps: np.ndarray
    closest: np.ndarray

    @property
    def failed(self) -> np.ndarray:
        """Mask of the trajectories that failed."""
        return ~np.isin(self.status, (SETTLED, HORIZON))


class ClosedLoop:
    """The closed loop of a plant and a controller, as a batch right-hand side.

    The state is an array of shape ``(m, N)``: ``(x1, x2)`` for a plant of the form (3), ``(x1,)``
    for a first-order plant (``plant.first_order``; :mod:`ffntsm_cli.simulate` explains what the
    controller and the disturbance see as ``x2`` there). Times are arrays of shape ``(N,)``.
    """

    def __init__(self, plant, controller, reference, disturbance):
        self.plant, self.controller = plant, controller
        self.reference, self.disturbance = reference, disturbance
        self.first_order = bool(getattr(plant, "first_order", False))
        self.m = 1 if self.first_order else 2

    def _inputs(self, t, y):
        r, dr, ddr = self.reference(t)
        if self.first_order:
            x1 = y[0]
            f, b = self.plant.rate(t, x1)
            x2 = f
        else:
            x1, x2 = y[0], y[1]
            f, b = self.plant.fb(x1, x2)
        return ControlInput(t, x1, x2, x1 - r, x2 - dr, r, dr, ddr, f, b)

    def law(self, t, y):
        """``(u, s, ControlInput)`` at states ``y``."""
        c = self._inputs(t, y)
        u, s = self.controller.control(c)
        return np.broadcast_to(u, c.x1.shape), s, c

    def rate(self, t, y, out, u=None):
        """Write ``y'`` into ``out`` (shape ``(m, N)``); ``u`` held, or the law when None."""
        c = self._inputs(t, y)
        if u is None:
            u = self.controller.control(c)[0]
        acc = c.f + c.b * u + self.disturbance(t, c.x1, c.x2)
        if self.first_order:
            out[0] = acc
        else:
            out[0] = c.x2
            out[1] = acc

    def observe(self, t, y, u=None):
        """Recorded signals ``x1, x2, e1, e2, s, u`` (``u`` held, or from the law)."""
        u_law, s, c = self.law(t, y)
        u = u_law if u is None else u
        if self.first_order:
            x2 = c.f + c.b * u + self.disturbance(t, c.x1, c.x2)
            return {"x1": c.x1, "x2": x2, "e1": c.e1, "e2": x2 - c.dx1d, "s": s, "u": u}
        return {"x1": c.x1, "x2": c.x2, "e1": c.e1, "e2": c.e2, "s": s, "u": u}

    # -- the sliding motion on s(e1, e2) = 0 (Filippov; second-order plants only) -------------

    @property
    def can_slide(self) -> bool:
        """True when the controller exposes its surface ``s(e1, e2)`` (second-order plants)."""
        if self.first_order:
            return False
        try:
            self.controller.surface(np.zeros(1), np.zeros(1))
        except (AttributeError, NotImplementedError):
            return False
        return True

    def surface(self, t, y):
        """``s(e1, e2)`` at states ``y``."""
        e1, e2 = self.errors(t, y)
        return np.broadcast_to(self.controller.surface(e1, e2), e1.shape)

    def _gradient(self, e1, e2):
        """Central-difference ``(ds/de1, ds/de2)``."""
        s = self.controller.surface
        d1 = _FD * np.maximum(np.abs(e1), _FD)
        d2 = _FD * np.maximum(np.abs(e2), _FD)
        return ((s(e1 + d1, e2) - s(e1 - d1, e2)) / (2 * d1),
                (s(e1, e2 + d2) - s(e1, e2 - d2)) / (2 * d2))

    def sliding_rate(self, t, y, out, u=None):
        """The sliding motion: ``e1' = e2``, ``e2' = -(s_e1/s_e2) e2`` (so that ``s' = 0``).

        This is the Filippov solution on the surface (Utkin's equivalent control): it does not
        depend on ``f``, ``b``, ``d`` or the switching gain, which only decide whether the
        surface attracts (:meth:`attracts`). ``u`` is unused.
        """
        r, dr, ddr = self.reference(t)
        e2 = y[1] - dr
        g1, g2 = self._gradient(y[0] - r, e2)
        out[0] = y[1]
        out[1] = ddr - np.where(e2 == 0.0, 0.0, g1 / g2 * e2)

    def resting_rate(self, t, y, out, u=None):
        """At the origin of the error (where the sliding motion ends): ``e1' = e2' = 0``."""
        _, dr, ddr = self.reference(t)
        out[0] = dr
        out[1] = ddr

    def origin(self, t):
        """The states with zero tracking error at times ``t``."""
        r, dr, _ = self.reference(t)
        return np.stack(np.broadcast_arrays(np.asarray(r, dtype=float),
                                            np.asarray(dr, dtype=float)))

    def project(self, t, y):
        """``y`` moved along ``x2`` onto ``s = 0`` (three Newton steps)."""
        r, dr, _ = self.reference(t)
        e1, e2 = y[0] - r, y[1] - dr
        for _ in range(3):
            e2 = e2 - self.controller.surface(e1, e2) / self._gradient(e1, e2)[1]
        return np.stack([y[0], e2 + dr])

    def attracts(self, t, y, delta):
        """Filippov's sliding condition at states on the surface, checked on both sides.

        The law is evaluated at ``x2 +- delta`` (``delta`` per trajectory, a few local error
        tolerances: a boundary layer thinner than that is a discontinuity to the solver); the
        surface attracts when ``s' < 0`` on the ``s > 0`` side and ``s' > 0`` on the other.
        """
        r, dr, ddr = self.reference(t)
        ok = np.ones(y.shape[1], dtype=bool)
        g1, g2 = self._gradient(y[0] - r, y[1] - dr)
        ok &= np.isfinite(g1) & np.isfinite(g2) & (g2 > 0)
        for side in (1.0, -1.0):
            ys = np.stack([y[0], y[1] + side * delta])
            fs = np.empty_like(ys)
            self.rate(t, ys, fs)
            sdot = g1 * (ys[1] - dr) + g2 * (fs[1] - ddr)
            ok &= side * sdot < 0
        return ok

    def equivalent_input(self, t, y):
        """The input that keeps the state on the surface: ``(x2'_sliding - f - d) / b``."""
        out = np.empty_like(y)
        self.sliding_rate(t, y, out)
        f, b = self.plant.fb(y[0], y[1])
        return (out[1] - f - self.disturbance(t, y[0], y[1])) / b

    def errors(self, t, y):
        """Tracking errors ``(e1, e2)`` (``e2`` is None for a first-order plant)."""
        r, dr, _ = self.reference(t)
        return y[0] - r, (None if self.first_order else y[1] - dr)

    def fault(self, y, t=None):
        """Per trajectory, the key of :data:`FAILURES` for a faulty accepted state, else ''."""
        x1 = y[0]
        x2 = x1 if self.first_order else y[1]
        code = np.full(x1.shape, "", dtype=object)
        finite = np.isfinite(y).all(axis=0)
        code[~finite] = "nonfinite"
        big = finite & (np.abs(y) > BLOWUP).any(axis=0)
        code[big] = "blowup"
        rest = code == ""
        if rest.any():
            valid = np.asarray(self.plant.valid(x1, x2), dtype=bool)
            code[rest & ~valid] = "region"
        rest = code == ""
        if rest.any() and not self.first_order:
            _, b = self.plant.fb(x1, x2)
            code[rest & (np.abs(b) < B_MIN)] = "gain"
        elif rest.any():
            _, b = self.plant.rate(t, x1)
            code[rest & (np.abs(b) < B_MIN)] = "gain"
        return code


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


class _Active:
    """The working arrays of the trajectories still running (``idx`` into the batch)."""

    FIELDS = ("idx", "t", "h", "y", "f", "stiff", "count", "calm", "rej", "grid", "k", "u",
              "slide", "rest", "score", "sign")

    def __init__(self, **arrays):
        for name in self.FIELDS:
            setattr(self, name, arrays.get(name))

    @property
    def size(self) -> int:
        return self.idx.size

    def keep(self, mask):
        """Drop the trajectories where ``mask`` is False."""
        for name in self.FIELDS:
            v = getattr(self, name)
            if v is not None:
                setattr(self, name, v[..., mask])


def integrate(loop: ClosedLoop, y0, t_end: float, *, rtol: float = 1e-6, atol: float = 1e-9,
              max_step: float | None = None, band: Band | None = None,
              sample_dt: float | None = None, grid: tuple[float, int] | None = None,
              max_steps: int = MAX_STEPS, method: str = "auto", sliding: bool = True,
              first_step: float | None = None, progress=None):
    """Integrate a batch of trajectories with error control, each with its own step.

    Parameters
    ----------
    loop : ClosedLoop
        The right-hand side.
    y0 : ndarray, shape (m, N)
        Initial states.
    t_end : float
        Horizon, s.
    rtol, atol : float
        Relative and absolute tolerances, ``> 0``.
    max_step : float, optional
        Largest step, s.
    band : Band, optional
        Stop each trajectory at its first entry into the band (a terminal event located on the
        dense output: probed at four points of every step, then bisected).
    sample_dt : float, optional
        Hold the control over ``[k sample_dt, (k+1) sample_dt)`` (sampled-data); default: the
        law is evaluated at every stage.
    grid : (float, int), optional
        ``(spacing, count)``: record the signals of :data:`ffntsm_cli.simulate.RECORDED` at
        ``k spacing``, ``k = 0 .. count - 1`` (all inside the horizon), by dense output.
    max_steps : int
        Budget of step attempts per trajectory.
    method : {"auto", "dp5", "ros3"}
        ``auto`` starts every trajectory with Dormand-Prince 5(4) and moves it to ROS3 while
        DOPRI5's stiffness test fires (see the module docstring); the others force one method.
    sliding : bool
        Follow the sliding motion on ``s = 0`` once a trajectory chatters across the surface
        and Filippov's condition holds (module docstring); needs ``controller.surface`` and a
        second-order plant, and is off with ``sample_dt``.
    first_step : float, optional
        The first step (default: Hairer's estimate from the rate and its change).
    progress : callable, optional
        ``progress(fraction)`` now and then (the least advanced trajectory's time).

    Returns
    -------
    (BatchResult, dict or None)
        The outcome of each trajectory, and the record (arrays of shape ``(count, N)``; a
        trajectory's samples after its failure are NaN) when ``grid`` is given.
    """
    if method not in ("auto", "dp5", "ros3"):
        raise ValueError(f"unknown method {method!r}; use auto, dp5 or ros3")
    y0 = np.array(y0, dtype=float, ndmin=2)
    m, n = y0.shape
    out = _Outcome(loop, n, m)
    opt = _Options(t_end, rtol, atol, max_step, band, sample_dt, None, 0.0, 0, max_steps,
                   method, sliding and sample_dt is None and loop.can_slide)
    if grid is not None:
        opt.grid_dt, opt.n_grid = grid
        opt.record = {name: np.full((opt.n_grid, n), np.nan) for name in RECORDED[1:]}
        opt.record["t"] = np.arange(opt.n_grid) * opt.grid_dt
    record = opt.record
    with np.errstate(all="ignore"):
        t0 = np.zeros(n)
        u0 = None if sample_dt is None else np.array(loop.law(t0, y0)[0], dtype=float)
        w = _Active(idx=np.arange(n), t=t0, h=np.zeros(n), y=y0.copy(),
                    f=_rate(loop, t0, y0, u0), stiff=np.full(n, method == "ros3"),
                    count=np.zeros(n, dtype=np.int64), calm=np.zeros(n, dtype=np.int64),
                    rej=np.zeros(n, dtype=bool),
                    grid=np.zeros(n, dtype=np.int64), k=np.zeros(n, dtype=np.int64), u=u0,
                    slide=np.zeros(n, dtype=bool), rest=np.zeros(n, dtype=bool),
                    score=np.zeros(n), sign=np.zeros(n))
        # the initial state: a fault, an entry at t = 0, the first grid sample
        code = loop.fault(w.y, w.t)
        done = code != ""
        for key in set(code[done]):
            out.finish(w, code == key, key, w.t, w.y)
        if band is not None:
            out.approach(w.idx, band.ratio(*loop.errors(w.t, w.y)))
            inside = ~done & band.inside(*loop.errors(w.t, w.y))
            out.finish(w, inside, SETTLED, w.t, w.y, settle=True)
            done |= inside
        w.keep(~done)
        if record is not None and w.size:
            _store(record, 0, w.idx, loop.observe(w.t, w.y, w.u))
            w.grid[:] = 1
        w.h = (_initial_step(loop, w, rtol, atol, max_step, t_end) if first_step is None
               else np.full(w.size, float(first_step)))
        last_report = -1.0
        while w.size:
            _advance(loop, w, out, opt)
            if progress is not None and w.size:
                frac = float(w.t.min()) / t_end
                if frac - last_report >= 0.01:
                    progress(frac)
                    last_report = frac
    if progress is not None:
        progress(1.0)
    return out.result(), record


class _Outcome:
    """Per-trajectory results, filled in as trajectories finish."""

    def __init__(self, loop, n, m):
        self.loop, self.m = loop, m
        self.status = np.full(n, HORIZON, dtype=object)
        self.t_settle = np.full(n, np.nan)
        self.t_end = np.full(n, np.nan)
        self.x_end = np.full((2, n), np.nan)
        self.steps = np.zeros(n, dtype=np.int64)
        self.rejected = np.zeros(n, dtype=np.int64)
        self.sliding_steps = np.zeros(n, dtype=np.int64)
        self.closest = np.full(n, np.nan)

    def finish(self, w, mask, code, t_at, y_at, settle=False):
        """Record the end of the trajectories ``w.idx[mask]`` (``t_at``, ``y_at`` full-size)."""
        if not np.any(mask):
            return
        i = w.idx[mask]
        t_at, y_at = t_at[mask], y_at[:, mask]
        self.status[i] = code
        self.t_end[i] = t_at
        if self.m == 2:
            self.x_end[:, i] = y_at
        else:
            self.x_end[0, i] = y_at[0]
            self.x_end[1, i] = _rate(self.loop, t_at, y_at, None)[0]
        if settle:
            self.t_settle[i] = t_at
            self.closest[i] = np.fmin(self.closest[i], 1.0)

    def approach(self, idx, ratio):
        """Keep the smallest band ratio seen by each trajectory."""
        self.closest[idx] = np.fmin(self.closest[idx], ratio)

    def result(self) -> BatchResult:
        reason = [""] * self.status.size
        for i in np.flatnonzero(~np.isin(self.status, (SETTLED, HORIZON))):
            reason[i] = f"{FAILURES[self.status[i]]} at t = {self.t_end[i]:.6g} s"
        return BatchResult(status=self.status, reason=reason, t_settle=self.t_settle,
                           t_end=self.t_end, x_end=self.x_end.T.copy(), steps=self.steps,
                           rejected=self.rejected, sliding_steps=self.sliding_steps,
                           closest=self.closest)


@dataclass
class _Options:
    t_end: float
    rtol: float
    atol: float
    max_step: float | None
    band: Band | None
    sample_dt: float | None
    record: dict | None
    grid_dt: float
    n_grid: int
    max_steps: int
    method: str
    sliding: bool


class _Field:
    """A right-hand side other than the closed loop's own (the sliding motion)."""

    def __init__(self, rate):
        self.rate = rate


def _advance(loop, w, out, opt):
    """One step attempt of every running trajectory."""
    t_end, rtol, atol, max_step = opt.t_end, opt.rtol, opt.atol, opt.max_step
    band, sample_dt, record = opt.band, opt.sample_dt, opt.record
    rest = t_end - w.t
    h = w.h if max_step is None else np.minimum(w.h, max_step)
    h = np.where(rest <= 1.1 * h, rest, h)  # no sliver of a last step
    t_new = np.where(rest <= 1.1 * h, t_end, w.t + h)
    at_sample = None
    if sample_dt is not None:
        nxt = (w.k + 1) * sample_dt
        at_sample = nxt - w.t <= 1.1 * h
        h = np.where(at_sample, nxt - w.t, h)
        t_new = np.where(at_sample, nxt, t_new)
    y_new, f_new = np.empty_like(w.y), np.empty_like(w.y)
    err_vec, q = np.empty_like(w.y), np.empty((4, *w.y.shape))
    h_lambda = np.empty(w.size)
    groups = ((~w.slide & ~w.stiff, _dp5, loop), (~w.slide & w.stiff, _ros3, loop),
              (w.slide & ~w.rest, _dp5, _Field(loop.sliding_rate)),
              (w.rest, _dp5, _Field(loop.resting_rate)))
    for mask, kernel, field in groups:
        sel = np.flatnonzero(mask)
        if sel.size:
            u = None if w.u is None else w.u[sel]
            res = kernel(field, w.t[sel], w.y[:, sel], w.f[:, sel], h[sel], t_new[sel], u)
            y_new[:, sel], f_new[:, sel], err_vec[:, sel], q[:, :, sel], h_lambda[sel] = res
    scale = atol + rtol * np.maximum(_size(w.y), _size(y_new))
    err = _norm(err_vec, scale)
    ok = np.isfinite(err) & (err <= 1.0) & np.isfinite(f_new).all(axis=0)
    out.steps[w.idx[ok]] += 1
    out.rejected[w.idx[~ok]] += 1
    expo = np.where(w.stiff, -1.0 / 3.0, -1.0 / 5.0)
    factor = np.where(err == 0.0, MAX_FACTOR,
                      np.clip(SAFETY * err**expo, MIN_FACTOR, MAX_FACTOR))
    factor = np.where(np.isfinite(factor), factor, MIN_FACTOR)
    factor = np.where(ok & w.rej, np.minimum(factor, 1.0), factor)
    after_reject = ok & w.rej
    w.rej = ~ok
    # an accepted step cut short (horizon, sample instant) keeps the longer proposal
    w.h = np.where(ok & (h < w.h), np.maximum(h * factor, w.h), h * factor)
    done = np.zeros(w.size, dtype=bool)
    under = ~ok & (w.h < UNDERFLOW * np.maximum(1.0, np.abs(w.t)))
    out.finish(w, under, "underflow", w.t, w.y)
    done |= under
    over = ~done & (out.steps[w.idx] + out.rejected[w.idx] >= opt.max_steps)
    out.finish(w, over, "budget", w.t, w.y)
    done |= over
    acc = ok & ~done
    if acc.any():
        code = np.full(w.size, "", dtype=object)
        code[acc] = loop.fault(y_new[:, acc], t_new[acc])
        for key in set(code[code != ""]):
            out.finish(w, code == key, key, t_new, y_new)
        done |= code != ""
        acc &= code == ""
    if opt.sliding and acc.any():
        _sliding_modes(loop, w, acc, after_reject, t_new, y_new, f_new, rtol, atol)
        out.sliding_steps[w.idx[acc & w.slide]] += 1
    if record is not None and acc.any():
        _record_step(loop, record, w, acc, h, t_new, y_new, q, opt.grid_dt, opt.n_grid)
    if band is not None and acc.any():
        sel = np.flatnonzero(acc)
        out.approach(w.idx[sel], band.ratio(*loop.errors(t_new[sel], y_new[:, sel])))
        hit, t_hit, y_hit = _band_entry(loop, band, w, acc, h, t_new, y_new, q)
        out.finish(w, hit, SETTLED, t_hit, y_hit, settle=True)
        done |= hit
        acc &= ~hit
    end = acc & (t_new >= t_end)
    out.finish(w, end, HORIZON, t_new, y_new)
    done |= end
    acc &= ~end
    if opt.method == "auto":
        _switch(w, acc & ~w.slide, h_lambda)
    w.t = np.where(acc, t_new, w.t)
    w.y = np.where(acc, y_new, w.y)
    w.f = np.where(acc, f_new, w.f)
    if sample_dt is not None:
        new_u = acc & at_sample
        if new_u.any():
            sel = np.flatnonzero(new_u)
            w.k[sel] += 1
            w.u[sel] = loop.law(w.t[sel], w.y[:, sel])[0]
            w.f[:, sel] = _rate(loop, w.t[sel], w.y[:, sel], w.u[sel])
            bad = np.zeros(w.size, dtype=bool)
            bad[sel] = ~np.isfinite(w.u[sel])
            out.finish(w, bad, "input", w.t, w.y)
            done |= bad
    w.keep(~done)


def _sliding_modes(loop, w, acc, after_reject, t_new, y_new, f_new, rtol, atol):
    """Enter or leave the sliding motion at the accepted steps (``y_new``, ``f_new`` updated).

    A free trajectory chatters when ``s`` changed sign on about three recent steps (a decaying
    count, :data:`CHATTER`), or when a step had to be retried while the state lies within a few
    local error tolerances of the surface (the trial stages then straddle it). If Filippov's
    condition holds there, it is projected onto ``s = 0`` and follows
    :meth:`ClosedLoop.sliding_rate`. A sliding trajectory is projected back after every step and
    leaves the surface as soon as the condition fails. The sliding motion ends at the origin
    of the error in finite time (its ``e1`` cannot change sign on the way): a step across
    ``e1 = 0`` puts the trajectory at rest there (``e = 0`` from then on, the law holding it
    with the equivalent control) instead of stepping around a point where the motion is not
    Lipschitz.
    """
    rest = np.flatnonzero(acc & w.slide & ~w.rest)
    if rest.size:
        e1_old = loop.errors(w.t[rest], w.y[:, rest])[0]
        e1_new = loop.errors(t_new[rest], y_new[:, rest])[0]
        w.rest[rest[e1_old * e1_new <= 0.0]] = True
    still = np.flatnonzero(acc & w.rest)
    if still.size:
        y_new[:, still] = loop.origin(t_new[still])
        f_rest = np.empty((2, still.size))
        loop.resting_rate(t_new[still], y_new[:, still], f_rest)
        f_new[:, still] = f_rest
    free = acc & ~w.slide
    if free.any():
        sel = np.flatnonzero(free)
        s = loop.surface(t_new[sel], y_new[:, sel])
        sgn = np.sign(s)
        flip = (sgn * w.sign[sel]) < 0
        w.score[sel] = CHATTER_DECAY * w.score[sel] + flip
        w.sign[sel] = np.where(sgn != 0, sgn, w.sign[sel])
        chat = w.score[sel] >= CHATTER
        near = ~chat & after_reject[sel]
        if near.any():
            ys = y_new[:, sel[near]]
            g2 = loop._gradient(*loop.errors(t_new[sel[near]], ys))[1]
            near[near] = np.abs(s[near]) <= np.abs(g2) * _delta(ys, rtol, atol)
        cand = sel[chat | near]
        if cand.size:
            yp = loop.project(t_new[cand], y_new[:, cand])
            enter = loop.attracts(t_new[cand], yp, _delta(yp, rtol, atol))
            enter &= np.isfinite(yp).all(axis=0)
            go = cand[enter]
            y_new[:, go] = yp[:, enter]
            w.slide[go] = True
            w.score[cand] = 0.0
    on = np.flatnonzero(acc & w.slide & ~w.rest)
    if on.size:
        yp = loop.project(t_new[on], y_new[:, on])
        stay = np.isfinite(yp).all(axis=0) & loop.attracts(t_new[on], yp, _delta(yp, rtol, atol))
        y_new[:, on[stay]] = yp[:, stay]
        w.slide[on[~stay]] = False
        f_sl = np.empty((2, int(stay.sum())))
        loop.sliding_rate(t_new[on[stay]], y_new[:, on[stay]], f_sl)
        f_new[:, on[stay]] = f_sl
        left = on[~stay]
        if left.size:
            f_new[:, left] = _rate(loop, t_new[left], y_new[:, left], None)
    w.stiff[on] = False


def _delta(y, rtol, atol):
    """The side offset of the sliding check: a few local error tolerances."""
    return 10.0 * (atol + rtol * _size(y))


def _switch(w, acc, h_lambda):
    """Per trajectory, move between the explicit and the Rosenbrock method.

    DOPRI5's logic: an explicit step with ``h |lambda| > STIFF`` counts towards stiffness,
    :data:`CALM` accepted steps without one reset the count, and :data:`SWITCH` counted steps
    move the trajectory to ROS3. A Rosenbrock step whose ``h rho(J)`` is below ``NONSTIFF``
    counts the other way, with the same rules.
    """
    towards = acc & np.where(w.stiff, h_lambda < NONSTIFF, h_lambda > STIFF)
    w.count = np.where(towards, w.count + 1, w.count)
    w.calm = np.where(towards, 0, np.where(acc, w.calm + 1, w.calm))
    w.count = np.where(w.calm >= CALM, 0, w.count)
    flip = w.count >= SWITCH
    w.stiff = np.where(flip, ~w.stiff, w.stiff)
    w.count = np.where(flip, 0, w.count)
    w.calm = np.where(flip, 0, w.calm)


def _initial_step(loop, w, rtol, atol, max_step, t_end):
    """Hairer's starting step, per trajectory."""
    y, f = w.y, w.f
    scale = atol + rtol * _size(y)
    d0, d1 = _norm(y, scale), _norm(f, scale)
    h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.where(d1 > 0, d1, 1.0))
    h0 = np.minimum(h0, t_end)
    f1 = _rate(loop, w.t + h0, y + h0 * f, w.u)
    d2 = _norm(f1 - f, scale) / h0
    big = np.maximum(d1, d2)
    h1 = np.where(big <= 1e-15, np.maximum(1e-6, h0 * 1e-3),
                  (0.01 / np.where(big > 0, big, 1.0)) ** (1.0 / 5.0))
    h = np.minimum(100 * h0, h1)
    h = np.where(np.isfinite(h) & (h > 0), h, 1e-6)
    if max_step is not None:
        h = np.minimum(h, max_step)
    return np.minimum(h, t_end)


def _store(record, rows, cols, obs):
    for name, v in obs.items():
        record[name][rows, cols] = v


def _record_step(loop, record, w, acc, h, t_new, y_new, q, grid_dt, n_grid):
    """Record the grid samples that fall inside the accepted steps (dense output), all of a
    step's samples at once."""
    limit = t_new * (1 + 1e-13)
    last = np.floor(limit / grid_dt).astype(np.int64)
    last = np.where((last + 1) * grid_dt <= limit, last + 1, last)
    last = np.where(last * grid_dt > limit, last - 1, last)
    count = np.where(acc, np.clip(np.minimum(last, n_grid - 1) - w.grid + 1, 0, None), 0)
    total = int(count.sum())
    if total == 0:
        return
    sel = np.repeat(np.arange(w.size), count)
    first = np.cumsum(count) - count
    j = np.repeat(w.grid, count) + (np.arange(total) - np.repeat(first, count))
    tg = j * grid_dt
    theta = np.clip((tg - w.t[sel]) / h[sel], 0.0, 1.0)
    at_end = np.abs(tg - t_new[sel]) <= 1e-12 * np.maximum(1.0, tg)
    ys = np.where(at_end, y_new[:, sel], _dense(w.y[:, sel], h[sel], q[:, :, sel], theta))
    u = None if w.u is None else w.u[sel]
    obs = loop.observe(tg, ys, u)
    on = w.slide[sel]
    if on.any():
        # on the surface the input is the equivalent control (the switching's average)
        obs["u"] = np.where(on, loop.equivalent_input(tg, ys), obs["u"])
    if u is not None:
        # at a sample instant the recorded input is the one applied from it on
        obs["u"] = np.where(at_end, loop.law(tg, ys)[0], obs["u"])
    _store(record, j, w.idx[sel], obs)
    w.grid += count


def _band_entry(loop, band, w, acc, h, t_new, y_new, q):
    """First entry into the band inside each accepted step: probe the dense output, bisect.

    Returns full-size ``(hit, t_hit, y_hit)``.
    """
    hit = np.zeros(w.size, dtype=bool)
    t_hit = np.full(w.size, np.nan)
    y_hit = np.full(w.y.shape, np.nan)
    sel = np.flatnonzero(acc)
    lo = np.zeros(sel.size)
    hi = np.full(sel.size, np.nan)
    y0, hs, qs, t0 = w.y[:, sel], h[sel], q[:, :, sel], w.t[sel]
    for p in _PROBES:
        open_ = np.isnan(hi)
        if not open_.any():
            break
        theta = np.full(sel.size, p)
        ys = y_new[:, sel] if p == 1.0 else _dense(y0, hs, qs, theta)
        inside = open_ & band.inside(*loop.errors(t0 + p * hs, ys))
        hi[inside] = p
        lo[open_ & ~inside] = p
    found = ~np.isnan(hi)
    if not found.any():
        return hit, t_hit, y_hit
    sub = np.flatnonzero(found)
    lo, hi = lo[sub], hi[sub]
    y0, hs, qs, t0 = y0[:, sub], hs[sub], qs[:, :, sub], t0[sub]
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        inside = band.inside(*loop.errors(t0 + mid * hs, _dense(y0, hs, qs, mid)))
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    rows = sel[sub]
    hit[rows] = True
    t_hit[rows] = t0 + hi * hs
    y_hit[:, rows] = _dense(y0, hs, qs, hi)
    return hit, t_hit, y_hit


def _initial(plant, x0):
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.shape[1] != 2:
        raise ValueError(f"x0 must have shape (N, 2), got {x0.shape}")
    return x0[:, :1].T.copy() if getattr(plant, "first_order", False) else x0.T.copy()


def simulate_adaptive(plant, controller, reference, disturbance, x0, *, dt: float,
                      t_final: float, rtol: float = 1e-6, atol: float = 1e-9,
                      max_step: float | None = None, control_update: str = "continuous",
                      record_every: int = 1, progress=None, record: bool = True,
                      max_steps: int = MAX_STEPS, sliding: bool = True) -> Trajectory:
    """The engine's ``integrator: adaptive``: Dormand-Prince 5(4) with error control.

    Parameters
    ----------
    plant, controller, reference, disturbance, x0
        As :func:`ffntsm_cli.simulate.simulate` (``x0`` of shape ``(2,)`` or ``(N, 2)``; each
        trajectory of a batch gets its own steps).
    dt : float
        Spacing of the recorded grid (times ``record_every``) and, with ``control_update =
        "sampled"``, the sampling period of the control. It does not limit the steps.
    t_final : float
        Horizon, s (rounded to a whole number of ``dt``, as the fixed-step engine does).
    rtol, atol : float
        Tolerances of the local error (see the module docstring).
    max_step : float, optional
        Largest step, s.
    control_update : {"continuous", "sampled"}
        Evaluate the law at every stage, or hold it over each ``[k dt, (k+1) dt)``.
    record_every : int
        The record is on the grid ``k dt record_every`` (dense output), so the metrics'
        uniform-spacing assumption holds.
    progress : callable, optional
        ``progress(fraction)`` now and then.
    record : bool
        Must be True: the adaptive integrator always records (no summary mode).
    max_steps : int
        Budget of step attempts per trajectory.
    sliding : bool
        Follow the sliding motion on ``s = 0`` where the law chatters (module docstring).

    Returns
    -------
    Trajectory
        ``info`` holds the integrator, the tolerances and the accepted and rejected steps.

    Raises
    ------
    SimulationError
        At the earliest fault of the batch: NaN/Inf, blow-up, leaving the valid region, a
        vanishing ``b``, step-size underflow ("unstable or non-finite step") or an exhausted
        step budget.
    """
    if not record:
        raise FfntsmError("integrator 'adaptive' always records: record=False is not supported")
    y0 = _initial(plant, x0)
    label = controller.label
    n = int(round(t_final / dt))
    n_rec = n // record_every + 1
    loop = ClosedLoop(plant, controller, reference, disturbance)
    res, rec = integrate(loop, y0, n * dt, rtol=rtol, atol=atol, max_step=max_step,
                         sample_dt=dt if control_update == "sampled" else None,
                         grid=(dt * record_every, n_rec), max_steps=max_steps,
                         sliding=sliding, progress=progress)
    failed = np.flatnonzero(res.failed)
    if failed.size:
        i = int(failed[np.argmin(res.t_end[failed])])
        where = f" (trajectory {i})" if y0.shape[1] > 1 else ""
        raise SimulationError(label, res.t_end[i], tuple(res.x_end[i]),
                              FAILURES[res.status[i]] + where)
    t_rec = rec.pop("t")
    return Trajectory(label=label, t=t_rec, x1d=np.asarray(reference(t_rec)[0], dtype=float),
                      dt=dt * record_every,
                      info={"integrator": "adaptive", "rtol": rtol, "atol": atol,
                            "max_step": max_step, "steps": res.steps,
                            "rejected": res.rejected, "sliding_steps": res.sliding_steps},
                      **rec)


def settling_batch(plant, controller, reference, disturbance, x0, *, t_max: float, band: Band,
                   rtol: float = 1e-6, atol: float = 1e-9, max_step: float | None = None,
                   max_steps: int = MAX_STEPS, sliding: bool = True,
                   progress=None) -> BatchResult:
    """Settling instants of a batch of initial states, a status per trajectory.

    Each trajectory is integrated with the law evaluated at every stage until its first entry
    into ``band`` (a terminal event located on the dense output) or ``t_max``.

    Parameters
    ----------
    plant, controller, reference, disturbance
        As :func:`ffntsm_cli.simulate.simulate`.
    x0 : array_like, shape (N, 2)
        Initial states.
    t_max : float
        Horizon, s: a trajectory still outside the band then has status ``"horizon"``.
    band : Band
        The settling band.
    rtol, atol, max_step, max_steps, sliding
        As :func:`integrate`.
    progress : callable, optional
        ``progress(fraction)`` now and then.

    Returns
    -------
    BatchResult
        Failures are statuses (:data:`FAILURES`), never exceptions.
    """
    loop = ClosedLoop(plant, controller, reference, disturbance)
    res, _ = integrate(loop, _initial(plant, x0), t_max, rtol=rtol, atol=atol,
                       max_step=max_step, band=band, max_steps=max_steps, sliding=sliding,
                       progress=progress)
    return res
