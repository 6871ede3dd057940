"""What an experiment's ``uncertainty:`` section may vary, and its checks against the experiment.

A Monte Carlo study (:mod:`ffntsm_cli.app.robustness`) draws, for every sample, the fields
named in ``uncertainty.vary``. Those it can vary today (:func:`study_paths`):

- ``plant.<field>``: a number of the true plant's parameters. Its valid range is the plugin's
  own field constraint (:class:`~ffntsm_cli.model.params.Bounds`, e.g. ``m > 0``); the
  controllers keep the nominal model (the ``model:`` section, else the plant as written);
- ``initial_state.x1``, ``initial_state.x2``: any real number (the plant's valid region is
  checked per sample: a sample outside it is a failed row, not an error of the file);
- ``parameters.<name>``: a named constant of the expressions (``parameters:``,
  :mod:`ffntsm_cli.config.parameters`), any finite number; the engine reads it per trajectory;
- ``sensor.seed``: the sensor noise's seed, integer draws with ``0 <= seed < 2^63`` (a config
  with ``sensor:``); sample ``k`` sees the noise of its drawn seed.

The other ``sensor:`` fields are part of the study's design but are not drawn per sample yet:
naming one is an error that says so. :func:`uncertainty_problems` is
the experiment's cross-field check of the section: unknown paths (with the closest valid one),
distributions that can never fall in the valid range (by drawing them), and a study of the
plant on the adaptive integrator (whose nominal model must be the plant).
"""

from __future__ import annotations

import math

from ffntsm_cli.model.params import Bounds

#: The path prefixes of the study's design that the schema does not have yet, and why.
NOT_YET = {
    "sensor": "the sensor's fields other than sensor.seed are not drawn per sample yet",
}
INITIAL = ("initial_state.x1", "initial_state.x2")
#: The sensor's noise seed, the one sensor field a study draws.
SENSOR_SEED = "sensor.seed"
#: What a study can vary, in words (the messages).
CAN_VARY = ("plant.<field>, initial_state.x1/x2, parameters.<name> and (with sensor:) "
            "sensor.seed")


def _valid_range(field):
    from ffntsm_cli.config.uncertainty import ValidRange

    for meta in field.metadata:
        if isinstance(meta, Bounds):
            return ValidRange(-math.inf if meta.lo is None else meta.lo,
                              math.inf if meta.hi is None else meta.hi,
                              meta.lo_open, meta.hi_open, integer=False, source=meta.source)
    return ValidRange()


def plant_paths(plant) -> dict[str, tuple]:
    """``plant.<field>`` -> ``(ValidRange, value)`` for every number of a plant's parameters
    (its range the plugin's field constraint)."""
    out = {}
    for name, field in type(plant).model_fields.items():
        value = getattr(plant, name)
        if isinstance(value, float | int) and not isinstance(value, bool):
            out[f"plant.{name}"] = (_valid_range(field), float(value))
    return out


def study_paths(experiment) -> dict[str, tuple]:
    """The paths a study may vary: path -> ``(ValidRange, the file's value)``.

    Parameters
    ----------
    experiment : object
        With ``plant`` (a plant's params) and ``initial_state``.

    Returns
    -------
    dict of str to (ValidRange, float)
    """
    from ffntsm_cli.config.uncertainty import ValidRange

    out = plant_paths(experiment.plant)
    for key in INITIAL:
        out[key] = (ValidRange(), float(getattr(experiment.initial_state, key.split(".")[1])))
    for name, value in (getattr(experiment, "parameters", None) or {}).items():
        out[f"parameters.{name}"] = (ValidRange(source="a named constant"), float(value))
    sensor = getattr(experiment, "sensor", None)
    if sensor is not None:
        out[SENSOR_SEED] = (ValidRange(0, 2.0**63, lo_open=False, integer=True,
                                       source="a noise seed"), float(sensor.seed))
    return out


def varies_constants(spec) -> bool:
    """True when the study draws a named constant (``parameters.*``)."""
    return any(path.startswith("parameters.") for path in spec.distributions())


def varies_seed(spec) -> bool:
    """True when the study draws the sensor noise's seed."""
    return SENSOR_SEED in spec.distributions()


def varies_plant(spec) -> bool:
    """True when the study draws a field of the true plant."""
    return any(path.startswith("plant.") for path in spec.distributions())


def uncertainty_problems(experiment) -> list[tuple[tuple, str]]:
    """The checks of ``uncertainty:`` against the rest of the experiment (module docstring),
    each at ``("uncertainty", "vary", path)``."""
    from ffntsm_cli.config.field_errors import FieldErrors
    from ffntsm_cli.config.uncertainty import draw_samples

    spec = experiment.uncertainty
    if spec is None:
        return []
    if experiment.cases:
        return [(("uncertainty",), "a Monte Carlo study does not combine with cases: it "
                                   "draws the top-level plant's fields")]
    paths = study_paths(experiment)
    problems = []
    for key in spec.vary:
        path = key.strip()
        if path in paths:
            continue
        head = path.split(".", 1)[0]
        if path == SENSOR_SEED:
            problems.append((("vary", key), "sensor.seed needs a sensor: section (a study "
                                            "draws the seed of its noise)"))
        elif head in NOT_YET:
            problems.append((("vary", key), f"{NOT_YET[head]}: a study can vary {CAN_VARY}"))
        else:
            from ffntsm_cli.config.uncertainty import unknown_paths

            (item,) = unknown_paths(spec.model_copy(update={"vary": {key: spec.vary[key]}}),
                                    paths)
            problems.append((item[0], item[1] + f" (a study can vary {CAN_VARY})"))
    known = {k: v for k, v in spec.vary.items() if k.strip() in paths}
    if known:
        small = spec.model_copy(update={"vary": known, "samples": 1})
        try:
            draw_samples(small, {k: r for k, (r, _) in paths.items()},
                         {k: x for k, (_, x) in paths.items()})
        except FieldErrors as exc:
            problems += exc.items
        if varies_plant(small) and experiment.simulation.integrator == "adaptive":
            first = next(k for k in known if k.strip().startswith("plant."))
            problems.append((("vary", first), "a study of the plant keeps the controllers' "
                                              "model at the file's plant, which runs on "
                                              "simulation.integrator rk4 or euler, not "
                                              "adaptive"))
        if varies_constants(small) and experiment.simulation.integrator == "adaptive":
            first = next(k for k in known if k.strip().startswith("parameters."))
            problems.append((("vary", first), "per-sample named constants run on "
                                              "simulation.integrator rk4 or euler, not "
                                              "adaptive"))
    return [(("uncertainty", *path), msg) for path, msg in problems]
