"""The realistic loop's sections of an n-joint file: ``model``, ``control``, ``actuator``,
``sensor`` (issue 13, "the robustness study"; docs/multi_joint.md, section "The realistic
loop").

* ``model``: the controller's nominal model, a plant of the plant's own type (so of its joints)
  with other parameters (the plugin's schema);
* ``control``: the one-joint :class:`~ffntsm_cli.config.models.ControlConfig` (``period`` in
  seconds, a whole multiple of ``simulation.dt``; ``delay`` in samples);
* ``actuator``: the one-joint fields (``limit``, ``rate_limit``, ``lag``, ``dead_zone``), each a
  number (every input) or one per input (a list in joint order or a map by joint name), each
  entry checked by :class:`~ffntsm_cli.model.actuator.ActuatorParams`;
* ``sensor``: ``noise`` (``gaussian`` or ``uniform``), ``std``, ``quantization`` and
  ``bandwidth`` (Hz; 0: white) as ``{x1: .., x2: ..}`` (positions and rates), each a number
  (every joint) or one per joint,
  the noise ``seed``, and ``measured``/``estimator`` as for one joint (one estimator for
  every joint's rate); the noise channel of joint ``j`` is ``2j`` for ``q_j`` and
  ``2j + 1`` for ``q'_j`` (:func:`ffntsm_cli.engine.joint_realistic.channel`).

:func:`realism_problems` checks a raw document's sections and writes their canonical form
(lists in joint order where one value per joint was given); :func:`run_arguments` turns a
validated experiment into the engine's arguments.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_serializer, model_validator

from ffntsm_cli.config.field_errors import FieldErrors
from ffntsm_cli.config.sensor import estimator_entry, measured_check, noise_seed
from ffntsm_cli.model import registry
from ffntsm_cli.model.actuator import ActuatorParams
from ffntsm_cli.model.params import Number, Strict

#: The sections of this module, in the order of issue 13's steps.
SECTIONS = ("model", "control", "actuator", "sensor")
ACTUATOR_FIELDS = ("limit", "rate_limit", "lag", "dead_zone")


def _message(err: dict) -> str:
    if err["type"] == "extra_forbidden":
        return "unknown field (not allowed here)"
    return err["msg"].removeprefix("Value error, ")


def _per_entry(section: dict, path: tuple, joints, plant: str, check, per_joint) -> list:
    """Resolve every list or map of ``section`` to a list of one per joint (in place, with
    :func:`~ffntsm_cli.config.joint_models.per_joint`) and run ``check(one)`` on each joint's
    values; the problems with their paths."""
    problems = []
    for key, value in list(section.items()):
        if isinstance(value, list | dict):
            items, more = per_joint(value, path + (key,), joints, plant)
            problems += more
            if items is not None:
                section[key] = items
    if problems:
        return problems
    seen = set()
    for j, joint in enumerate(joints):
        one = {k: (v[j] if isinstance(v, list) else v) for k, v in section.items()}
        for field, msg in check(one):
            listed = isinstance(section.get(field[0]), list) if field else False
            where = path + field + ((j,) if listed else ())
            text = f"{msg} (joint {joint})" if listed else msg
            if (where, text) not in seen:
                seen.add((where, text))
                problems.append((where, text))
    return problems


def _actuator_check(one: dict) -> list:
    try:
        ActuatorParams.model_validate(one)
    except ValidationError as exc:
        return [(tuple(e["loc"]), _message(e)) for e in exc.errors(include_url=False)]
    return []


def _nonnegative(field: str):
    def check(one: dict) -> list:
        out = []
        for key, v in one.items():
            if key not in ("x1", "x2"):
                out.append(((key,), "unknown field (not allowed here): x1 (positions) or x2 "
                                    "(rates)"))
            elif isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
                out.append(((key,), f"must be a number >= 0 ({field} of the {key} of each "
                                    f"joint; got {v!r})"))
        return out
    return check


def realism_problems(data: dict, joints, plant: str, per_joint) -> list:
    """Check the sections ``model``, ``actuator`` and ``sensor`` of a raw n-joint document and
    write their canonical form into ``data`` (``control`` is the one-joint model's); the
    problems as ``(path, message)``. ``per_joint``:
    :func:`ffntsm_cli.config.joint_models.per_joint` (the messages of a per-joint list)."""
    problems = []
    model = data.get("model")
    if model is not None:
        if not isinstance(model, dict):
            problems.append((("model",), f"must be a mapping: a {plant} (the plant's type) "
                                         "with the controller's parameters"))
        elif model.get("type") != plant:
            problems.append((("model", "type"), f"must be the plant's type {plant!r}: the "
                                                f"controller's model is a plant of the same "
                                                f"type with other parameters"))
    act = data.get("actuator")
    if isinstance(act, dict):
        act = dict(act)
        problems += _per_entry(act, ("actuator",), joints, plant, _actuator_check,
                               per_joint)
        data["actuator"] = act
    sensor = data.get("sensor")
    if isinstance(sensor, dict):
        sensor = dict(sensor)
        for field in ("std", "quantization", "bandwidth"):
            value = sensor.get(field)
            if value is None:
                continue
            if not isinstance(value, dict):
                problems.append((("sensor", field), "give {x1: .., x2: ..} (positions, rates), "
                                                    "each a number (every joint) or one per "
                                                    "joint"))
                continue
            value = dict(value)
            problems += _per_entry(value, ("sensor", field), joints, plant,
                                   _nonnegative(field), per_joint)
            sensor[field] = value
        data["sensor"] = sensor
    return problems


PerJoint = Number | list[Number]


class JointActuatorConfig(Strict):
    """``actuator:`` of an n-joint file: each field a number (every input) or one per input,
    None (absent) for a part that is off (checked by :func:`realism_problems`)."""

    limit: PerJoint | None = None
    rate_limit: PerJoint | None = None
    lag: PerJoint | None = None
    dead_zone: PerJoint | None = None

    def per_input(self, n: int) -> list[dict]:
        """Input ``i``'s ``{limit, rate_limit, lag, dead_zone}``."""
        return [{k: (v[i] if isinstance(v, list) else v) for k in ACTUATOR_FIELDS
                 for v in (getattr(self, k),)} for i in range(n)]

    def is_ideal(self) -> bool:
        """Every part off."""
        return all(getattr(self, k) is None for k in ACTUATOR_FIELDS)


class JointPerState(Strict):
    """``{x1: .., x2: ..}``: positions and rates, each a number (every joint) or one per
    joint."""

    x1: PerJoint = 0.0
    x2: PerJoint = 0.0

    def table(self, n: int) -> np.ndarray:
        """``(n, 2)``: row ``j`` joint ``j``'s position and rate value."""
        cols = [np.broadcast_to(np.asarray(getattr(self, k), float), (n,)) for k in ("x1", "x2")]
        return np.stack(cols, axis=1).copy()

    def largest(self) -> tuple[float, float]:
        """The largest value over the joints on the positions and on the rates."""
        return tuple(float(np.max(np.asarray(getattr(self, k), dtype=float)))
                     for k in ("x1", "x2"))


class JointSensorConfig(Strict):
    """``sensor:`` of an n-joint file (module docstring): white or band-limited noise
    (``bandwidth``, below the control samples' Nyquist frequency); ``measured`` and
    ``estimator`` as for one joint (without ``x2`` in ``measured``, the estimator, one for
    every joint, gives each joint's rate from its measured position)."""

    noise: Literal["gaussian", "uniform"] = "gaussian"
    std: JointPerState = Field(default_factory=JointPerState)
    quantization: JointPerState = Field(default_factory=JointPerState)
    seed: int = 0
    measured: list[Literal["x1", "x2"]] = Field(default_factory=lambda: ["x1", "x2"],
                                                min_length=1, max_length=2)
    estimator: Any = None
    bandwidth: JointPerState = Field(default_factory=JointPerState)

    @model_serializer(mode="wrap")
    def _without_white_bandwidth(self, handler):
        data = handler(self)
        if self.bandwidth.largest() == (0.0, 0.0):  # white noise resolves as before bandwidth
            data.pop("bandwidth", None)
        return data

    def tau(self, n: int) -> np.ndarray:
        """``(n, 2)``: each joint's time constants ``1/(2 pi f)`` (s) of the band-limited
        noise on its position and rate, 0 where the noise is white."""
        f = self.bandwidth.table(n)
        return np.where(f > 0, 1.0 / (2.0 * np.pi * np.where(f > 0, f, 1.0)), 0.0)

    _estimator_entry = field_validator("estimator", mode="before")(classmethod(
        lambda cls, v: estimator_entry(v)))

    @model_validator(mode="after")
    def _measured(self):
        measured_check(self.measured, self.estimator)
        given = [(f, getattr(self, f).x2) for f in ("std", "quantization")
                 if "x2" not in self.measured and np.any(np.asarray(getattr(self, f).x2) != 0)]
        if given:
            raise FieldErrors([((f, "x2"), "must be 0: x2 is estimated (sensor.measured: "
                                           "[x1]), not measured") for f, _ in given])
        return self

    def estimator_tuple(self):
        """``(start, update, x2_index, p)`` of :class:`~ffntsm_cli.engine.joint_realistic.
        JointSensor`, or None."""
        if self.estimator is None:
            return None
        plugin = registry.create(registry.ESTIMATORS, self.estimator)
        start, update = type(plugin).functions()
        return start, update, int(type(plugin).x2_index), np.array(plugin.values(), float)

    _seed = field_validator("seed", mode="before")(classmethod(lambda cls, v: noise_seed(v)))


def is_realistic(experiment) -> bool:
    """Whether an n-joint experiment has any section of this module."""
    return any(getattr(experiment, name, None) is not None for name in SECTIONS)


def run_arguments(experiment, plant_factory) -> tuple[dict, dict]:
    """``(option changes, keyword arguments)`` of
    :func:`~ffntsm_cli.engine.joint_realistic.simulate_joints_realistic` for a validated
    n-joint experiment; ``plant_factory(config)`` builds the model's plant."""
    from ffntsm_cli.engine.joint_realistic import JointSensor, actuator_columns

    n = len(experiment.joints)
    c, a, sen = experiment.control, experiment.actuator, experiment.sensor
    changes = {"control_steps": 1 if c is None else c.steps(experiment.simulation.dt),
               "control_delay": 0 if c is None else c.delay}
    kwargs = {"model": None if experiment.model is None else plant_factory(experiment.model),
              "actuator": None if a is None or a.is_ideal() else actuator_columns(
                  a.per_input(n), n),
              "sensor": None if sen is None else JointSensor(
                  sen.std.table(n), sen.quantization.table(n), sen.noise, sen.seed,
                  sen.estimator_tuple(), sen.tau(n))}
    return changes, kwargs


__all__ = ["SECTIONS", "FieldErrors", "JointActuatorConfig", "JointSensorConfig",
           "is_realistic", "realism_problems", "run_arguments"]
