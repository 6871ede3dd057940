"""The fixed-step loop of the closed loop, written once for both drivers.

:func:`run` integrates over ``n`` steps and writes the record or the running summary and the
fault. It is in ufunc style (:mod:`ffntsm_cli.model.jit`), so the same function serves

* the compiled kernel (:mod:`ffntsm_cli.engine.kernels`): one trajectory per call, the states
  floats, ``i`` the trajectory's row;
* the numpy loop (:mod:`ffntsm_cli.engine.simulate`): the whole batch in one call, the states
  arrays of shape ``(N,)``, ``i = slice(None)``.

What differs between the two is passed in as callables, besides the plugin's (``law``,
``terms``, ``valid``, ``dist``, see :mod:`ffntsm_cli.engine.steps`):

* ``point_at(law, terms, mterms, p, q, qm, z, first_order, stateful, mismatch, t, y1, y2, r,
  dr, ddr, fault, zd, discrete, ts)``: :func:`ffntsm_cli.engine.steps.point` with the check
  of the input gain;
* ``check(fault, code, t, y1, y2) -> bool``: a fault code found at ``(t, y1, y2)``. The
  kernel writes it into ``fault`` (``[code, t, x1, x2, b]``) unless one is there already and
  says to stop; the numpy loop marks the trajectories (or raises, with a record) and goes on
  with the others;
* ``tick(fault, abort, done, k, t, y1, y2) -> bool``: every ``mask + 1`` steps (and before
  the first): the kernel counts the steps done and reads the abort flag, the numpy loop
  reports progress.

A stateful controller (``stateful``: its law takes and returns the state ``z``, a tuple of
one value per :attr:`~ffntsm_cli.model.controllers.base.Controller.state_names`) has ``z``
integrated with the plant's state, and recorded (``rec[i, 6 + c]``, after
:data:`ffntsm_cli.engine.results.SIGNALS`):

* ``control_update = "continuous"`` (``RK4_CONTINUOUS``): ``z`` is one more part of the RK4
  state, its stages go into the law with the plant's at the same stage times
  (:func:`ffntsm_cli.engine.steps.advance_continuous`);
* ``"sampled"`` (``RK4``) and ``EULER``: the controller is a discrete-time system on the
  sample clock, as it would run on a processor. Its derivative ``dz`` is evaluated with
  ``u`` at the sample instant ``t_k`` and held over ``[t_k, t_k + dt)`` like ``u``, so
  ``z_{k+1} = z_k + dt dz_k``: the exact integral of the held derivative (which any RK
  scheme gives), not a re-evaluation of the law at the inner stages.

A controller with discrete states (``discrete``: ``zd``, a tuple of one value per
:attr:`~ffntsm_cli.model.controllers.base.Controller.discrete_state_names`) has its law
return, at each control sample, the discrete state of the next one (``zn``,
:func:`ffntsm_cli.engine.steps.point`, with the control period ``h``): ``zd`` takes that
value at the next sample and is held in between (also at the inner stages of the continuous
scheme), so at sample ``m`` the law sees ``zd_m``. Every step is a sample without a control
period. ``zd`` is recorded after ``z`` (``rec[i, 6 + len(z) + c]``). Without discrete states
``discrete`` is false and ``zd`` the empty tuple (pruned, as ``stateful``).

For a stateless controller ``stateful`` is false (a constant of the kernel module, where
numba prunes these branches): its loop is the one it was, with ``z`` the empty tuple.

The controller's nominal model (``mterms`` with the row ``qm``; ``mismatch``, constant over a
run) gives the law its ``f^, b^`` (:func:`ffntsm_cli.engine.steps.point`); the plant's
derivative, the valid region and every check use the true plant's ``terms`` and ``q``.
Without a mismatch ``mterms`` is never called and the loop is the one without a model.

``realistic`` (a kernel constant too): the controller runs at the samples only, every
``period`` steps, and its command reaches the plant through the delay line of ``delay``
samples and the actuator ``act`` (:mod:`ffntsm_cli.engine.realistic`), held over the period;
between samples the loop holds the command, ``s``, ``dz`` and the applied input and
evaluates only the plant's terms (no law, no check of ``b``). The applied input is recorded
at ``rec[i, 6 + len(z) + len(zd)]``. With a sensor (``sen[0] != 0``) the law sees, at each
sample, the measured state ``(ym1, ym2)`` of :func:`ffntsm_cli.engine.realistic.measure` in
place of the true one (the plant, the checks and the recorded ``x1, x2, e1, e2`` stay on the
truth: the plant's terms for its derivative are evaluated again at the true state, as the law's
were at the measured one), its ``x2`` the estimator's when only ``x1`` is measured (``est_start``,
``est_update``: the plugin's functions, :func:`ffntsm_cli.engine.realistic.estimate`); it is
recorded at ``rec[i, 7 + len(z) + len(zd)]`` and ``rec[i, 8 + len(z) + len(zd)]``. Off, this
branch is pruned and the loop is the ideal one.
"""

