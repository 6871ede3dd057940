"""The ``sensor:`` section (issue 12, "Sensors"; docs/robustness.md#sensors-in-the-loop).

At each control sample the controller sees the measured state ``quantize(x + noise, q)``
(:func:`ffntsm_cli.engine.realistic.measure`) while the plant integrates the true one; the
metrics stay on the true state.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_serializer, model_validator

from ffntsm_cli.engine.realistic import sensor_vector
from ffntsm_cli.model.differentiator import LevantParams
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


def _as_map(v):
    if isinstance(v, (list, tuple)):
        if len(v) != 2:
            raise ValueError(f"give one value per state, [x1, x2] (got {len(v)} values)")
        return {"x1": v[0], "x2": v[1]}
    return v


class LevantEstimator(LevantParams):
    """``estimator: {type: levant, L, lambda1, lambda0}``: Levant's differentiator
    (:mod:`ffntsm_cli.model.differentiator`) gives ``x2`` from the measured ``x1``."""

    type: Literal["levant"]


class SensorConfig(Strict):
    """What the controller measures: ``noise`` (``gaussian``, or ``uniform`` on
    ``[-sqrt(3) std, sqrt(3) std]``, so that ``std`` is its standard deviation either way),
    ``std`` and ``quantization`` per state (``[x1, x2]`` or ``{x1: .., x2: ..}``, each
    ``>= 0``, default 0: exact), and the noise ``seed`` (an integer ``>= 0``): the noise of
    trajectory ``i`` at control sample ``m`` is the counter-based draw ``(seed, i, m, state)``
    of :mod:`ffntsm_cli.model.noise`. ``measured`` (default both) lists the measured states;
    without ``x2`` the controller's ``x2`` is the ``estimator``'s (required then).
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
    estimator: LevantEstimator | None = None
    bandwidth: PerState = Field(default_factory=PerState)

    @model_validator(mode="after")
    def _estimator(self):
        if "x1" not in self.measured:
            raise ValueError("measured: the controller needs x1: measure it "
                             "(sensor.measured: [x1] or [x1, x2])")
        if "x2" not in self.measured and self.estimator is None:
            raise ValueError("measured: the controller needs x2: add sensor.estimator: "
                             "levant or measure x2")
        if "x2" not in self.measured:
            from ffntsm_cli.config.field_errors import FieldErrors

            given = [(f, getattr(self, f).x2) for f in ("std", "quantization")
                     if getattr(self, f).x2 != 0]
            if given:
                raise FieldErrors([((f, "x2"), f"must be 0: x2 is estimated (sensor.measured: "
                                               f"{list(self.measured)}), not measured (got "
                                               f"{v:g})") for f, v in given])
        if "x2" in self.measured and self.estimator is not None:
            raise ValueError("estimator: estimates x2, which sensor.measured lists: drop x2 "
                             "from measured or the estimator")
        return self

    _maps = field_validator("std", "quantization", "bandwidth", mode="before")(classmethod(
        lambda cls, v: _as_map(v)))

    @field_validator("seed", mode="before")
    @classmethod
    def _seed(cls, v):
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**63:
            raise ValueError(f"seed must be a whole number with 0 <= seed < 2^63 (got {v!r})")
        return v

    @model_serializer(mode="wrap")
    def _without_white_bandwidth(self, handler):
        data = handler(self)
        if self.bandwidth.pair() == (0.0, 0.0):  # white noise resolves as before bandwidth
            data.pop("bandwidth", None)
        return data

    def vector(self) -> tuple[float, ...]:
        """``SimulationOptions.sensor``: :func:`ffntsm_cli.engine.realistic.sensor_vector`."""
        e = self.estimator
        levant = None if e is None else (e.L, e.lambda1, e.lambda0)
        tau = tuple(0.0 if f == 0 else 1.0 / (2.0 * math.pi * f) for f in self.bandwidth.pair())
        return tuple(float(v) for v in sensor_vector(self.noise, self.std.pair(),
                                                     self.quantization.pair(), levant, tau))
