"""The ``ablation:`` section: the comparison run once per set of non-idealities.

A file with non-ideal sections (``model``, ``uncertainty``, ``sensor``, ``control``,
``actuator``) can ask for the comparison under each of them alone and under all of them,
beside the ideal loop::

    ablation:
      conditions: [ideal, uncertainty, sensor, control, actuator, all]   # the default
      samples: 100          # Monte Carlo samples of a condition with randomness

A condition is ``ideal`` (every non-ideal section removed), ``all`` (the file as written) or
the name of one section, or a list of sections kept together (``[sensor, control]``); every
section it names must be in the file. :mod:`ffntsm_cli.app.ablation` runs them.
"""

from __future__ import annotations

from pydantic import Field, field_validator

from ffntsm_cli.model.params import Strict

#: The sections an ablation switches on and off, in the order conditions are named.
SECTIONS = ("model", "uncertainty", "sensor", "control", "actuator")
#: Most conditions, and most samples per condition.
MAX_CONDITIONS = 16
MAX_SAMPLES = 100_000


def condition_name(condition) -> str:
    """The condition's name in the tables: ``ideal``, ``all``, a section, or ``a+b``."""
    return condition if isinstance(condition, str) else "+".join(condition)


class AblationConfig(Strict):
    """Which conditions to run (module docstring) and how many samples each takes.

    ``conditions`` defaults to ``ideal``, each non-ideal section of the file alone, and
    ``all``. ``samples`` (default: ``uncertainty.samples``, else 100) is the number of Monte
    Carlo samples of a condition with randomness (``uncertainty``, or sensor noise: then each
    sample is another realisation of the noise); a condition without randomness runs once.
    """

    conditions: list[str | list[str]] | None = Field(default=None, min_length=1,
                                                     max_length=MAX_CONDITIONS)
    samples: int | None = Field(default=None, ge=1, le=MAX_SAMPLES)

    @field_validator("conditions")
    @classmethod
    def _names(cls, v):
        if v is None:
            return v
        allowed = ("ideal", "all", *SECTIONS)
        for c in v:
            for name in [c] if isinstance(c, str) else c:
                if name not in allowed or (not isinstance(c, str) and name in ("ideal", "all")):
                    raise ValueError(f"unknown condition {name!r}: use ideal, all, one of "
                                     f"{', '.join(SECTIONS)} or a list of them")
        names = [condition_name(c) for c in v]
        if len(set(names)) != len(names):
            raise ValueError("a condition is named twice")
        return v


def ablation_problems(data: dict) -> list[tuple[tuple, str]]:
    """``(path, message)`` for every condition naming a section the file does not have."""
    ab = data.get("ablation")
    if ab is None or ab.conditions is None:
        return [] if ab is None or present_sections(data) else [
            (("ablation",), "the file has no non-ideal section (one of "
                            f"{', '.join(SECTIONS)}) to switch off")]
    have = present_sections(data)
    out = []
    for i, c in enumerate(ab.conditions):
        for name in [c] if isinstance(c, str) else c:
            if name in SECTIONS and name not in have:
                out.append((("ablation", "conditions", i),
                            f"{name!r} is not a section of this file (it has: "
                            f"{', '.join(have) or 'none'})"))
    return out


def present_sections(data: dict) -> list[str]:
    """The non-ideal sections that the validated experiment's fields ``data`` hold."""
    return [s for s in SECTIONS if data.get(s) is not None]


def conditions_of(ablation: AblationConfig, data: dict) -> list[str | list[str]]:
    """The conditions to run: those written, else ideal, each section alone, all."""
    if ablation.conditions is not None:
        return list(ablation.conditions)
    return ["ideal", *present_sections(data), "all"]


def kept_sections(condition, data: dict) -> list[str]:
    """The non-ideal sections a condition keeps."""
    if condition == "ideal":
        return []
    if condition == "all":
        return present_sections(data)
    return [condition] if isinstance(condition, str) else list(condition)
