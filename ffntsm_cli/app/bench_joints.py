"""``ffntsm bench``: the n-joint targets of issue 13, on the two-link arm.

The closed loop: the two-link arm (``rigid_links`` defaults:
:class:`~ffntsm_cli.model.plants.two_link_arm.TwoLinkArmParams`), the proposed controller per
joint (its defaults), references ``q1d = sin(0.5 pi t)``, ``q2d = 0.5 cos(0.5 pi t)``, the
bounded disturbance ``d = (0.5 sin 2t, 0.3 cos 3t)`` (rad/s^2), ``q(0) = (1, -0.5)``,
``q'(0) = (0.5, 0)``, RK4 with sampled control at ``dt = 1e-4``. In one run it times:

* ffntsm's compiled n-joint engine (:func:`ffntsm_cli.engine.joint_kernels.
  simulate_joints_compiled`), one trajectory over the bench's horizon (10 s), full record;
* a hand-written compiled loop of the same arm (:func:`arm_loop`: numba, straight-line code
  on floats, ``M``, ``C``, ``g`` written out, ``u = M(q) v`` since ``B = M^-1``, RK4 with ``u``
  held; the law is the same compiled scalar law): the yardstick of the single-trajectory
  target (at most :data:`SINGLE_TARGET` times its time);
* ffntsm, a batch of 10^4 initial states around the first one without a record, whose rate
  per trajectory-step must be at least :data:`BATCH_TARGET` times the single trajectory's.
  The ratio is the threads' parallel work times the engine's efficiency per trajectory, so it
  is bounded by the cores the run gets; the same ratio on CPU time (the single run's CPU time
  per trajectory-step over the batch's) is the second factor alone;
* the numpy engine (:func:`ffntsm_cli.engine.multi_joint.simulate_joints`) on a short horizon,
  scaled to 10 s, as information.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ffntsm_cli.app.bench_table import Row, information, ratio, target
from ffntsm_cli.app.bench_table import best as _best
from ffntsm_cli.app.bench_table import cpu_seconds as _cpu

REFERENCES = ("sin(0.5*pi*t)", "0.5*cos(0.5*pi*t)")
DISTURBANCE = ("0.5*sin(2*t)", "0.3*cos(3*t)")
X0 = (1.0, -0.5, 0.5, 0.0)
#: Issue 13: one arm trajectory at most this many times the hand-written compiled loop ...
SINGLE_TARGET = 2.0
#: ... and a batch of 10^4 at least this many times the single trajectory's rate per
#: trajectory-step.
BATCH_TARGET = 4.0


def arm_setup():
    """``(plant, vlaw, references, disturbance)`` of the bench's arm loop."""
    from ffntsm_cli.model.controllers.vector import joint_controllers
    from ffntsm_cli.model.joint_signals import JointDisturbance
    from ffntsm_cli.model.plants.two_link_arm import TwoLinkArm, TwoLinkArmParams
    from ffntsm_cli.model.signals import Reference

    arm = TwoLinkArm(TwoLinkArmParams())
    vlaw = joint_controllers({"type": "proposed", "label": "proposed"}, arm.joints)
    return (arm, vlaw, [Reference(r) for r in REFERENCES],
            JointDisturbance(DISTURBANCE, arm.joints))


