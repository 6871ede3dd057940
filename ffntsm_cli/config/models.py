"""Pydantic models of an experiment file.

The plant and controller entries are unions discriminated by ``type``; their members are the
registered plugins (see :mod:`ffntsm_cli.model.registry`), so the schema grows when a plugin is
installed. :func:`experiment_model` builds the model once per process.
"""

from __future__ import annotations

from functools import cache
from typing import Annotated, Any, Literal, Union

from pydantic import (
    Field,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)

from ffntsm_cli.config.ablation import AblationConfig, ablation_problems
from ffntsm_cli.config.checks import cross_field_problems, label_problems
from ffntsm_cli.config.field_errors import FieldErrors
from ffntsm_cli.config.figure_names import FIGURE_FORMATS, bad_figure_names
from ffntsm_cli.config.parameters import validated
from ffntsm_cli.config.sensor import SensorConfig
from ffntsm_cli.config.sweep_grammar import spec_problems
from ffntsm_cli.config.uncertainty import UncertaintyConfig
from ffntsm_cli.engine.options import DELAY_MAX, SimulationOptions
from ffntsm_cli.model import registry
from ffntsm_cli.model.actuator import ActuatorParams
from ffntsm_cli.model.budgets import ADAPTIVE_MAX_STEPS, MIN_RTOL
from ffntsm_cli.model.chattering import DEFAULT_CUTOFF_HZ
from ffntsm_cli.model.errors import ExpressionError
from ffntsm_cli.model.params import Number, Strict, positive
from ffntsm_cli.model.signals import check_disturbance, check_expression, reference_texts

__all__ = ["FieldErrors", "InitialState", "experiment_model"]

FigureKind = Literal["tracking_error", "states", "phase", "control", "spectrum"]
#: Minimum number of steps a horizon must hold.
MIN_STEPS = 10
#: Most steps a single run may take (guards against dt typos such as 1e-9).
MAX_STEPS = 20_000_000


class InitialState(Strict):
    """Initial plant state ``x(0) = (x1, x2)``."""

    x1: Number
    x2: Number


class SimulationConfig(Strict):
    """Integrator settings.

    ``control_update: sampled`` holds the control constant over each step (sampled-data, the
    default); ``continuous`` re-evaluates it at every RK4 stage. ``integrator: adaptive`` takes
    error-controlled steps (:mod:`ffntsm_cli.engine.adaptive`) with the tolerances ``rtol``,
    ``atol``
    and the largest step ``max_step``; ``dt`` is then the spacing of the record (and the
    sampling period with ``control_update: sampled``). ``t_final`` must be a whole number of
    steps ``dt``. The fixed-step integrators ignore
    ``rtol``, ``atol`` and ``max_step``, and configs that do not set them resolve without them.
    """

    integrator: Literal["rk4", "euler", "adaptive"] = "rk4"
    dt: positive("dt", "integrator") = 1e-3
    t_final: positive("t_final", "horizon") = 10.0
    control_update: Literal["sampled", "continuous"] = "sampled"
    record_every: int = Field(default=1, ge=1)
    rtol: positive("rtol", "adaptive integrator") = 1e-6
    atol: positive("atol", "adaptive integrator") = 1e-9
    max_step: positive("max_step", "adaptive integrator") | None = None

    @model_serializer(mode="wrap")
    def _without_unused_tolerances(self, handler):
        data = handler(self)
        if self.integrator != "adaptive":  # fixed-step configs resolve exactly as before
            for name in ("rtol", "atol", "max_step"):
                if name not in self.model_fields_set:
                    data.pop(name, None)
        return data

    @model_validator(mode="after")
    def _steps(self):
        n = self.t_final / self.dt
        if n < MIN_STEPS:
            raise ValueError(
                f"t_final / dt = {n:g}: the horizon must hold at least {MIN_STEPS} steps")
        if n > MAX_STEPS:
            raise ValueError(f"t_final / dt = {n:.10g}: at most {MAX_STEPS} steps are allowed")
        if abs(n - round(n)) > 1e-9 * n:  # the run would stop short of t_final, or pass it
            raise ValueError(f"t_final / dt = {n:.10g}: t_final must be a whole number of "
                             f"steps dt (the run would end at {round(n) * self.dt:g} s)")
        if self.integrator == "adaptive":
            self._adaptive_bounds()
        return self

    def _adaptive_bounds(self):
        """``max_step`` (and, with sampled control, ``dt``) at least
        ``t_final / ADAPTIVE_MAX_STEPS`` (a smaller one could not reach ``t_final`` within the
        step budget) and ``rtol`` at least ``MIN_RTOL``."""
        problems = []
        if self.max_step is not None and self.t_final / self.max_step > ADAPTIVE_MAX_STEPS:
            problems.append((("max_step",), (
                f"t_final / max_step = {self.t_final / self.max_step:.3g} steps exceeds the "
                f"adaptive integrator's step budget of {ADAPTIVE_MAX_STEPS} steps: max_step "
                f"must be at least t_final / {ADAPTIVE_MAX_STEPS} = "
                f"{self.t_final / ADAPTIVE_MAX_STEPS:.3g} s")))
        if self.control_update == "sampled" and self.steps > ADAPTIVE_MAX_STEPS:
            problems.append((("dt",), (  # a step ends at every sample instant
                f"t_final / dt = {self.steps} sample periods exceed the adaptive integrator's "
                f"step budget of {ADAPTIVE_MAX_STEPS} steps (with control_update: sampled a "
                f"step ends at every sample): dt must be at least "
                f"{self.t_final / ADAPTIVE_MAX_STEPS:.3g} s")))
        if self.rtol < MIN_RTOL:
            problems.append((("rtol",), f"must be at least {MIN_RTOL:g} (100 times the machine "
                                        "epsilon, rounded up)"))
        if problems:
            raise FieldErrors(problems)

    @property
    def steps(self) -> int:
        """Number of integration steps."""
        return int(round(self.t_final / self.dt))

    def options(self, **changes):
        """These settings as the engine's
        :class:`~ffntsm_cli.engine.options.SimulationOptions`, with ``changes`` (recording,
        metrics, engine) applied."""
        return SimulationOptions(dt=self.dt, t_final=self.t_final, method=self.integrator,
                                 control_update=self.control_update,
                                 record_every=self.record_every, rtol=self.rtol,
                                 atol=self.atol, max_step=self.max_step, **changes)