from __future__ import annotations

from ffntsm_cli.engine.realistic import (
    EST,
    actuator_start,
    command,
    estimate,
    estimate_start,
    line_reset,
    measure,
    noise_poles,
)
from ffntsm_cli.engine.steps import (
    RK4_CONTINUOUS,
    SUMMARY_STATE,
    advance_continuous,
    advance_held,
    derivative,
    fault_code,
    summary_start,
    summary_update,
    zaxpy,
)
from ffntsm_cli.model.elementary import full_like
from ffntsm_cli.model.jit import jitable

#: Entries of a fault record: code, time, state and input gain.
FAULT_FIELDS = ("status", "fault_t", "fault_x1", "fault_x2", "fault_b")
#: Columns of the per-trajectory output of :func:`run` (``out[i, :]``): the last recorded
#: ``(x1, x2)``, the running summary, the fault.
OUT_FIELDS = ("x1", "x2", *SUMMARY_STATE, *FAULT_FIELDS)
NOUT = len(OUT_FIELDS)
NSTATE = len(SUMMARY_STATE)
NFAULT = len(FAULT_FIELDS)
#: Column of the status (the first of :data:`FAULT_FIELDS`).
STATUS = OUT_FIELDS.index("status")


@jitable
def run(law, terms, mterms, valid, dist, point_at, check, tick, first_order, stateful,
        discrete, mismatch, realistic, p, q, qm, z, zd, w, i, y1, y2, r, dr, ddr, rh, drh, ddrh,
        dt, n, scheme, every, record, rec, threshold, j_lo, j_hi, stride, out, fault, abort, done,
        mask, act, period, delay, line, sen, seed, tid, est_start, est_update):
    """The closed loop from ``(y1, y2)`` over ``n`` steps of ``dt`` (see the module docstring).

    ``r, dr, ddr`` are the reference and its derivatives at ``k dt`` (``rh, drh, ddrh`` at
    ``(k + 1/2) dt``, for the continuous scheme). ``rec[i]`` (record mode, shape
    ``(6 + len(z), n_rec)`` per trajectory) receives :data:`ffntsm_cli.engine.results.SIGNALS`
    and the controller state at every ``every``-th step, else the running summary gathers
    them (samples ``j_lo..j_hi`` by ``stride`` count for TV and effort); ``out[i]`` receives
    :data:`OUT_FIELDS` at the end. ``p, q, qm`` are the trajectories' parameters (law, plant,
    nominal model) and ``z`` their controller state (:mod:`ffntsm_cli.engine.parameters`),
    ``zd`` the discrete one at the first sample (``discrete``: there is one),
    ``w`` the named constants of the disturbance (a tuple, one value per name), ``stateful``
    whether the law takes ``z`` and ``mismatch`` whether the law sees the model
    (:func:`ffntsm_cli.engine.steps.point`). ``realistic``, ``act``, ``period``, ``delay``
    and ``line``: the sampling, delay and actuator (module docstring); ``sen``, ``seed``,
    ``tid``: the sensor (:func:`ffntsm_cli.engine.realistic.measure`), its seed and the
    trajectory's index in the run (an array on the numpy path); ``est_start``,
    ``est_update``: the estimator's functions (:mod:`ffntsm_cli.model.estimators.base`).
    """
    if first_order:
        y2 = full_like(y1, 0.0)
    u = full_like(y1, 0.0)  # held between the samples of the realistic loop
    s, ua, dz, astate = u, u, z, actuator_start(u)
    ym1, ym2 = y1, y2  # the measured state (sensor), held between the samples
    d = estimate_start(est_start, sen, y1)  # the estimator's state (an estimated x2)
    zn = zd  # the discrete state of the next sample (module docstring)
    m = 0  # samples so far (realistic); the next is at step next_ctl
    next_ctl = 0
    h = period * dt
    n1, n2 = y1, y2  # the sensor's unit-variance noise of the last sample (band-limited)
    a1, a2 = noise_poles(sen, h)
    if realistic:
        line_reset(line)
    acc = summary_start(full_like(y1, 0.0))
    x2_rec = y2
    nsel = 0
    j = 0  # recorded samples so far; the next is at step next_rec (no divisions per step)
    next_rec = 0
    next_sel = j_lo
    tick(fault, abort, done, 0, 0.0, y1, y2)
    if not check(fault, fault_code(y1, y2, 0.0, valid(q, y1, y2)), 0.0, y1, y2):
        for k in range(n + 1):
            t = k * dt
            if (k & mask) == 0 and k > 0 and tick(fault, abort, done, k, t, y1, y2):
                break
            if realistic and k != next_ctl:
                f, b = terms(q, t, y1, y2)  # between samples: u, s, dz and ua held
            else:
                ym1, ym2 = y1, y2
                if realistic and sen[0] != 0.0:
                    ym1, ym2, n1, n2 = measure(sen, seed, tid, m, y1, y2, n1, n2, a1, a2)
                    if sen[EST] != 0.0:
                        d, ym2 = estimate(est_start, est_update, sen, m, ym1, d, h)
                if discrete:
                    zd = zn  # the update of the previous sample takes effect
                res = point_at(law, terms, mterms, p, q, qm, z, first_order, stateful, mismatch,
                               t, ym1, ym2, r[k], dr[k], ddr[k], fault, zd, discrete, h)
                u, s, f, b, v, dz = res[:6]
                if realistic and sen[0] != 0.0:  # the law saw the measurement, the plant
                    f, b = terms(q, t, y1, y2)  # integrates the truth: its terms there
                if discrete:
                    zn = res[6]
                ua = u
                if realistic:
                    next_ctl += period
                    ua, astate = command(line, m, delay, u, astate, h, act)
                    m += 1
            g1, g2 = derivative(dist, w, first_order, t, y1, y2, f, b, ua)
            if check(fault, fault_code(y1, g1, ua, valid(q, y1, g1)), t, y1, g1):
                break
            x2_rec = g1
            if k == next_rec:
                next_rec += every
                if record:
                    rec[i, 0, j] = y1
                    rec[i, 1, j] = g1
                    rec[i, 2, j] = y1 - r[k]
                    rec[i, 3, j] = g1 - dr[k]
                    rec[i, 4, j] = s
                    rec[i, 5, j] = u
                    if stateful:
                        for c in range(len(z)):
                            rec[i, 6 + c, j] = z[c]
                    if discrete:
                        for c in range(len(zd)):
                            rec[i, 6 + len(z) + c, j] = zd[c]
                    if realistic:
                        rec[i, 6 + len(z) + len(zd), j] = ua
                        if sen[0] != 0.0:
                            rec[i, 7 + len(z) + len(zd), j] = ym1
                            rec[i, 8 + len(z) + len(zd), j] = ym2
                else:
                    sel = j == next_sel and j <= j_hi
                    if sel:
                        next_sel += stride
                    acc = summary_update(acc, j, t, y1 - r[k], u, threshold, sel, nsel == 0)
                    if sel:
                        nsel += 1
                j += 1
            if k == n:
                break
            if scheme == RK4_CONTINUOUS:
                y1, y2, z = advance_continuous(point_at, law, terms, mterms, dist, w, p, q, qm,
                                               z, first_order, stateful, mismatch, t, dt, y1, y2,
                                               g1, g2, dz, rh[k], drh[k], ddrh[k], r[k + 1],
                                               dr[k + 1], ddr[k + 1], fault, zd, discrete, h)
            else:
                y1, y2 = advance_held(terms, dist, w, q, first_order, scheme, t, dt, y1, y2, g1,
                                      g2, ua)
                if stateful:
                    z = zaxpy(z, dt, dz)  # dz held with u (module docstring)
            if check(fault, fault_code(y1, y2, 0.0, valid(q, y1, y2)), t + dt, y1, y2):
                break
    out[i, 0] = y1
    out[i, 1] = x2_rec
    for c in range(NSTATE):
        out[i, 2 + c] = acc[c]
    for c in range(NFAULT):
        out[i, STATUS + c] = fault[c]
