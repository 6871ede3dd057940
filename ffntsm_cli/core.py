"""The paper's elementary functions, shared by every controller and plant.

All functions are pure and vectorised: they accept floats or numpy arrays and broadcast.

Notation: ``sig^p(z) = |z|^p sign(z)`` (the paper writes ``sign^p z``).
"""

from __future__ import annotations

import numpy as np

#: Conventions for the variable exponents at exactly ``|z| = 1`` (NOTES.md).
#: ``inner``: ``|z| <= 1`` takes the inner branch, as in the proof's eq. (8) (the default);
#: ``midpoint``: the printed formula with ``sign(0) = 0``, i.e. the mean of both branches.
EXPONENT_CONVENTIONS = ("inner", "midpoint")


def sig(z, p):
    """Signed power ``sig^p(z) = |z|^p sign(z)``.

    Parameters
    ----------
    z : float or ndarray
        Argument.
    p : float or ndarray
        Exponent (may vary elementwise). Must be positive where ``z == 0``.

    Returns
    -------
    float or ndarray
        ``|z|**p * sign(z)``; exactly 0 at ``z = 0``.
    """
    return np.abs(z) ** p * np.sign(z)


def variable_exponents(abs_z, m_hi, m_lo, convention: str = "inner"):
    """Variable exponents of Theorem 1 / eq. (16)-(17).

    ``k1 = (m_hi+1)/2 + (m_hi-1)/2 sign(|z|-1)`` and
    ``k2 = (m_lo+1)/2 + (1-m_lo)/2 sign(|z|-1)``: for ``|z| > 1`` the pair is ``(m_hi, 1)``,
    for ``|z| < 1`` it is ``(1, m_lo)``.

    Parameters
    ----------
    abs_z : float or ndarray
        ``|z|`` (``|e1|`` for k1, k2; ``|s|`` for gamma1, gamma2).
    m_hi : float
        Exponent above 1 (``m1`` or ``n1``), ``> 1``.
    m_lo : float
        Exponent below 1 (``m2`` or ``n2``), in ``(0, 1)``.
    convention : {"inner", "midpoint"}
        Value at exactly ``|z| = 1``: ``inner`` uses ``(1, m_lo)`` as eq. (8) does;
        ``midpoint`` evaluates the printed formula with ``sign(0) = 0``.

    Returns
    -------
    (k_hi, k_lo) : tuple of float or ndarray
        The exponents of the ``alpha`` term and of the ``beta`` term.
    """
    abs_z = np.asarray(abs_z, dtype=float)
    if convention == "inner":
        outer = abs_z > 1.0
        k_hi = np.where(outer, m_hi, 1.0)
        k_lo = np.where(outer, 1.0, m_lo)
    elif convention == "midpoint":
        sw = np.sign(abs_z - 1.0)
        k_hi = (m_hi + 1.0) / 2.0 + (m_hi - 1.0) / 2.0 * sw
        k_lo = (m_lo + 1.0) / 2.0 + (1.0 - m_lo) / 2.0 * sw
    else:
        raise ValueError(f"unknown exponent convention {convention!r}; use one of "
                         f"{', '.join(EXPONENT_CONVENTIONS)}")
    return k_hi, k_lo


def sat(x, h):
    """Saturation of eq. (19): ``x`` if ``|x| < h``, else ``h sign(x)``.

    Parameters
    ----------
    x : float or ndarray
        Argument (``+-inf`` saturate to ``+-h``).
    h : float
        Positive level.

    Returns
    -------
    float or ndarray
    """
    return np.clip(x, -h, h)


def sat_singular_term(c, abs_z, p, w, h):
    """``sat(c |z|^(p-1) w, h)`` without NaN at the singular point ``z = 0``.

    This is the saturated term of eq. (18)/(33), ``sat(beta1 k2 |e1|^(k2-1) w, h)``, whose
    multiplier ``|e1|^(k2-1)`` is infinite at ``e1 = 0`` when ``k2 < 1``. The limit is used
    there: ``h sign(c w)`` when ``c w != 0``, and 0 when ``c w == 0``.

    Parameters
    ----------
    c : float or ndarray
        Coefficient (``beta1 k2``), ``>= 0``.
    abs_z : float or ndarray
        ``|e1|``.
    p : float or ndarray
        Exponent (``k2``); ``p - 1 <= 0`` makes the term singular at 0.
    w : float or ndarray
        Velocity factor (``x2`` as printed in (33), or ``e2``).
    h : float
        Saturation level, ``> 0``.

    Returns
    -------
    float or ndarray
    """
    cw = np.asarray(c * w, dtype=float)
    abs_z = np.asarray(abs_z, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        raw = cw * abs_z ** (p - 1.0)
    raw = np.where(cw == 0.0, 0.0, raw)
    raw = np.where(np.isnan(raw), h * np.sign(cw), raw)
    return sat(raw, h)


def smooth_sign(s, lam):
    """Smooth switching function of eq. (29), computed as ``tanh(lambda s / 2)``.

    ``(e^(lambda s) - 1)/(e^(lambda s) + 1)`` is identical but overflows for
    ``lambda s > 709``; tanh does not.

    Parameters
    ----------
    s : float or ndarray
        Sliding variable.
    lam : float
        Slope parameter ``lambda > 0``.

    Returns
    -------
    float or ndarray
        Values in ``[-1, 1]``.
    """
    return np.tanh(0.5 * lam * s)


def switching(s, lam, mode: str):
    """The switching term: ``sign(s)`` or its smooth approximation (29).

    Parameters
    ----------
    s : float or ndarray
        Sliding variable.
    lam : float
        Slope of the smooth approximation (unused for ``sign``).
    mode : {"smooth", "sign"}
        Which function.

    Returns
    -------
    float or ndarray
    """
    if mode == "sign":
        return np.sign(s)
    if mode == "smooth":
        return smooth_sign(s, lam)
    raise ValueError(f"unknown switching mode {mode!r}; use 'smooth' or 'sign'")
