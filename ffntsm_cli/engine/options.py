"""How a run integrates, records, summarises and which engine runs it: one frozen object.

:func:`ffntsm_cli.engine.simulate.simulate` takes the closed loop's pieces (plant, controller,
reference, disturbance, initial states) and a :class:`SimulationOptions`; the options are plain
values (no callables, no arrays), so that one object describes a run whatever drives it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ffntsm_cli.engine.realistic import EST, EST_P, NSENSOR
from ffntsm_cli.model.budgets import ADAPTIVE_MAX_STEPS

#: The integration methods (:data:`ffntsm_cli.engine.simulate.METHODS` maps each to its
#: driver): the fixed-step schemes and the error-controlled one.
METHOD_NAMES = ("rk4", "euler", "adaptive")
#: When the control input is computed: at the sample instants ``k dt`` and held over the step
#: (sampled-data), or at every stage of the integrator.
CONTROL_UPDATES = ("sampled", "continuous")
#: Which fixed-step driver runs the loop (:func:`ffntsm_cli.engine.simulate.simulate`).
ENGINES = ("auto", "kernel", "numpy")
#: Most samples of delay between the controller and the actuator (the delay line's length is
#: one more: :func:`ffntsm_cli.engine.realistic.command`).
DELAY_MAX = 64


@dataclass(frozen=True, kw_only=True)
class SimulationOptions:
    """The settings of one run, in five groups.

    Integration
        ``dt``, ``t_final``, ``method``, ``control_update`` and, for ``method = "adaptive"``
        only, ``rtol``, ``atol``, ``max_step``, ``max_steps`` and ``sliding``.
    Recording
        ``record`` and ``record_every``.
    Metrics
        ``threshold``, ``sample_step`` and ``window`` (used without a record, where the engine
        accumulates the metrics while it runs).
    Engine
        ``engine`` and ``threads``.
    Sampling, delay and actuator (the realistic loop, :mod:`ffntsm_cli.engine.realistic`)
        ``control_steps``, ``control_delay``, ``actuator`` and ``sensor`` (with
        ``sensor_seed``); all at their defaults the
        loop is the ideal one (:attr:`realistic` false).

    Attributes
    ----------
    dt : float
        Step, s (with ``method = "adaptive"``: the spacing of the record and, with sampled
        control, the sampling period; it does not limit the steps).
    t_final : float
        Horizon, s (rounded to a whole number of steps).
    method : {"rk4", "euler", "adaptive"}
        Fixed-step RK4 or explicit Euler, or error-controlled steps per trajectory
        (:mod:`ffntsm_cli.engine.adaptive`).
    control_update : {"sampled", "continuous"}
        Hold ``u`` over each step ``[k dt, (k+1) dt)`` (the default, for every method), or
        re-evaluate it at every stage.
    rtol, atol : float
        Tolerances of the local error (adaptive).
    max_step : float or None
        Largest step, s (adaptive).
    max_steps : int
        Budget of step attempts per trajectory (adaptive).
    sliding : bool
        Follow the sliding motion where the law chatters (adaptive;
        :mod:`ffntsm_cli.engine.adaptive.stepper`).
    record : bool
        True: the full record (a :class:`~ffntsm_cli.engine.results.Trajectory`), the first
        fault raising. False: per-trajectory summaries (a
        :class:`~ffntsm_cli.engine.results.Summary`), memory independent of the number of
        steps, a fault failing its trajectory only (fixed-step methods only).
    record_every : int
        Decimation of the recorded samples, ``>= 1``.
    threshold : float
        Without a record: the band of the convergence times on ``|e1|``.
    sample_step, window : float or None, (float, float) or None
        Without a record: the samples TV and effort are computed on
        (:func:`ffntsm_cli.model.metrics.sample_indices`); ``sample_step`` is a whole multiple
        of the recorded spacing ``dt * record_every`` (its default).
    engine : {"auto", "kernel", "numpy"}
        ``auto``: the compiled kernel when every piece has one, numba is installed and the run
        is not tiny, else the numpy loop; ``kernel``: the kernel or an error saying why not;
        ``numpy``: the numpy loop.
    threads : int or None
        Worker threads of the kernel (default: the usable cores, ``$FFNTSM_THREADS``).
    control_steps : int
        The control period in steps ``dt`` (``control.period / dt``), ``>= 1``: the law is
        evaluated every this many steps and its input held in between (zero-order hold).
    control_delay : int
        Samples between a command and its application, ``0 <= control_delay <=``
        :data:`DELAY_MAX`: the input computed at sample ``k`` is applied from sample
        ``k + control_delay``.
    actuator : tuple of 4 floats or None
        ``(limit, rate_limit, lag, dead_zone)``
        (:func:`ffntsm_cli.model.actuator.actuator_vector`), or None for an ideal actuator.
    sensor : tuple of 17 floats or None
        ``(kind, std_x1, std_x2, q_x1, q_x2, tau_x1, tau_x2, est, x2_index, p_0 .. p_7)``
        (:func:`ffntsm_cli.engine.realistic.sensor_vector`), or None: the controller sees the
        true state.
    sensor_seed : int
        The sensor noise's seed, ``>= 0`` (:mod:`ffntsm_cli.model.noise`).
    estimator : str or None
        The entry point (group ``ffntsm.estimators``) of the estimator whose parameters the
        sensor vector holds, or None: Levant's differentiator when the vector estimates ``x2``
        (:func:`ffntsm_cli.engine.realistic.estimator_functions`).

    Raises
    ------
    ValueError
        On construction, naming the field and its allowed values.
    """

    dt: float
    t_final: float
    method: str = "rk4"
    control_update: str = "sampled"
    rtol: float = 1e-6
    atol: float = 1e-9
    max_step: float | None = None
    max_steps: int = ADAPTIVE_MAX_STEPS
    sliding: bool = True
    record: bool = True
    record_every: int = 1
    threshold: float = 0.01
    sample_step: float | None = None
    window: tuple[float, float] | None = None
    engine: str = "auto"
    threads: int | None = None
    control_steps: int = 1
    control_delay: int = 0
    actuator: tuple[float, float, float, float] | None = None
    sensor: tuple[float, ...] | None = None
    sensor_seed: int = 0
    estimator: str | None = None

    def __post_init__(self):
        for name, allowed in (("method", METHOD_NAMES), ("control_update", CONTROL_UPDATES),
                              ("engine", ENGINES)):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"unknown {name} {value!r}; use one of {', '.join(allowed)}")
        for name in ("dt", "t_final", "rtol", "atol"):
            value = getattr(self, name)
            try:
                ok = math.isfinite(float(value)) and float(value) > 0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if int(self.record_every) != self.record_every or self.record_every < 1:
            raise ValueError(f"record_every must be a whole number >= 1, got "
                             f"{self.record_every!r}")
        object.__setattr__(self, "record_every", int(self.record_every))
        for name, lo, hi in (("control_steps", 1, None), ("control_delay", 0, DELAY_MAX)):
            value = getattr(self, name)
            if int(value) != value or value < lo or (hi is not None and value > hi):
                raise ValueError(f"{name} must be a whole number >= {lo}"
                                 + ("" if hi is None else f" and <= {hi}") + f", got {value!r}")
            object.__setattr__(self, name, int(value))
        if self.actuator is not None:
            object.__setattr__(self, "actuator", tuple(float(v) for v in self.actuator))
            if len(self.actuator) != 4:
                raise ValueError("actuator must be (limit, rate_limit, lag, dead_zone)")
        if self.sensor is not None:
            object.__setattr__(self, "sensor", tuple(float(v) for v in self.sensor))
            if len(self.sensor) != NSENSOR or self.sensor[0] not in (1.0, 2.0) or min(
                    self.sensor[1:EST_P]) < 0:
                raise ValueError(f"sensor must be {NSENSOR} floats (kind 1 or 2, std_x1, "
                                 "std_x2, q_x1, q_x2, tau_x1, tau_x2, est, x2_index, each >= 0, "
                                 "then the estimator's parameters): sensor_vector()")
        if self.estimator is not None and (self.sensor is None or self.sensor[EST] == 0):
            raise ValueError("estimator: names the estimator of a sensor vector that estimates "
                             "x2 (sensor_vector(estimator=...))")
        if int(self.sensor_seed) != self.sensor_seed or not 0 <= self.sensor_seed < 2**63:
            raise ValueError(f"sensor_seed must be a whole number >= 0, got "
                             f"{self.sensor_seed!r}")
        object.__setattr__(self, "sensor_seed", int(self.sensor_seed))
        if self.realistic and (self.method == "adaptive" or self.control_update != "sampled"):
            raise ValueError("control_steps, control_delay, actuator and sensor run on the "
                             "fixed-step integrators (rk4, euler) with control_update "
                             "'sampled'")

    def replace(self, **changes) -> SimulationOptions:
        """A copy with ``changes`` applied (checked again)."""
        return dataclasses.replace(self, **changes)

    @property
    def realistic(self) -> bool:
        """True when the loop samples, delays or shapes the input (:attr:`control_steps`
        other than 1, a :attr:`control_delay`, an :attr:`actuator`, a :attr:`sensor`): the
        realistic loop of
        :mod:`ffntsm_cli.engine.realistic`; false is the ideal loop, operation for operation."""
        return (self.control_steps != 1 or self.control_delay != 0 or self.actuator is not None
                or self.sensor is not None)

    @property
    def steps(self) -> int:
        """The number of steps ``dt`` in the horizon (``t_final / dt``, rounded)."""
        return int(round(self.t_final / self.dt))