def arm_loop(law):
    """A hand-written compiled RK4 loop of the two-link arm with sampled control (the
    yardstick of the single-trajectory target): ``loop(lp0, lp1, th, r, dr, ddr, dt, n, q1,
    q2, dq1, dq2) -> (q1, q2, dq1, dq2)`` after ``n`` steps, ``th`` the arm's parameter vector
    ``[th1, th2, th3, th4, gc1, gc2]`` (:mod:`ffntsm_cli.model.plants.two_link_arm`), ``lp0``,
    ``lp1`` each joint's law parameters, ``r, dr, ddr`` (2, n + 1) the references. No checks,
    record, solve or threads; ``law`` is the scalar law, compiled here."""
    from numba import njit

    from ffntsm_cli.model import jit

    jit.register_all()
    claw = njit(error_model="numpy")(law)

    @njit(error_model="numpy")
    def model(th, t, q1, q2, dq1, dq2):
        c2, s2, c1, c12 = np.cos(q2), np.sin(q2), np.cos(q1), np.cos(q1 + q2)
        m11, m12, m22 = th[0] + 2.0 * th[1] * c2, th[2] + th[1] * c2, th[3]
        det = m11 * m22 - m12 * m12
        b11, b12, b22 = m22 / det, -m12 / det, m11 / det
        h = -th[1] * s2
        w1 = h * dq2 * dq1 + h * (dq1 + dq2) * dq2 + th[4] * c1 + th[5] * c12
        w2 = -h * dq1 * dq1 + th[5] * c12
        return (-(b11 * w1 + b12 * w2), -(b12 * w1 + b22 * w2), b11, b12, b22, m11, m12, m22)

    @njit(error_model="numpy")
    def accel(th, t, q1, q2, dq1, dq2, u1, u2):
        f1, f2, b11, b12, b22, _, _, _ = model(th, t, q1, q2, dq1, dq2)
        return (f1 + b11 * u1 + b12 * u2 + 0.5 * np.sin(2.0 * t),
                f2 + b12 * u1 + b22 * u2 + 0.3 * np.cos(3.0 * t))

    @njit(error_model="numpy")
    def loop(lp0, lp1, th, r, dr, ddr, dt, n, q1, q2, dq1, dq2):
        h = 0.5 * dt
        for k in range(n):
            t = k * dt
            f1, f2, b11, b12, b22, m11, m12, m22 = model(th, t, q1, q2, dq1, dq2)
            v1, _ = claw(lp0, t, q1, dq1, q1 - r[0, k], dq1 - dr[0, k], r[0, k], dr[0, k],
                         ddr[0, k], f1, 1.0)
            v2, _ = claw(lp1, t, q2, dq2, q2 - r[1, k], dq2 - dr[1, k], r[1, k], dr[1, k],
                         ddr[1, k], f2, 1.0)
            u1, u2 = m11 * v1 + m12 * v2, m12 * v1 + m22 * v2  # B^-1 = M
            a1 = f1 + b11 * u1 + b12 * u2 + 0.5 * np.sin(2.0 * t)
            a2 = f2 + b12 * u1 + b22 * u2 + 0.3 * np.cos(3.0 * t)
            p1, p2 = dq1 + h * a1, dq2 + h * a2
            b1, b2 = accel(th, t + h, q1 + h * dq1, q2 + h * dq2, p1, p2, u1, u2)
            s1, s2 = dq1 + h * b1, dq2 + h * b2
            c1, c2 = accel(th, t + h, q1 + h * p1, q2 + h * p2, s1, s2, u1, u2)
            w1, w2 = dq1 + dt * c1, dq2 + dt * c2
            e1, e2 = accel(th, t + dt, q1 + dt * s1, q2 + dt * s2, w1, w2, u1, u2)
            q1, q2, dq1, dq2 = (q1 + dt / 6 * (dq1 + 2 * p1 + 2 * s1 + w1),
                                q2 + dt / 6 * (dq2 + 2 * p2 + 2 * s2 + w2),
                                dq1 + dt / 6 * (a1 + 2 * b1 + 2 * c1 + e1),
                                dq2 + dt / 6 * (a2 + 2 * b2 + 2 * c2 + e2))
        return q1, q2, dq1, dq2

    return loop


def _alternate(fns, repeat):
    """``(best wall s, best CPU s, last result)`` of each function, called in turn
    ``repeat`` times."""
    best = [[math.inf, math.inf, None] for _ in fns]
    for _ in range(max(1, repeat)):
        for slot, fn in zip(best, fns, strict=True):
            t0, c0 = time.perf_counter(), _cpu()
            slot[2] = fn()
            slot[0] = min(slot[0], time.perf_counter() - t0)
            slot[1] = min(slot[1], _cpu() - c0)
    return [tuple(slot) for slot in best]


