"""Expressions: exact derivatives, vectorised evaluation, refusal of anything outside the
whitelist."""

import numpy as np
import pytest

from ffntsm_cli.errors import ExpressionError
from ffntsm_cli.signals import Disturbance, Reference, check_expression


def test_reference_derivatives_are_exact():
    ref = Reference("sin(0.5*pi*t)")
    t = np.linspace(0, 10, 101)
    w = 0.5 * np.pi
    r, dr, ddr = ref(t)
    assert np.allclose(r, np.sin(w * t), rtol=0, atol=1e-15)
    assert np.allclose(dr, w * np.cos(w * t), rtol=0, atol=1e-14)
    assert np.allclose(ddr, -w * w * np.sin(w * t), rtol=0, atol=1e-14)


def test_constant_reference_broadcasts():
    r, dr, ddr = Reference("0")(np.zeros(5))
    assert r.shape == dr.shape == ddr.shape == (5,)
    assert not r.any() and not dr.any() and not ddr.any()


def test_disturbance_vectorised():
    d = Disturbance("sin(10*x1) + cos(x2)")
    x1 = np.array([0.0, 0.1, -0.3])
    x2 = np.array([0.0, 2.0, -1.0])
    assert np.allclose(d(0.0, x1, x2), np.sin(10 * x1) + np.cos(x2))


@pytest.mark.parametrize("text,token", [
    ("__import__('os')", "__import__"),
    ("x1.__class__", "Attribute"),
    ("open('f')", "open"),
    ("(lambda: 1)()", "Lambda"),
    ("[t for t in (1,)]", "ListComp"),
    ("t[0]", "Subscript"),
    ("sin(t).real", "Attribute"),
    ("f'{t}'", "JoinedStr"),
    ("2**2**30", "tower"),
    ("t**1000", "exponent"),
    ("1e300*t", "literal"),
    ("sin(t, t)", "one positional"),
    ("t if t else 1", "IfExp"),
    ("'abc'", "numeric"),
])
def test_refused(text, token):
    with pytest.raises(ExpressionError, match=token):
        check_expression(text, ("t",))


def test_unknown_variable_refused_with_allowed_list():
    with pytest.raises(ExpressionError, match=r"name 'x3' is not allowed \(allowed: e, pi, t"):
        check_expression("x3 + t", ("t", "x1", "x2"))


def test_too_long_refused():
    with pytest.raises(ExpressionError, match="characters long"):
        check_expression("t+" * 400 + "t", ("t",))


def test_kernel_source_is_the_printed_numpy_expression():
    from ffntsm_cli.signals import Disturbance, kernel_expression

    d = Disturbance("sin(10*x1) + cos(x2)")
    assert d.kernel_source() == "sin(10*x1) + cos(x2)"
    assert d.scalar()(0.0, 0.3, 0.2) == pytest.approx(float(d(0.0, 0.3, 0.2)), rel=1e-15)
    assert Disturbance("asin(x1) + e**t").kernel_source() == "exp(t) + arcsin(x1)"
    for text in ("__import__('os')", "x1.real", "open(t)", "sin(x1, x2)", "[t]", "'a'"):
        assert kernel_expression(text, ("t", "x1", "x2")) is None, text