class ControlConfig(Strict):
    """When the controller runs (issue 12, "Sampling and delay"; docs/robustness.md).

    ``period`` (s, default ``simulation.dt``) is the control period, a whole multiple of
    ``simulation.dt``: the law is evaluated at the sample instants ``k period`` and its input
    held in between (zero-order hold). ``delay`` (samples, default 0) delays the input: the
    one computed at sample ``k`` is applied from sample ``k + delay`` (before the first one
    arrives, the command is 0). The checks against ``simulation`` are in
    :mod:`ffntsm_cli.config.checks`.
    """

    period: positive("period", "control period, s") | None = None
    delay: int = 0

    @field_validator("delay", mode="before")
    @classmethod
    def _delay(cls, v):
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= DELAY_MAX:
            raise ValueError(f"delay must be a whole number of samples with 0 <= delay <= "
                             f"{DELAY_MAX} (got {v!r})")
        return v

    def steps(self, dt: float) -> int:
        """The period in steps ``dt`` (1 without a ``period``)."""
        return 1 if self.period is None else int(round(self.period / dt))


class MetricsConfig(Strict):
    """How the metrics are defined (the paper does not say: docs/paper-notes.md).

    ``threshold`` is the band on ``|e1|`` for the convergence time; ``mode`` takes the first
    entry into the band or the last exit from it. Every metric is computed on the recorded
    samples (``dt * record_every`` apart). TV (41) and effort use samples ``sample_step`` apart
    (default: every recorded sample; a whole multiple of ``dt * record_every``) inside
    ``window`` (default: the whole run).
    ``effort`` names the definition that the paper tables use; both are always in metrics.csv.
    ``chattering`` adds the chattering columns (:data:`~ffntsm_cli.model.chattering.
    CHATTER_METRICS`) on the same samples; ``chatter_cutoff_hz`` (setting it implies
    ``chattering``; default :data:`~ffntsm_cli.model.chattering.DEFAULT_CUTOFF_HZ`) is the
    cut-off of their energy share, below the Nyquist frequency of those samples
    (docs/robustness.md#chattering-measured). Both off, the resolved config leaves them out.
    """

    threshold: positive("threshold", "metrics") = 0.01
    mode: Literal["first_entry", "last_exit"] = "first_entry"
    sample_step: positive("sample_step", "metrics") | None = None
    window: tuple[Number, Number] | None = None
    effort: Literal["l2_samples", "l2_integral"] = "l2_samples"
    chattering: bool = False
    chatter_cutoff_hz: Number | None = None  # in (0, Nyquist): config.checks._cutoff_problems

    @property
    def chatter(self) -> bool:
        """True when the chattering columns are asked for (either field set)."""
        return self.chattering or self.chatter_cutoff_hz is not None

    @property
    def cutoff_hz(self) -> float:
        """The cut-off of the energy share, Hz (the default when not set)."""
        return DEFAULT_CUTOFF_HZ if self.chatter_cutoff_hz is None else self.chatter_cutoff_hz

    @model_serializer(mode="wrap")
    def _without_chattering_off(self, handler):
        data = handler(self)
        if not self.chattering:  # configs without the option resolve exactly as before
            data.pop("chattering", None)
        if self.chatter_cutoff_hz is None:
            data.pop("chatter_cutoff_hz", None)
        return data

    @field_validator("window")
    @classmethod
    def _window(cls, v):
        if v is not None and not (0 <= v[0] < v[1]):
            raise ValueError("window must be [start, end] with 0 <= start < end")
        return v


