"""The step control of the adaptive integrator: one step attempt of every running trajectory
(:func:`_advance`), with the sliding motion, the switch between the schemes, the control
updates, the faults, the record on a grid and the location of the band entry.

Error control
-------------
The error of a step is ``max_i |err_i| / (atol + rtol max(|y_old|, |y_new|)_inf)``: one scale
per state (the size of the state), so that a velocity crossing zero in a transient of size
``|x| ~ 1e4`` is not asked for an absolute accuracy of ``atol``. Steps are accepted or rejected
trajectory by trajectory (boolean masks), finished trajectories leave the working arrays.
The step control is ``h <- h min(10, max(0.2, 0.9 err^(-1/5)))`` (exponent ``-1/3`` on ROS3
steps).

Sliding motion
--------------
The laws switch with ``sign(s)`` (Polyakov, Zuo) or a ``tanh`` much steeper than the
tolerance resolves (Li's ``tanh(250 s)`` at ``|x| ~ 1e5``). A solver that evaluates them at
every stage chatters across ``s = 0`` with steps of about ``rtol |x| / gain``: tens of
thousands of steps per trajectory, and a settling time biased by the chattering (about
``1e-3`` s at ``rtol = 1e-4``). The closed loop's solution there is Filippov's: the sliding
motion on ``s = 0`` (Utkin's equivalent control), which
:meth:`~ffntsm_cli.engine.adaptive.closed_loop.ClosedLoop.sliding_rate` gives from the surface alone
(``e2' = -(s_e1/s_e2) e2``). A trajectory that chatters, and where the law points towards the
surface from both sides (checked by evaluating it a few tolerances either side,
:meth:`~ffntsm_cli.engine.adaptive.closed_loop.ClosedLoop.attracts`), follows that motion and is
projected back onto the surface after every step; it leaves as soon as the check fails (a
boundary layer the tolerance resolves, or a gain that no longer dominates the disturbance). The
check uses the law, the plant and the disturbance; the motion only the surface.
``sliding=False`` turns this off.

Control updates
---------------
The law is evaluated at every stage (``control_update = "continuous"``), or computed at the
sample instants ``k dt`` and held over ``[k dt, (k+1) dt)`` (``"sampled"``: steps stop at every
sample instant, the rate is smooth between them, and there is no sliding motion).

Faults
------
Each stops only its trajectory, with a reason
(:data:`~ffntsm_cli.engine.adaptive.closed_loop.FAILURES`):

* a stage that is not finite (an unstable trial step) makes the step rejected, never accepted;
* an accepted state that is not finite, beyond :data:`ffntsm_cli.engine.steps.BLOWUP`, outside
  the
  plant's valid region or where ``|b| < B_MIN`` ends the trajectory;
* a step below ``1e-14 max(1, |t|)`` (step-size underflow: "unstable or non-finite step") or
  more than ``max_steps`` attempts ends the trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ffntsm_cli.engine.adaptive.closed_loop import HORIZON, SETTLED, Band, BatchResult
from ffntsm_cli.engine.adaptive.schemes import _dense, _dp5, _norm, _rate, _ros3, _size

#: Chattering: a decaying count of the sign changes of ``s`` at accepted steps (each step
#: multiplies it by ``CHATTER_DECAY``) reaching ``CHATTER`` starts the sliding check.
CHATTER, CHATTER_DECAY = 2.0, 0.8
#: DOPRI5's stiffness test: ``SWITCH`` explicit steps with ``h |lambda| > STIFF``, not
#: interrupted by ``CALM`` steps without, move a trajectory to ROS3; ``h rho(J) < NONSTIFF`` on
#: Rosenbrock steps moves it back by the same rule.
STIFF, NONSTIFF, SWITCH, CALM = 3.25, 1.0, 15, 6
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
#: A step below ``UNDERFLOW * max(1, |t|)`` is a step-size underflow.
UNDERFLOW = 1e-14
#: Sub-step points at which the dense output is probed for a band entry inside a step.
_PROBES = np.array([0.25, 0.5, 0.75, 1.0])
_BISECTIONS = 48


class _Active:
    """The working arrays of the trajectories still running (``idx`` into the batch)."""

    FIELDS = ("idx", "t", "h", "y", "f", "stiff", "count", "calm", "rej", "grid", "k", "u",
              "slide", "rest", "score", "sign", "joint")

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


class _Outcome:
    """Per-trajectory results, filled in as trajectories finish."""

    def __init__(self, loop, n, m):
        self.loop, self.m = loop, m
        self.status = np.full(n, HORIZON, dtype=object)
        self.t_settle = np.full(n, np.nan)
        self.t_end = np.full(n, np.nan)
        self.x_end = np.full((max(m, 2), n), np.nan)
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
        if self.m >= 2:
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
            reason[i] = f"{self.loop.failure(self.status[i])} at t = {self.t_end[i]:.6g} s"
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
    if w.joint is not None:  # per-joint modes (engine.adaptive.joint_sliding)
        groups = loop.groups(w, _dp5, _ros3)
    else:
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
        modes = _sliding_modes if w.joint is None else loop.sliding_modes
        modes(loop, w, acc, after_reject, t_new, y_new, f_new, rtol, atol)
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
    :meth:`~ffntsm_cli.engine.adaptive.closed_loop.ClosedLoop.sliding_rate`. A sliding trajectory is
    projected back after every step and leaves the surface as soon as the condition fails. The
    sliding motion ends at the origin of the error in finite time (its ``e1`` cannot change
    sign on the way): a step across ``e1 = 0`` puts the trajectory at rest there (``e = 0``
    from then on, the law holding it with the equivalent control) instead of stepping around a
    point where the motion is not Lipschitz.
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
    if on.any() and w.joint is not None:
        obs["u"] = loop.sliding_input(tg, ys, w.joint[:, sel], obs["u"])
    elif on.any():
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
