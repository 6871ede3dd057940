"""The ``parameters:`` section: named constants of the expressions (issue 12).

``parameters: {D: 1}`` lets ``reference`` and ``disturbance`` name ``D``
(``disturbance: "D*sin(10*x1) + cos(x2)"``), so that a Monte Carlo study can draw it
(``uncertainty.vary: {parameters.D: uniform(0.5, 1.5)}``) like any other field. The engine
keeps the names in the printed expressions and reads their values per trajectory
(:attr:`ffntsm_cli.engine.parameters.ParameterBlock.expression`), so a value never compiles a
kernel of its own.

A name is an identifier that does not start with ``_`` and is not a Python keyword, not a
variable of the expressions (``t``, ``x1``, ``x2``), not a constant or function of the
whitelist (:mod:`ffntsm_cli.model.expressions`: ``pi``, ``e``, ``sin``, ..., and the names the
printer emits, ``arcsin``, ...), and not one of the plant's names: its state and joint names and
the fields of its parameters (``m`` would read as the plant's mass, which it is not). A value
is a finite number.
"""

from __future__ import annotations

import keyword
import math

from ffntsm_cli.model.expressions import CONSTANTS, FUNCTIONS, PRINTED_NAMES
from ffntsm_cli.model.params import parse_number
from ffntsm_cli.model.signals import DISTURBANCE_VARIABLES

#: Longest name, in characters.
MAX_NAME = 40
#: Most constants in one experiment.
MAX_PARAMETERS = 32
#: Names refused whatever the plant: the expressions' variables, constants and functions.
RESERVED = frozenset((*DISTURBANCE_VARIABLES, *CONSTANTS, *FUNCTIONS, *PRINTED_NAMES))


def plant_names(plant) -> set[str]:
    """The names of ``plant`` (a validated plant config, or None) that a constant may not take:
    its state and joint names (those that are identifiers, and ``d<joint>``) and the fields of
    its parameters."""
    if plant is None:
        return set()
    from ffntsm_cli.model import registry

    names = {n for n in type(plant).model_fields if n != "type"}
    cls = registry.plugins(registry.PLANTS).get(getattr(plant, "type", None))
    if cls is not None:
        joints = tuple(getattr(cls, "joints", ()))
        names |= {n for n in (*cls.state_names, *joints, *(f"d{j}" for j in joints))
                  if n.isidentifier()}
    return names


def parameter_problems(values, plant=None) -> list[tuple[tuple, str]]:
    """The problems of a ``parameters:`` map, each at ``(name,)`` (relative to the section).

    Parameters
    ----------
    values : dict
        The section as read (names to numbers).
    plant : object, optional
        The experiment's validated plant config, whose names are refused.

    Returns
    -------
    list of (tuple, str)
    """
    if not isinstance(values, dict):
        return [((), f"parameters must be a map of names to numbers, e.g. {{D: 1}} (got "
                     f"{type(values).__name__})")]
    if len(values) > MAX_PARAMETERS:
        return [((), f"at most {MAX_PARAMETERS} named constants are allowed (got "
                     f"{len(values)})")]
    taken = plant_names(plant)
    problems = []
    for name, value in values.items():
        where = (str(name),)
        if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name) \
                or name.startswith("_") or len(name) > MAX_NAME:
            problems.append((where, f"a name is an identifier of at most {MAX_NAME} characters "
                                    "(letters, digits, '_'), not starting with '_' or a digit, "
                                    "not a Python keyword"))
        elif name in RESERVED:
            problems.append((where, f"{name!r} is a variable, constant or function of the "
                                    f"expressions; choose another name (reserved: "
                                    f"{', '.join(sorted(RESERVED))})"))
        elif name in taken:
            problems.append((where, f"{name!r} is a name of the plant ({', '.join(sorted(taken))}"
                                    "); choose another name"))
        try:
            number(value)
        except ValueError as exc:
            problems.append((where, f"{exc} (got {value!r})"))
    return problems


def number(value) -> float:
    """``value`` as a finite float (a number, a numeric string or a fraction such as
    ``"3/5"``: :func:`ffntsm_cli.model.params.parse_number`), else ValueError."""
    value = parse_number(value)
    if not isinstance(value, int | float) or not math.isfinite(float(value)):
        raise ValueError("must be a finite number")
    return float(value)


def validated(values, plant=None) -> dict[str, float] | None:
    """The section with its values as floats, in the file's order (None stays None).

    Raises
    ------
    FieldErrors
        With :func:`parameter_problems`.
    """
    if values is None:
        return None
    problems = parameter_problems(values, plant)
    if problems:
        from ffntsm_cli.config.field_errors import FieldErrors

        raise FieldErrors(problems)
    return {name: number(v) for name, v in values.items()}