def _default_figures() -> dict:
    return {k: f"{k}.png" for k in ("tracking_error", "states", "phase", "control")}


#: Resolution of PNG figures (``output.dpi``) and its allowed range.
DEFAULT_DPI = 200
DPI_RANGE = (50, 1200)


class OutputConfig(Strict):
    """Where results go: the run directory is ``directory/<name>`` unless ``--out`` is given.

    ``figures`` maps each figure kind to its file name under ``figures/``, whose extension
    (``.png``, ``.pdf``, ``.svg``) is its format; ``dpi`` is the resolution of PNG files;
    ``format`` writes every figure once more in that format (``fig3.png`` and ``fig3.pdf``);
    ``timeseries`` turns the per-controller CSV time series on or off.
    """

    directory: str = "results"
    figures: dict[FigureKind, str] = Field(default_factory=_default_figures)
    dpi: int = DEFAULT_DPI
    format: Literal[FIGURE_FORMATS] | None = None
    timeseries: bool = True

    @field_validator("figures")
    @classmethod
    def _figure_names(cls, v):
        bad = bad_figure_names(v)
        if bad:
            raise FieldErrors(bad)
        return v

    @field_validator("dpi", mode="before")
    @classmethod
    def _dpi(cls, v):
        if isinstance(v, bool) or not isinstance(v, int) or not DPI_RANGE[0] <= v <= DPI_RANGE[1]:
            raise ValueError(f"dpi must be an integer from {DPI_RANGE[0]} to {DPI_RANGE[1]} "
                             f"(got {v})")
        return v


def _expression(check_fn):
    """A field validator running ``check_fn(text, names)`` with the names of the experiment's
    ``parameters:`` validated before it (an ExpressionError becomes its message)."""
    def check(v, info):
        names = tuple(info.data.get("parameters") or {})
        try:
            check_fn(v, names)
        except ExpressionError as exc:
            raise ValueError(str(exc)) from None
        return v.strip()

    return check


class Case(Strict):
    """One case of an experiment with ``cases``: a label and the plant fields it changes.

    The runner runs every controller on every case's plant (the top-level ``plant`` with the
    case's ``plant`` fields replaced); the runs are labelled ``<case>.<controller>``.
    """

    label: str = Field(min_length=1, max_length=32, pattern=r"^[A-Za-z0-9_-]+$")
    note: str = ""
    plant: dict[str, Any] = Field(default_factory=dict)

    def plant_config(self, plant):
        """The validated plant config of this case.

        Parameters
        ----------
        plant : PlantParams
            The experiment's top-level ``plant``.

        Returns
        -------
        PlantParams
            ``plant`` with this case's ``plant`` fields replaced.

        Raises
        ------
        pydantic.ValidationError
            For a field the plant refuses (the cross-field check reports it at
            ``cases[i].plant``, so a validated experiment never raises it).
        """
        merged = {**plant.model_dump(by_alias=True), **self.plant}
        return registry.config_model(registry.PLANTS, plant.type).model_validate(merged)


