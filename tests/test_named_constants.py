"""Named constants of the expressions (``parameters:``, issue 12) in the engine.

A batch whose trajectories have their own values of a constant gives, trajectory by
trajectory, the run whose expression has that value written as a literal (a different text,
printed by sympy on its own): on the kernel and on the numpy loop, with one kernel for every
value, in the disturbance and in the reference."""

import numpy as np
import pytest

from ffntsm_cli.engine import kernels
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.parameters import ParameterBlock
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model.signals import Disturbance, Reference
from tests.test_kernels import PEND, SIN_REF, controller

OPTS = dict(dt=1e-3, t_final=1.5)
VALUES = (0.5, 1.0, 1.5, 3.0)
X0 = np.array([[0.3, -0.2]] * len(VALUES))
#: The literal runs, the truth of both engines' batches, on the numpy loop: on the kernel each
#: literal would be a kernel of its own, compiled for this comparison alone (issue 15); that a
#: literal disturbance's kernel equals the numpy loop is tests/test_kernels.py's.
LITERAL = SimulationOptions(engine="numpy", **OPTS)


def _literal(text: str, name: str, value: float) -> str:
    return text.replace(name, f"({value!r})")


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_disturbance_constant_per_trajectory_equals_literal_runs(engine):
    text = "D*sin(10*x1) + cos(x2)"
    dist = Disturbance(text, {"D": 1.0})
    ctrl = controller("proposed")
    block = ParameterBlock.of(ctrl, PEND, len(VALUES), constants=dist.values,
                              constant_rows=np.array(VALUES)[:, None])
    opts = SimulationOptions(engine=engine, **OPTS)
    batch = simulate(PEND, ctrl, SIN_REF, dist, X0, opts, parameters=block)
    for i, v in enumerate(VALUES):
        one = simulate(PEND, ctrl, SIN_REF, Disturbance(_literal(text, "D", v)), X0[i], LITERAL)
        for name in ("x1", "x2", "u"):
            np.testing.assert_allclose(batch.column(name, i), one.column(name), rtol=1e-9,
                                       atol=1e-12)
    # the values matter: the seam is not a no-op
    assert np.max(np.abs(batch.column("u", 0) - batch.column("u", 3))) > 1e-2


def test_one_kernel_for_every_value(monkeypatch):
    """Four values, one compiled module: its name does not depend on the values, and the
    loader is asked for one combination only."""
    dist = Disturbance("D*sin(10*x1) + cos(x2)", {"D": 1.0})
    ctrl = controller("proposed")
    calls = []
    real = kernels.load

    def counting(*args, **kw):
        module, note = real(*args, **kw)
        calls.append(module.__name__)
        return module, note

    monkeypatch.setattr(kernels, "load", counting)
    opts = SimulationOptions(engine="kernel", record=False, **OPTS)
    for v in VALUES:
        block = ParameterBlock.of(ctrl, PEND, 2, constants=dist.values,
                                  constant_rows=np.array([[v], [2 * v]]))
        simulate(PEND, ctrl, SIN_REF, dist, X0[:2], opts, parameters=block)
    assert len(calls) == len(VALUES) and len(set(calls)) == 1


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
def test_reference_constant_per_trajectory_equals_literal_runs(engine):
    """A reference reading a varied constant: each trajectory tracks its own reference."""
    text = "A*sin(0.5*pi*t)"
    ref = Reference(text, {"A": 0.2})
    dist = Disturbance("0.1*sin(t)", {"A": 0.2})
    ctrl = controller("proposed")
    values = (0.1, 0.2, 0.1)
    block = ParameterBlock.of(ctrl, PEND, 3, constants=dist.values,
                              constant_rows=np.array(values)[:, None])
    opts = SimulationOptions(engine=engine, **OPTS)
    batch = simulate(PEND, ctrl, ref, dist, X0[:3], opts, parameters=block)
    for i, v in enumerate(values):
        one = simulate(PEND, ctrl, Reference(_literal(text, "A", v)), Disturbance("0.1*sin(t)"),
                       X0[i], LITERAL)
        for name in ("x1", "e1", "u"):
            np.testing.assert_allclose(batch.column(name, i), one.column(name), rtol=1e-9,
                                       atol=1e-12)
    assert np.max(np.abs(batch.column("x1", 0) - batch.column("x1", 1))) > 1e-2


def test_without_rows_the_file_values_are_used():
    """No block: every trajectory runs with the file's values: ``D*sin(x1)`` with ``D = 2``
    gives the run of ``2.0*sin(x1)`` (one product either way) to 1e-12 on the numpy loop."""
    opts = SimulationOptions(engine="numpy", **OPTS)
    ctrl = controller("proposed")
    a = simulate(PEND, ctrl, SIN_REF, Disturbance("D*sin(x1)", {"D": 2.0}), X0[0], opts)
    b = simulate(PEND, ctrl, SIN_REF, Disturbance("2.0*sin(x1)"), X0[0], opts)
    np.testing.assert_allclose(a.column("u"), b.column("u"), rtol=1e-12, atol=1e-14)


def test_signals_with_different_constants_are_refused():
    with pytest.raises(ValueError, match="different named constants"):
        simulate(PEND, controller("proposed"), Reference("A*t", {"A": 1.0}),
                 Disturbance("B*x1", {"B": 1.0}), X0[0], SimulationOptions(**OPTS))
