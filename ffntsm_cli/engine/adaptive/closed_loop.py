"""The closed loop as the adaptive integrator sees it: a batch right-hand side
(:class:`ClosedLoop`, with the Filippov sliding motion on the controller's surface), the
settling band around the origin of the tracking error (:class:`Band`) and the outcome of each
trajectory (:class:`BatchResult`, :data:`FAILURES`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ffntsm_cli.engine.adaptive.schemes import _FD
from ffntsm_cli.engine.parameters import ParameterBlock, numpy_functions
from ffntsm_cli.engine.results import SIGNALS
from ffntsm_cli.engine.steps import (
    B_MIN,
    BLOWN_UP,
    BLOWUP,
    LEFT_REGION,
    NAN_INPUT,
    NAN_STATE,
    accel,
    derivative,
    fault_reason,
    point,
)
from ffntsm_cli.model.errors import FfntsmError

#: Per-trajectory outcomes: ``settled`` (entered the band), ``horizon`` (reached the end of the
#: horizon without entering it, or without a band) and the failures.
SETTLED, HORIZON = "settled", "horizon"
#: The failures shared with the fixed-step engines, by their fault codes there (one wording).
ENGINE_CODES = {"nonfinite": NAN_STATE, "input": NAN_INPUT, "blowup": BLOWN_UP,
                "region": LEFT_REGION}
FAILURES = {
    **{key: fault_reason(code, "of the plant") for key, code in ENGINE_CODES.items()},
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
    x_end : ndarray, shape (N, m)
        State there (``(x1, x1')`` for a first-order plant, ``m = 2``; ``(q, q')`` of an
        n-joint plant, ``m = 2n``).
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
    for a first-order plant (``plant.first_order``). The loop itself is the fixed-step
    engines': :func:`~ffntsm_cli.engine.steps.point` (the law on the plant's ``f, b``) and
    :func:`~ffntsm_cli.engine.steps.derivative`, on arrays (what the controller and the
    disturbance see as ``x2`` of a first-order plant is explained there). Times are arrays of
    shape ``(N,)``. The law and the plant read one row of ``parameters`` (a
    :class:`~ffntsm_cli.engine.parameters.ParameterBlock` whose rows are all the same;
    default: the plugins' own), through
    :func:`~ffntsm_cli.engine.parameters.numpy_functions`, as the numpy loop does.
    """

    #: The shape of each recorded sample of a trajectory beyond its time (one signal: none).
    record_tail = ()

    def __init__(self, plant, controller, reference, disturbance, parameters=None):
        self.plant, self.controller = plant, controller
        self.reference, self.disturbance = reference, disturbance
        self.first_order = plant.first_order
        self.m = 1 if self.first_order else 2
        if parameters is None:
            parameters = ParameterBlock.of(controller, plant, 1)
        if controller.carried_state_names:
            raise FfntsmError(f"controller '{controller.label}' carries a state; the adaptive "
                              "integrator does not support it yet: use rk4 or euler")
        if len(parameters.groups()) > 1:
            raise FfntsmError("integrator 'adaptive' takes one set of parameters for the batch; "
                              "per-trajectory parameters run on rk4 or euler")
        self.p, self.q = parameters.row(0)
        self.w = parameters.constant_row(0)  # the named constants (none: the file's)
        self.z = ()  # the controller state: none (a stateful controller is refused above)
        self._law, self._terms, self._valid = numpy_functions(controller, plant)

    # -- the closed loop: the pure steps of :mod:`ffntsm_cli.engine.steps` on arrays -----------

    def _point(self, t, y):
        """:func:`~ffntsm_cli.engine.steps.point` at states ``y``: ``(u, s, f, b, y1, y2)`` and
        the reference ``(r, dr)``."""
        r, dr, ddr = self.reference(t)
        y1, y2 = y[0], (None if self.first_order else y[1])
        u, s, f, b, _, _ = point(self._law, self._terms, self._terms, self.p, self.q, (),
                                 self.z, self.first_order, False, False, t, y1, y2, r, dr, ddr)
        return u, s, f, b, y1, y2, r, dr

    def _dist(self, t, x1, x2, w):
        """The disturbance as :mod:`ffntsm_cli.engine.steps` calls it, ``dist(t, x1, x2, w)``."""
        return self.disturbance(t, x1, x2, *w)

    def law(self, t, y):
        """``(u, s)`` at states ``y``."""
        u, s, *_ = self._point(t, y)
        return np.broadcast_to(u, y[0].shape), s

    def rate(self, t, y, out, u=None):
        """Write ``y'`` into ``out`` (shape ``(m, N)``); ``u`` held, or the law when None."""
        if u is None:
            u, _, f, b, y1, y2, _, _ = self._point(t, y)
            g1, g2 = derivative(self._dist, self.w, self.first_order, t, y1, y2, f, b, u)
        else:
            y1, y2 = y[0], (None if self.first_order else y[1])
            g1, g2 = accel(self._terms, self._dist, self.w, self.q, self.first_order, t, y1, y2,
                           u)
        out[0] = g1
        if not self.first_order:
            out[1] = g2

    def observe(self, t, y, u=None):
        """The recorded signals (:data:`~ffntsm_cli.engine.results.SIGNALS`) by name (``u``
        held, or from the law): as the fixed-step engines record them, ``x2`` is ``x1'``
        (:mod:`ffntsm_cli.engine.steps`)."""
        u_law, s, f, b, y1, y2, r, dr = self._point(t, y)
        u = np.broadcast_to(u_law, y1.shape) if u is None else u
        x2, _ = derivative(self._dist, self.w, self.first_order, t, y1, y2, f, b, u)
        return dict(zip(SIGNALS, (y1, x2, y1 - r, x2 - dr, s, u), strict=True))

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
        f, b = self._terms(self.q, t, y[0], y[1])
        return (out[1] - f - self.disturbance(t, y[0], y[1], *self.w)) / b

    def errors(self, t, y):
        """Tracking errors ``(e1, e2)`` (``e2`` is None for a first-order plant)."""
        r, dr, _ = self.reference(t)
        return y[0] - r, (None if self.first_order else y[1] - dr)

    def failure(self, key: str) -> str:
        """The message of a failure key of :data:`FAILURES`, worded as the fixed-step engines
        word it (the valid region named as the plant names it)."""
        if key in ENGINE_CODES:
            return fault_reason(ENGINE_CODES[key], self.plant.valid_region)
        return FAILURES[key]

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
            valid = self._valid(self.q, x1, x2)
            code[rest & ~valid] = "region"
        rest = code == ""
        if rest.any():
            _, b = self._terms(self.q, t, x1, x2)
            code[rest & (np.abs(b) < B_MIN)] = "gain"
        return code