class SweepConfig(Strict):
    """A sweep over config fields (:mod:`ffntsm_cli.config.sweep_grammar`, run by
    :mod:`ffntsm_cli.app.sweep`, ``ffntsm sweep``).

    ``over`` maps a dot path (``controllers.0.alpha1``, ``initial_state.x1``) to its values: a
    list, a number, or a spec string ``linspace(a, b, n)``, ``logspace(a, b, n)`` (exponents,
    as numpy), ``uniform(a, b)`` or ``loguniform(a, b)`` (random mode only). ``grid`` runs the
    product of the axes, ``zip`` pairs equal-length axes, ``random`` draws ``samples`` points
    with ``numpy.random.default_rng(seed)``. ``metric`` is the metric plotted (a numeric
    column of ``metrics.csv``; of an n-joint one when validated with the context
    ``{"joints": names}``, :func:`~ffntsm_cli.config.sweep_grammar.sweep_metrics`).
    """

    mode: Literal["grid", "zip", "random"] = "grid"
    samples: int | None = Field(default=None, ge=1)
    seed: int | None = Field(default=None, ge=0)
    over: dict[str, Any] = Field(min_length=1)
    metric: str = "convergence_time"
    plot: bool = True

    @model_validator(mode="after")
    def _spec(self, info: ValidationInfo):
        problems = spec_problems(self, (info.context or {}).get("joints"))
        if problems:
            raise FieldErrors(problems)
        return self


class EvidenceConfig(Strict):
    """The fixed-time evidence (:mod:`ffntsm_cli.report.evidence`): settling times of every
    controller from ``n`` initial states ``x0 = r (cos phi, sin phi)``, ``r`` log-uniform over
    ``[r_min, r_max]`` and ``phi`` uniform over ``[0, 2 pi)``, drawn with
    ``numpy.random.default_rng(seed)``.

    The settling time is the first entry into ``|e1| <= threshold`` and ``|e2| <= threshold2``
    (interpolated on the adaptive integrator's dense output), within the horizon ``t_max``.
    """

    n: int = Field(default=10_000, ge=1, le=1_000_000)
    r_min: positive("r_min", "evidence") = 1e-2
    r_max: positive("r_max", "evidence") = 1e6
    seed: int = Field(default=0, ge=0)
    threshold: positive("threshold", "evidence band on |e1|") = 1e-3
    threshold2: positive("threshold2", "evidence band on |e2|") = 1e-3
    t_max: positive("t_max", "evidence horizon") = 10.0

    @model_validator(mode="after")
    def _range(self):
        if not self.r_min < self.r_max:
            raise FieldErrors([(("r_max",), f"must exceed r_min = {self.r_min:g}")])
        return self


def _union(group: str):
    # a one-joint file names plants of one joint only: those of n > 1 joints have their own
    # schema (ffntsm_cli.config.joint_models), chosen by the loader from plant.type
    members = tuple(registry.config_model(group, n) for n, cls in registry.plugins(group).items()
                    if getattr(cls, "dof", 1) == 1)
    if len(members) == 1:
        return members[0]
    return Annotated[Union[members], Field(discriminator="type")]  # noqa: UP007