def joints_part(dt: float, horizon: float, batch: int, batch_horizon: float,
                numpy_horizon: float, repeat: int, log=print, machine: str = ""):
    """The rows and targets of the arm (module docstring).

    Parameters
    ----------
    dt, horizon : float
        Step and horizon of the single trajectory (and of the hand-written loop).
    batch, batch_horizon : int, float
        Initial states and horizon of the batch without a record.
    numpy_horizon : float
        Horizon of the numpy engine's row (scaled to 10 s).
    repeat : int
        Best of this many timings.
    log : callable
        Progress lines.
    machine : str
        The CPU's name, beside the absolute numbers.

    Returns
    -------
    (list of Row, list of Target)
    """
    from ffntsm_cli.engine import kernels
    from ffntsm_cli.engine.joint_kernels import load, simulate_joints_compiled
    from ffntsm_cli.engine.multi_joint import _references, simulate_joints
    from ffntsm_cli.engine.options import SimulationOptions

    arm, vlaw, refs, dist = arm_setup()
    t0 = time.perf_counter()
    module, note = load(arm, vlaw, dist)
    if module is None:
        raise RuntimeError(f"the bench times the compiled n-joint engine, unavailable: {note}")
    log(f"arm kernel: {note} in {time.perf_counter() - t0:.2f} s")

    def sim(x0, t_final, **kw):
        opts = SimulationOptions(**{"dt": dt, "t_final": t_final, "engine": "kernel", **kw})
        return simulate_joints_compiled(arm, vlaw, refs, x0, opts, dist)

    n = int(round(horizon / dt))
    scale = 10.0 / horizon  # the notes give the seconds per 10 s; the rows' ratio column is
    # the pendulum's
    loop = arm_loop(vlaw.law)
    r = _references(refs, n, dt)
    lp0, lp1 = (tuple(float(v) for v in row) for row in vlaw.params)
    th = tuple(float(v) for v in arm.parameter_vector())
    loop(lp0, lp1, th, *r, dt, 10, *X0)  # compile
    # the two alternate, best of several: a busy machine slows both alike
    (t_single, cpu_single, tr), (t_hand, cpu_hand, yh) = _alternate(
        (lambda: sim(X0, horizon), lambda: loop(lp0, lp1, th, *r, dt, n, *X0)),
        max(3, 2 * repeat))
    final = tuple(float(v) for v in (*tr.q[-1, 0], *tr.dq[-1, 0]))
    rows = [Row("arm: ffntsm single (n-joint kernel, record)", horizon, t_single, math.nan,
                note=f"{t_single / n * 1e9:.0f} ns/step, {t_single * scale:.3g} s per 10 s, "
                     f"CPU {cpu_single / n * 1e9:.0f} ns/step")]
    gap = float(np.max(np.abs(np.array(yh) - np.array(final))))
    rows.append(Row("arm: hand-written compiled loop (numba)", horizon, t_hand, math.nan,
                    note=f"{t_hand / n * 1e9:.0f} ns/step, CPU {cpu_hand / n * 1e9:.0f} ns/step,"
                         f" final state within {gap:.1g} of ffntsm's",
                    extra={"final": yh, "ffntsm": final, "gap": gap}))

    rng = np.random.default_rng(13)
    xb = np.array(X0) + rng.uniform(-0.5, 0.5, (batch, 4))
    sim(xb[:2], 10 * dt, record=False)
    nb = int(round(batch_horizon / dt))
    cpu0 = _cpu()
    t_batch, sb = _best(lambda: sim(xb, batch_horizon, record=False), repeat)
    cpu_batch = (_cpu() - cpu0) / max(1, repeat)
    rate = batch * nb / t_batch
    single_rate = n / t_single
    rows.append(Row(f"arm: ffntsm batch {batch} (no record)", batch_horizon, t_batch,
                    math.nan, note=f"{rate / 1e6:.2f} M traj-steps/s, {int(sb.ok.sum())} ok, "
                                   f"{kernels.threads()} threads"))
    nn = int(round(numpy_horizon / dt))
    t_np, _ = _best(lambda: simulate_joints(arm, vlaw, refs, X0, SimulationOptions(
        dt=dt, t_final=nn * dt, engine="numpy"), dist), 1)
    rows.append(Row("arm: numpy n-joint engine", numpy_horizon, t_np, math.nan,
                    note=f"{t_np / nn * 1e9:.0f} ns/step, {t_np * 10.0 / numpy_horizon:.3g} s "
                         "per 10 s (scaled)"))
    targets = [target("arm single trajectory / hand-written compiled loop",
                      ratio(t_single, t_hand), "<=", SINGLE_TARGET),
               target("  same, from CPU time", ratio(cpu_single, cpu_hand), "<=",
                      SINGLE_TARGET),
               target("arm batch rate / single trajectory's rate (per trajectory-step)",
                      ratio(rate, single_rate), ">=", BATCH_TARGET),
               target("  same, from CPU time", ratio(cpu_single / n, cpu_batch / (batch * nb)),
                      ">=", BATCH_TARGET),
               information("arm batch trajectory-steps/s (M)", rate / 1e6, machine)]
    return rows, targets
