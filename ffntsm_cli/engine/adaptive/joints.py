"""The adaptive integrator on plants of n joints (issue 13): ``q'' = F(q, q') + B(q) u + d``
under a built-in law per joint (:mod:`ffntsm_cli.model.controllers.vector`, eq. (33) in vector
form), each trajectory of a batch with its own step.

:class:`JointClosedLoop` is the n-joint closed loop as the one-joint step control
(:mod:`ffntsm_cli.engine.adaptive.stepper`) sees a loop: the state of a batch is an array of
shape ``(2n, N)``, ``(q_1..q_n, q'_1..q'_n)`` (the rows of the n-joint engines' ``(N, 2n)``
initial states), and everything else is the one-joint integrator unchanged: Dormand-Prince
5(4), the error norm ``max_i |err_i| / (atol + rtol max|y|)`` over all ``2n`` states with one
scale per state (so the joints share a step: a decoupled plant does not give each joint's
one-joint steps, only the same solution within the tolerance), the dense output, the event
location of the band entry (:class:`JointBand`: every joint inside), the per-trajectory
faults.

What carries over and what does not, from what the step control does:

* **ROS3 and the switching to it** carry over: the stiffness test (``h |k7 - k6| / |y7 -
  y6|``, max over the states) does not depend on the number of states, and the Rosenbrock
  solve is the dense ``(g I - J)^-1`` of :func:`~ffntsm_cli.engine.adaptive.schemes.
  _dense_solver` for ``2n > 2`` states.
* **The sliding motion** carries over joint by joint, not as it is: the one-joint step control
  follows one surface per trajectory (one ``s``, its chattering count, its projection along
  ``x2``, its rest at ``e1 = 0``), while an n-joint trajectory has n surfaces ``s_i`` reached
  at different times. Each joint has its own mode (free, sliding on ``s_i = 0``, resting at
  ``e_i = 0``) by the one-joint rules (:mod:`ffntsm_cli.engine.adaptive.joint_sliding`, which
  says why that is Filippov's solution with the exact model of eq. (33)); without it
  (``sliding=False``) a switching law (``sign(s_i)``: Polyakov, Zuo) chatters across
  ``s_i = 0`` with steps of about ``(atol + rtol |y|) / gain`` (measured, Polyakov on the two
  decoupled pendulums of the tests at rtol 1e-6: 2e4 step attempts by t = 0.2 s without it,
  40-80 steps to the band entry with it).
* **Control updates**: the law at every stage only (``control_update: continuous``); a held
  input and a controller with states (super-twisting's ``v``) are refused, one line each.

Faults, each ending only its trajectory (a status of
:class:`~ffntsm_cli.engine.adaptive.closed_loop.BatchResult`), found at the accepted states:
a NaN/Inf state, a blow-up beyond :data:`~ffntsm_cli.engine.steps.BLOWUP`, a state outside the
valid region, and a singular ``B`` (smallest pivot of the solve below ``B_MIN max(1,
max|B_ij|)``, the fixed-step n-joint engine's test). A stage where ``B`` is singular gives a
non-finite input, so that step is rejected and retried shorter until the accepted state meets
the test (or the step underflows). :func:`simulate_joints_adaptive` raises the earliest fault
as :class:`~ffntsm_cli.engine.multi_joint.JointSimulationError`, naming the controller, the
time and every joint's state, as the fixed-step engine does.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.engine.adaptive import joint_sliding
from ffntsm_cli.engine.adaptive.closed_loop import ENGINE_CODES, FAILURES, Band, BatchResult
from ffntsm_cli.engine.adaptive.driver import ADAPTIVE_ENGINE, MAX_STEPS, integrate
from ffntsm_cli.engine.multi_joint import JointSimulationError, JointTrajectory, _accel
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.steps import B_MIN, BLOWUP, fault_reason
from ffntsm_cli.model.controllers.vector import VectorLaw, solve, vector_control
from ffntsm_cli.model.errors import FfntsmError

#: The singular-``B`` fault, worded as the fixed-step n-joint engine words it.
SINGULAR = f"input gain B(q) singular (smallest pivot < {B_MIN:g} max(1, max|B_ij|))"


class JointBand(Band):
    """The settling band of an n-joint plant: every joint with ``|e1_i| <= threshold`` and
    ``|e2_i| <= threshold2`` (:meth:`ratio` the largest over the joints)."""

    def ratio(self, e1, e2):
        """``max_i max(|e1_i|/threshold, |e2_i|/threshold2)`` per trajectory (``e1``, ``e2``
        of shape ``(n, N)``)."""
        return np.max(Band.ratio(self, e1, e2), axis=0)


def _zero(t, q, dq):
    return np.zeros_like(q)


class JointClosedLoop:
    """The n-joint closed loop as a batch right-hand side of the adaptive integrator (module
    docstring): states ``(2n, N)``, times ``(N,)``.

    Parameters
    ----------
    plant : JointPlant
    vlaw : VectorLaw
        A stateless law (FfntsmError otherwise).
    references : sequence of Reference
        One per joint.
    disturbance : callable, optional
        ``d(t, q, q') -> (N, n)``; default none.
    """

    first_order = False

    def __init__(self, plant, vlaw: VectorLaw, references, disturbance=None):
        n = plant.dof
        if vlaw.dof != n or len(references) != n:
            raise FfntsmError(f"{n} joints ({', '.join(plant.joints)}): the controller has "
                              f"{vlaw.dof} and the reference {len(references)}")
        if vlaw.nz:
            raise FfntsmError(f"controller '{vlaw.label}' carries a state "
                              f"({', '.join(vlaw.state_names)}); the adaptive integrator does "
                              "not support it on n joints: use rk4 or euler")
        self.plant, self.vlaw, self.references = plant, vlaw, list(references)
        self.disturbance = _zero if disturbance is None else disturbance
        self.n, self.m = n, 2 * n
        self.record_tail = (n,)

    def _refs(self, t):
        """Each joint's ``(q_d, q_d', q_d'')`` at times ``t`` (N,): arrays ``(n, N)``."""
        vals = [[np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in ref(t)]
                for ref in self.references]
        return tuple(np.array([v[c] for v in vals]) for c in range(3))

    def _split(self, y):
        return y[: self.n].T, y[self.n:].T

    def _control(self, t, y):
        """``(q, q', F, B, u, s)`` at states ``y``, the law of eq. (33) on every joint."""
        q, dq = self._split(y)
        r, dr, ddr = self._refs(t)
        F, B = self.plant.drift_gain(q, dq)
        u, s, _, _ = vector_control(self.vlaw, t, q, dq, r, dr, ddr, F, B)
        return q, dq, F, B, u, s

    def law(self, t, y):
        """``(u, s)`` at states ``y``, each ``(N, n)``."""
        return self._control(t, y)[4:]

    def rate(self, t, y, out, u=None):
        """Write ``(q', q'')`` into ``out`` (shape ``(2n, N)``); the law at every call."""
        q, dq, F, B, u, _ = self._control(t, y)
        out[: self.n] = dq.T
        out[self.n:] = _accel(F, B, u, self.disturbance, t, q, dq).T

    # -- the sliding motion, joint by joint (:mod:`ffntsm_cli.engine.adaptive.joint_sliding`) --

    @property
    def can_slide(self) -> bool:
        """True when every joint's controller exposes its surface ``s(e1, e2)``."""
        if not self.vlaw.controllers:
            return False
        for c in self.vlaw.controllers:
            try:
                c.surface(np.zeros(1), np.zeros(1))
            except (AttributeError, NotImplementedError):
                return False
        return True

    def surface_of(self, i):
        """Joint ``i``'s surface ``s_i(e1, e2)``."""
        return self.vlaw.controllers[i].surface

    def groups(self, w, dp5, ros3):
        """:func:`~ffntsm_cli.engine.adaptive.joint_sliding.groups`."""
        return joint_sliding.groups(self, w, dp5, ros3)

    def sliding_modes(self, loop, w, acc, after_reject, t_new, y_new, f_new, rtol, atol):
        """:func:`~ffntsm_cli.engine.adaptive.joint_sliding.sliding_modes`."""
        joint_sliding.sliding_modes(self, w, acc, after_reject, t_new, y_new, f_new, rtol, atol)

    def sliding_input(self, t, y, modes, u):
        """:func:`~ffntsm_cli.engine.adaptive.joint_sliding.sliding_input`."""
        return joint_sliding.sliding_input(self, t, y, modes, u)

    def observe(self, t, y, u=None):
        """The recorded signals by the names of :data:`~ffntsm_cli.engine.results.SIGNALS`
        (``x1`` is ``q``, ``x2`` is ``q'``), each ``(N, n)``."""
        q, dq, _, _, u, s = self._control(t, y)
        r, dr, _ = self._refs(t)
        return {"x1": q, "x2": dq, "e1": q - r.T, "e2": dq - dr.T, "s": s, "u": u}

    def errors(self, t, y):
        """Tracking errors ``(e1, e2)``, each ``(n, N)``."""
        r, dr, _ = self._refs(t)
        return y[: self.n] - r, y[self.n:] - dr

    def failure(self, key: str) -> str:
        """The message of a failure key (:data:`~ffntsm_cli.engine.adaptive.closed_loop.
        FAILURES`; ``gain`` is the singular ``B``)."""
        if key in ENGINE_CODES:
            return fault_reason(ENGINE_CODES[key], self.plant.valid_region)
        return SINGULAR if key == "gain" else FAILURES[key]

    def fault(self, y, t=None):
        """Per trajectory, the key of a faulty accepted state, else '' (module docstring)."""
        code = np.full(y.shape[1], "", dtype=object)
        finite = np.isfinite(y).all(axis=0)
        code[~finite] = "nonfinite"
        code[finite & (np.abs(y) > BLOWUP).any(axis=0)] = "blowup"
        rest = code == ""
        if rest.any():
            q, dq = self._split(y)
            code[rest & ~np.asarray(self.plant.inside(q, dq), dtype=bool)] = "region"
        rest = np.flatnonzero(code == "")
        if rest.size:
            q, dq = self._split(y[:, rest])
            _, B = self.plant.drift_gain(q, dq)
            _, pivot, _ = solve(B, np.zeros(q.shape))
            scale = np.maximum(1.0, np.max(np.abs(B).reshape(rest.size, -1), axis=1))
            code[rest[~(pivot >= B_MIN * scale)]] = "gain"
        return code


def _states(plant, x0):
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.shape[1] != 2 * plant.dof:
        raise FfntsmError(f"x0 must have shape (N, {2 * plant.dof}), got {x0.shape}")
    return x0.T.copy()


def simulate_joints_adaptive(plant, vlaw: VectorLaw, references, x0,
                             options: SimulationOptions, disturbance=None,
                             progress=None) -> JointTrajectory:
    """``integrator: adaptive`` on n joints: the record of
    :func:`~ffntsm_cli.engine.multi_joint.simulate_joints` on the grid ``k dt`` (dense output).

    Parameters
    ----------
    plant, vlaw, references, x0, disturbance
        As :func:`~ffntsm_cli.engine.multi_joint.simulate_joints` (``x0`` of shape ``(2n,)`` or
        ``(N, 2n)``, each trajectory with its own steps).
    options : SimulationOptions
        ``dt`` (the record's spacing; it does not limit the steps), ``t_final``, ``rtol``,
        ``atol``, ``max_step``, ``max_steps``; ``control_update`` must be ``continuous``.
    progress : callable, optional
        ``progress(fraction)`` now and then.

    Returns
    -------
    JointTrajectory
        With ``info``: the engine, the tolerances, the accepted and rejected steps.

    Raises
    ------
    JointSimulationError
        At the earliest fault of the batch (module docstring).
    FfntsmError
        Options this integrator does not take.
    """
    o = options
    if o.control_update != "continuous":
        raise FfntsmError("integrator 'adaptive' on n joints evaluates the law at every stage: "
                          "control_update must be continuous")
    loop = JointClosedLoop(plant, vlaw, references, disturbance)
    y0 = _states(plant, x0)
    n_rec = o.steps // o.record_every + 1  # the grid k dt record_every
    res, rec = integrate(loop, y0, o.steps * o.dt, rtol=o.rtol, atol=o.atol,
                         max_step=o.max_step, grid=(o.dt * o.record_every, n_rec),
                         max_steps=o.max_steps,
                         sliding=o.sliding, progress=progress)
    failed = np.flatnonzero(res.failed)
    if failed.size:
        i = int(failed[np.argmin(res.t_end[failed])])
        names = (*plant.joints, *(f"d{j}" for j in plant.joints))
        who = f" (trajectory {i} of {y0.shape[1]})" if y0.shape[1] > 1 else ""
        raise JointSimulationError(vlaw.label, res.t_end[i],
                                   dict(zip(names, res.x_end[i], strict=True)),
                                   loop.failure(res.status[i]) + who)
    t = rec.pop("t")
    qd = loop._refs(t)[0].T.copy()
    tr = JointTrajectory(vlaw.label, tuple(plant.joints), t, rec["x1"], rec["x2"], qd,
                         rec["e1"], rec["e2"], rec["s"], rec["u"])
    tr.info = {**ADAPTIVE_ENGINE, "integrator": "adaptive", "rtol": o.rtol, "atol": o.atol,
               "max_step": o.max_step, "steps": res.steps, "rejected": res.rejected}
    return tr


def joint_settling_batch(plant, vlaw: VectorLaw, references, disturbance, x0, *,
                         t_max: float, band: JointBand, rtol: float = 1e-6,
                         atol: float = 1e-9, max_step: float | None = None,
                         max_steps: int = MAX_STEPS, sliding: bool = True,
                         progress=None) -> BatchResult:
    """Settling instants of a batch of n-joint initial states, a status per trajectory.

    Each trajectory runs, the law at every stage, until every joint is inside ``band`` (a
    terminal event located on the dense output) or ``t_max``.

    Parameters
    ----------
    plant, vlaw, references, disturbance
        As :class:`JointClosedLoop`.
    x0 : array_like, shape (N, 2n)
        Initial states.
    t_max : float
        Horizon, s.
    band : JointBand
    rtol, atol, max_step, max_steps, sliding
        As :func:`~ffntsm_cli.engine.adaptive.driver.integrate` (``sliding``: per joint).
    progress : callable, optional

    Returns
    -------
    BatchResult
        ``x_end`` of shape ``(N, 2n)``; failures are statuses, never exceptions.
    """
    loop = JointClosedLoop(plant, vlaw, references, disturbance)
    res, _ = integrate(loop, _states(plant, x0), t_max, rtol=rtol, atol=atol,
                       max_step=max_step, band=band, max_steps=max_steps, sliding=sliding,
                       progress=progress)
    return res