@cache
def experiment_model():
    """Build the :class:`Experiment` model from the registered plugins (cached)."""
    plant_union = _union(registry.PLANTS)
    controller_union = _union(registry.CONTROLLERS)

    class Experiment(Strict):
        """One experiment: a plant, signals, an initial state and the controllers to compare.

        ``paper`` turns on the comparison with the paper's Simulation 2 (Tables 2-3, claims,
        REPRODUCTION.md) or writes Simulation 1's Figure 2 and table (``simulation1``).
        ``cases`` (optional) runs the experiment once per plant variant (:class:`Case`).
        ``sweep`` (optional) is run by ``ffntsm sweep`` (:class:`SweepConfig`).
        ``evidence`` (optional) adds the fixed-time evidence (:class:`EvidenceConfig`).
        ``control`` (optional) samples and delays the controller (:class:`ControlConfig`),
        ``actuator`` (optional) limits, rate-limits, lags and dead-zones its input
        (:class:`~ffntsm_cli.model.actuator.ActuatorParams`), ``sensor`` (optional) gives
        the controller a noisy, quantized measurement of the state
        (:class:`~ffntsm_cli.config.sensor.SensorConfig`); absent, the loop is the ideal
        one (:meth:`run_options`).
        ``model`` (optional, the schema of ``plant``: any plant plugin of the plant's order) is
        the controllers' nominal model, whose ``f`` and ``b`` the laws use while ``plant`` is
        the truth that is integrated; absent, the laws use the plant as written (as do the
        runs of ``cases``, each on its case's plant, unless ``model`` is given).
        ``parameters`` (optional) names constants that ``reference`` and ``disturbance`` may
        use (:mod:`ffntsm_cli.config.parameters`).
        ``uncertainty`` (optional) adds a Monte Carlo study to ``ffntsm run``
        (:mod:`ffntsm_cli.config.uncertainty`, :mod:`ffntsm_cli.app.robustness`).
        ``ablation`` (optional) runs the comparison once per set of non-ideal sections
        (:mod:`ffntsm_cli.config.ablation`, :mod:`ffntsm_cli.app.ablation`).
        """

        # a path component of the run directory: no "/", and no leading "." (".", "..", hidden)
        name: str = Field(pattern=r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*$", max_length=80)
        description: str = ""
        plant: plant_union
        model: plant_union | None = None
        parameters: dict[str, Any] | None = None
        reference: str = "0"
        disturbance: str = "0"
        disturbance_enters: str | None = None
        initial_state: InitialState
        controllers: list[controller_union] = Field(min_length=1, max_length=64)
        cases: list[Case] | None = Field(default=None, min_length=1, max_length=64)
        simulation: SimulationConfig = Field(default_factory=SimulationConfig)
        control: ControlConfig | None = None
        actuator: ActuatorParams | None = None
        sensor: SensorConfig | None = None
        metrics: MetricsConfig = Field(default_factory=MetricsConfig)
        output: OutputConfig = Field(default_factory=OutputConfig)
        paper: Literal["simulation1", "simulation2"] | None = None
        evidence: EvidenceConfig | None = None
        sweep: SweepConfig | None = None
        uncertainty: UncertaintyConfig | None = None
        ablation: AblationConfig | None = None

        # a reference must also have x1d' and x1d'' (eq. (16))
        _ref = field_validator("reference")(_expression(
            lambda v, w: reference_texts(v.strip(), w) if isinstance(v, str)
            else check_expression(v, ("t", *w))))
        _dist = field_validator("disturbance")(_expression(
            lambda v, w: check_disturbance(v.strip(), w) if isinstance(v, str)
            else check_expression(v, ("t", "x1", "x2", *w))))

        @field_validator("disturbance_enters")
        @classmethod
        def _acceleration_only(cls, v):
            if v not in (None, "acceleration"):
                from ffntsm_cli.model.signals import ONE_JOINT_ENTERS
                raise ValueError(ONE_JOINT_ENTERS)
            return v

        @field_validator("parameters", mode="before")
        @classmethod
        def _parameters(cls, v, info):
            return validated(v, info.data.get("plant"))

        @field_validator("controllers")
        @classmethod
        def _unique_labels(cls, v):
            problems = label_problems([c.label for c in v])
            if problems:
                raise FieldErrors(problems)
            return v

        @model_validator(mode="after")
        def _checks(self):
            fields = {n: getattr(self, n) for n in type(self).model_fields}
            problems = cross_field_problems(fields) + ablation_problems(fields)
            if problems:
                raise FieldErrors(problems)
            return self

        @model_serializer(mode="wrap")
        def _without_absent_cases(self, handler):
            data = handler(self)
            if self.cases is None:  # configs without cases resolve exactly as before
                data.pop("cases", None)
            if self.sweep is None:  # and so do configs without a sweep
                data.pop("sweep", None)
            if self.evidence is None:  # or without the fixed-time evidence
                data.pop("evidence", None)
            if self.model is None:  # or without a nominal model
                data.pop("model", None)
            if self.parameters is None:  # or without named constants
                data.pop("parameters", None)
            if self.disturbance_enters is None:  # or without saying where d acts
                data.pop("disturbance_enters", None)
            for name in ("control", "actuator", "sensor"):  # or without the realistic loop
                if getattr(self, name) is None:
                    data.pop(name, None)
            if self.uncertainty is None:  # or without a Monte Carlo study
                data.pop("uncertainty", None)
            if self.ablation is None:  # or without an ablation
                data.pop("ablation", None)
            return data

        def run_options(self, **changes) -> SimulationOptions:
            """:meth:`SimulationConfig.options` with the control period, delay and actuator
            of ``control:`` and ``actuator:`` (an actuator with every part left out is the
            ideal one, None), and ``changes`` applied."""
            c, a, sen = self.control, self.actuator, self.sensor
            ideal = a is None or all(v is None for v in a.model_dump().values())
            return self.simulation.options(
                control_steps=1 if c is None else c.steps(self.simulation.dt),
                control_delay=0 if c is None else c.delay,
                actuator=None if ideal else tuple(float(v) for v in a.vector()),
                sensor=None if sen is None else sen.vector(),
                sensor_seed=0 if sen is None else sen.seed,
                estimator=None if sen is None or sen.estimator is None else sen.estimator.type,
                **changes)

    return Experiment
