"""The ``sensor:`` section (issue 12, "Sensors"; docs/robustness.md#sensors-in-the-loop).

At each control sample the controller sees the measured state ``quantize(x + noise, q)``
(:func:`ffntsm_cli.engine.realistic.measure`) while the plant integrates the true one; the
metrics stay on the true state.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import (
    BaseModel,
    Field,
    ValidationError,
    field_validator,
    model_serializer,
    model_validator,
)

from ffntsm_cli.config.field_errors import FieldErrors
from ffntsm_cli.engine.realistic import sensor_vector
from ffntsm_cli.model import registry
from ffntsm_cli.model.estimators.base import MAX_PARAMS
from ffntsm_cli.model.params import Strict, between

SRC = "sensor"


def _nonnegative(name: str):
    return between(name, 0.0, None, SRC, lo_open=False)


class PerState(Strict):
    """A value per state, ``{x1: .., x2: ..}`` (each ``>= 0``, default 0); a list
    ``[v1, v2]`` is read as the same."""

    x1: _nonnegative("x1") = 0.0
    x2: _nonnegative("x2") = 0.0

    def pair(self) -> tuple[float, float]:
        """``(x1, x2)``."""
        return float(self.x1), float(self.x2)

    def largest(self) -> tuple[float, float]:
        """The largest value over the joints on ``x1`` and on ``x2``: of the one joint,
        :meth:`pair` (the n-joint ``JointPerState.largest`` has the same meaning)."""
        return self.pair()


def _as_map(v):
    if isinstance(v, (list, tuple)):
        if len(v) != 2:
            raise ValueError(f"give one value per state, [x1, x2] (got {len(v)} values)")
        return {"x1": v[0], "x2": v[1]}
    return v


def _message(err: dict) -> str:
    if err["type"] == "missing":
        return "required field is missing"
    if err["type"] == "extra_forbidden":
        return "unknown field (not allowed here)"
    return err["msg"].removeprefix("Value error, ")


def measured_check(measured, estimator) -> None:
    """``sensor.measured`` against ``sensor.estimator`` (ValueError): ``x1`` measured, and
    ``x2`` either measured or estimated, not both."""
    if "x1" not in measured:
        raise ValueError("measured: the controller needs x1: measure it "
                         "(sensor.measured: [x1] or [x1, x2])")
    if "x2" not in measured and estimator is None:
        raise ValueError("measured: the controller needs x2: add sensor.estimator: "
                         "levant or measure x2")
    if "x2" in measured and estimator is not None:
        raise ValueError("estimator: estimates x2, which sensor.measured lists: drop x2 "
                         "from measured or the estimator")


def noise_seed(v):
    """A noise seed: a whole number with ``0 <= seed < 2^63`` (else ValueError)."""
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**63:
        raise ValueError(f"seed must be a whole number with 0 <= seed < 2^63 (got {v!r})")
    return v


def estimator_entry(v):
    """``sensor.estimator``: ``{type: NAME, ...}`` validated by the ``Params`` of the plugin
    ``NAME`` of the entry-point group ``ffntsm.estimators``
    (:mod:`ffntsm_cli.model.estimators.base`; ``levant``: Levant's differentiator,
    ``high_gain``: the linear high-gain observer), or None.

    Raises
    ------
    FieldErrors
        One ``(path, message)`` per problem, the path inside the entry (``("type",)``,
        ``("L",)``...).
    """
    if v is None or isinstance(v, BaseModel):
        return v
    if not isinstance(v, dict):
        raise ValueError(f"give {{type: NAME, ...}}, NAME one of "
                         f"{', '.join(registry.plugins(registry.ESTIMATORS))} (got {v!r})")
    known = registry.plugins(registry.ESTIMATORS)
    if "type" not in v:
        raise FieldErrors([(("type",), f"required field is missing (one of "
                                       f"{', '.join(known)})")])
    name = v["type"]
    if not isinstance(name, str) or name not in known:
        raise FieldErrors([(("type",), f"unknown type {name!r}"
                                       f"{registry.suggestion(name, registry.ESTIMATORS)} "
                                       f"(known: {', '.join(known)})")])
    cls = known[name]
    bad = cls.declaration_problems()
    if bad:
        raise FieldErrors([(("type",), f"the estimator plugin {name!r} cannot run: "
                                       + "; ".join(bad))])
    try:
        config = registry.config_model(registry.ESTIMATORS, name).model_validate(v)
    except ValidationError as exc:
        raise FieldErrors([(tuple(err["loc"]), _message(err))
                           for err in exc.errors(include_url=False)]) from None
    n = len(cls(config).values())
    if n > MAX_PARAMS:
        raise FieldErrors([(("type",), f"the estimator plugin {name!r} has {n} parameters, "
                                       f"at most {MAX_PARAMS}")])
    return config


class SensorConfig(Strict):
    """What the controller measures: ``noise`` (``gaussian``, or ``uniform`` on
    ``[-sqrt(3) std, sqrt(3) std]``, so that ``std`` is its standard deviation either way),
    ``std`` and ``quantization`` per state (``[x1, x2]`` or ``{x1: .., x2: ..}``, each
    ``>= 0``, default 0: exact), and the noise ``seed`` (an integer ``>= 0``): the noise of
    trajectory ``i`` at control sample ``m`` is the counter-based draw ``(seed, i, m, state)``
    of :mod:`ffntsm_cli.model.noise`. ``measured`` (default both) lists the measured states;
    without ``x2`` the controller's ``x2`` is the ``estimator``'s (required then;
    :func:`estimator_entry`).
    ``bandwidth`` (Hz per state, default 0: white) band-limits the noise: each state's draws
    go through a first-order low-pass filter of that corner frequency that keeps the variance
    (:func:`~ffntsm_cli.model.noise.lowpass_update`); it must stay below the Nyquist frequency
    of the control samples (checked with ``control.period``)."""

    noise: Literal["gaussian", "uniform"] = "gaussian"
    std: PerState = Field(default_factory=PerState)
    quantization: PerState = Field(default_factory=PerState)
    seed: int = 0
    measured: list[Literal["x1", "x2"]] = Field(default_factory=lambda: ["x1", "x2"],
                                                min_length=1, max_length=2)
    estimator: Any = None
    bandwidth: PerState = Field(default_factory=PerState)

    @model_validator(mode="after")
    def _estimator(self):
        measured_check(self.measured, self.estimator)
        if "x2" not in self.measured:
            given = [(f, getattr(self, f).x2) for f in ("std", "quantization")
                     if getattr(self, f).x2 != 0]
            if given:
                raise FieldErrors([((f, "x2"), f"must be 0: x2 is estimated (sensor.measured: "
                                               f"{list(self.measured)}), not measured (got "
                                               f"{v:g})") for f, v in given])
        return self

    _estimator_entry = field_validator("estimator", mode="before")(classmethod(
        lambda cls, v: estimator_entry(v)))

    _maps = field_validator("std", "quantization", "bandwidth", mode="before")(classmethod(
        lambda cls, v: _as_map(v)))

    _seed = field_validator("seed", mode="before")(classmethod(lambda cls, v: noise_seed(v)))

    @model_serializer(mode="wrap")
    def _without_white_bandwidth(self, handler):
        data = handler(self)
        if self.bandwidth.pair() == (0.0, 0.0):  # white noise resolves as before bandwidth
            data.pop("bandwidth", None)
        return data

    def estimator_plugin(self):
        """The estimator plugin's instance (:mod:`ffntsm_cli.model.estimators.base`), or
        None without an estimator."""
        e = self.estimator
        return None if e is None else registry.create(registry.ESTIMATORS, e)

    def vector(self) -> tuple[float, ...]:
        """``SimulationOptions.sensor``: :func:`ffntsm_cli.engine.realistic.sensor_vector`."""
        plugin = self.estimator_plugin()
        est = None if plugin is None else (type(plugin).x2_index, plugin.values())
        tau = tuple(0.0 if f == 0 else 1.0 / (2.0 * math.pi * f) for f in self.bandwidth.pair())
        return tuple(float(v) for v in sensor_vector(self.noise, self.std.pair(),
                                                     self.quantization.pair(), None, tau,
                                                     estimator=est))
