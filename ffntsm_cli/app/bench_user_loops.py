"""``ffntsm bench``: the closed loop of Simulation 2 written as a user would, without ffntsm's
engine: the right-hand side the adaptive solvers (scipy, python-control) integrate, and a
plain-Python RK4 loop. Both call ffntsm's pure law and plant functions.
"""

from __future__ import annotations


def user_closed_loop(plant, ctrl, reference, disturbance):
    """The closed loop as a user of python-control or scipy would write it with ffntsm's pure
    functions: ``law_at(t, x1, x2) -> (u, f, b)`` and ``rhs(t, x1, x2) -> (x1', x2')`` on
    floats, through the engine's own steps (:func:`ffntsm_cli.engine.steps.point` and
    :func:`~ffntsm_cli.engine.steps.derivative`)."""
    from ffntsm_cli.engine.steps import derivative, point

    ck, pk = ctrl.kernel(), plant.kernel()
    p, q, law, terms = ck.params, pk.params, ck.law, pk.terms
    d = disturbance.scalar()

    def law_at(t, x1, x2):
        r, dr, ddr = (float(v) for v in reference(t))
        u, _, f, b, _, _ = point(law, terms, terms, p, q, (), (), False, False, False, t, x1,
                                x2, r, dr, ddr)
        return float(u), float(f), float(b)

    def rhs(t, x1, x2):
        u, f, b = law_at(t, x1, x2)
        return derivative(d, (), False, t, x1, x2, f, b, u)

    return law_at, rhs


def python_loop(plant, ctrl, disturbance):
    """The same RK4 loop in plain Python: ffntsm's step, law and plant functions on floats."""
    from ffntsm_cli.engine import steps

    law, terms = ctrl.kernel().law, plant.kernel().terms
    dist = disturbance.scalar()
    point, derivative, advance = steps.point, steps.derivative, steps.advance_held

    def loop(p, q, y1, y2, r, dr, ddr, dt, n):
        for k in range(n):
            t = k * dt
            u, s, f, b, v, _ = point(law, terms, terms, p, q, (), (), False, False, False, t,
                                     y1, y2, r[k], dr[k], ddr[k])
            g1, g2 = derivative(dist, (), False, t, y1, y2, f, b, u)
            y1, y2 = advance(terms, dist, (), q, False, steps.RK4, t, dt, y1, y2, g1, g2, u)
        return y1, y2

    return loop
