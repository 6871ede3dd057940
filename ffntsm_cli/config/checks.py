"""The checks across the fields of an experiment, each with the path of the field it concerns.

:data:`CROSS_CHECKS` lists them with the fields each one reads; the schema's validator runs
them all (:class:`~ffntsm_cli.config.models.FieldErrors`), and after a failed validation the
loader runs :func:`cross_field_problems` on the fields that are valid on their own
(:func:`validated_parts`), so that one report holds every error.
"""

from __future__ import annotations

from pydantic import ValidationError

from ffntsm_cli.model import registry


def case_plants(experiment) -> tuple[list, list[tuple[tuple, str]]]:
    """``(plants, problems)``: each case's plant (None where its fields are refused) and the
    problems of the labels (unique) and of the plant fields (the type unchanged, the fields
    the plant takes), at their paths; one joint and n joints alike."""
    plants, problems, seen = [], [], set()
    for i, case in enumerate(experiment.cases or []):
        if case.label in seen:
            problems.append((("cases", i, "label"), f"case labels must be unique; "
                                                   f"{case.label!r} repeats"))
        seen.add(case.label)
        plants.append(None)
        if case.plant.get("type", experiment.plant.type) != experiment.plant.type:
            problems.append((("cases", i, "plant", "type"),
                             "a case cannot change the plant type"))
            continue
        try:
            plants[-1] = registry.create(registry.PLANTS, case.plant_config(experiment.plant))
        except ValidationError as exc:
            for err in exc.errors(include_url=False):
                msg = ("unknown field (not allowed here)" if err["type"] == "extra_forbidden"
                       else err["msg"].removeprefix("Value error, "))
                problems.append((("cases", i, "plant", *err["loc"]), msg))
    return plants, problems


def _case_problems(experiment) -> list[tuple[tuple, str]]:
    """Every case's label, plant fields and initial state (in the case's plant's region)."""
    plants, problems = case_plants(experiment)
    for i, plant in enumerate(plants):
        msg = None if plant is None else plant.validate_initial_state(
            experiment.initial_state.x1, experiment.initial_state.x2)
        if msg:
            problems.append((("cases", i, "plant"), msg))
    return problems


def _paper_problems(experiment) -> list[tuple[tuple, str]]:
    """What the ``paper:`` and ``evidence:`` sections require of the rest of the experiment."""
    problems = []
    if experiment.cases:  # these reports are about the top-level plant only
        if experiment.evidence is not None:
            problems.append((("evidence",), "the fixed-time evidence does not combine with "
                                           "cases: run one experiment per plant"))
        if experiment.paper == "simulation2":
            problems.append((("paper",), "paper: simulation2 does not combine with cases: "
                                        "the comparison is on the paper's plant"))
    if experiment.paper == "simulation1":
        if experiment.plant.type != "sliding_dynamics":
            problems.append((("plant", "type"),
                             "paper: simulation1 runs the sliding dynamics (27): "
                             "the plant type must be sliding_dynamics"))
        if [c.type for c in experiment.controllers] != ["open_loop"]:
            problems.append((("controllers",),
                             "paper: simulation1 runs the sliding dynamics with u = 0: "
                             "exactly one controller, of type open_loop"))
    return problems


def _case_and_paper_problems(experiment) -> list[tuple[tuple, str]]:
    return _case_problems(experiment) + _paper_problems(experiment)


def _initial_state_problems(experiment) -> list[tuple[tuple, str]]:
    plant = registry.create(registry.PLANTS, experiment.plant)
    msg = plant.validate_initial_state(experiment.initial_state.x1, experiment.initial_state.x2)
    return [(("initial_state", "x1"), msg)] if msg else []


def _sampling_problems(experiment) -> list[tuple[tuple, str]]:
    problems, m, sim = [], experiment.metrics, experiment.simulation
    if m.sample_step is not None:
        # the metrics are computed on the record, whose samples are dt * record_every apart
        spacing = sim.dt * sim.record_every
        ratio = m.sample_step / spacing
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            what = (f"simulation.dt = {sim.dt:g}" if sim.record_every == 1 else
                    f"the recorded spacing simulation.dt * simulation.record_every = "
                    f"{spacing:g}")
            problems.append((("metrics", "sample_step"), f"must be a whole multiple of {what}"))
    problems += _cutoff_problems(m, sim)
    if m.window is not None and m.window[1] > sim.t_final + 1e-12:
        problems.append((("metrics", "window"),
                         f"must end at or before simulation.t_final = {sim.t_final:g}"))
    return problems


def _cutoff_problems(m, sim) -> list[tuple[tuple, str]]:
    """The chattering cut-off below the Nyquist frequency of the samples it is computed on
    (``sample_step`` apart, else the record's ``dt * record_every``)."""
    if not m.chatter:
        return []
    spacing = m.sample_step if m.sample_step is not None else sim.dt * sim.record_every
    nyquist = 0.5 / spacing
    if 0 < m.cutoff_hz < nyquist * (1 - 1e-12):
        return []
    which = ("metrics.sample_step" if m.sample_step is not None else "simulation.dt"
             if sim.record_every == 1 else "simulation.dt * simulation.record_every")
    told = (f"got {m.cutoff_hz:g}" if m.chatter_cutoff_hz is not None else
            f"the default {m.cutoff_hz:g} Hz is not: set it")
    return [(("metrics", "chatter_cutoff_hz"),
             f"must be in (0, {nyquist:g}) Hz, below the Nyquist frequency 1/(2 * {which}) "
             f"= 1/(2 * {spacing:g} s) of the samples ({told})")]


def _order(plant) -> str:
    return "first" if plant.first_order else "second"


def _model_problems(experiment) -> list[tuple[tuple, str]]:
    """The nominal model (``model:``): of the plant's order, on a fixed-step integrator, and
    not with the paper's reports or the fixed-time evidence (which run the plant itself)."""
    model = experiment.model
    if model is None:
        return []
    truth = registry.create(registry.PLANTS, experiment.plant)
    nominal = registry.create(registry.PLANTS, model)
    if bool(nominal.first_order) != bool(truth.first_order):
        return [(("model", "type"), f"{model.type!r} is a {_order(nominal)}-order plant and "
                                    f"plant {experiment.plant.type!r} a {_order(truth)}-order "
                                    f"one: the model must have the plant's order")]
    problems = []
    differs = model != experiment.plant or bool(experiment.cases)
    if differs and experiment.simulation.integrator == "adaptive":
        problems.append((("model",), "a model other than the plant runs on "
                                     "simulation.integrator rk4 or euler, not adaptive"))
    for name in ("paper", "evidence"):
        if differs and getattr(experiment, name) is not None:
            problems.append((("model",), f"a model other than the plant does not combine "
                                         f"with {name}: (it runs the plant itself)"))
    return problems


def _stateful_problems(experiment) -> list[tuple[tuple, str]]:
    """A controller's states as the engine carries them (one initial value per name, the
    discrete ones named apart: :func:`~ffntsm_cli.engine.parameters.controller_state`,
    :func:`~ffntsm_cli.engine.parameters.discrete_state`); a controller with a state
    (super_twisting) runs on rk4 or euler only."""
    from ffntsm_cli.engine.parameters import controller_state, discrete_state

    adaptive = experiment.simulation.integrator == "adaptive"
    problems = []
    for i, c in enumerate(experiment.controllers):
        ctrl = registry.create(registry.CONTROLLERS, c)
        for states in (controller_state, discrete_state):
            try:
                states(ctrl, 1)
            except ValueError as exc:
                problems.append((("controllers", i, "type"), str(exc)))
        if adaptive and ctrl.carried_state_names:
            problems.append((("simulation", "integrator"),
                             f"controllers[{i}] ({c.type} {c.label!r}) carries a state "
                             f"{tuple(ctrl.carried_state_names)}: it runs on rk4 or euler, not "
                             f"adaptive"))
    return problems


def _control_problems(experiment) -> list[tuple[tuple, str]]:
    """``control:`` and ``actuator:`` (the realistic loop): the period a whole multiple of
    ``simulation.dt``, the delay within the horizon, a fixed-step integrator with sampled
    control, and no fixed-time evidence (which runs the ideal loop)."""
    control, sim = experiment.control, experiment.simulation
    problems = []
    if control is not None and control.period is not None:
        ratio = control.period / sim.dt
        if ratio < 1 - 1e-9:
            problems.append((("control", "period"), f"must be at least simulation.dt = "
                                                    f"{sim.dt:g} s (got {control.period:g})"))
        elif abs(ratio - round(ratio)) > 1e-9 * ratio:
            problems.append((("control", "period"), f"must be a whole multiple of "
                                                    f"simulation.dt = {sim.dt:g} s (got "
                                                    f"{control.period:g} = {ratio:.10g} dt)"))
    if control is not None and control.delay:
        period = sim.dt if control.period is None else control.period
        if control.delay * period >= sim.t_final * (1 - 1e-12):
            problems.append((("control", "delay"), (
                f"delay * period = {control.delay * period:g} s must be less than "
                f"simulation.t_final = {sim.t_final:g} s: 0 <= delay < "
                f"{sim.t_final / period:.10g}")))
    for name in ("control", "actuator", "sensor"):
        if getattr(experiment, name, None) is None:
            continue
        if sim.integrator == "adaptive":
            problems.append(((name,), "runs on simulation.integrator rk4 or euler, not "
                                      "adaptive"))
        elif sim.control_update != "sampled":
            problems.append(((name,), "needs simulation.control_update: sampled (the input "
                                      "is held over each control period)"))
        if experiment.evidence is not None:
            problems.append(((name,), "does not combine with evidence: (the fixed-time "
                                      "evidence runs the ideal loop)"))
    return problems


def _sensor_problems(experiment) -> list[tuple[tuple, str]]:
    """Noise or quantization of ``x2`` for a first-order plant, whose ``x2`` is not a state
    (the law's ``x2`` is the model's rate ``f``; nothing would act on the value)."""
    from ffntsm_cli.model import registry

    sensor, plant = experiment.sensor, experiment.plant
    if sensor is None or plant is None:
        return []
    cls = registry.plugins(registry.PLANTS).get(getattr(plant, "type", None))
    if cls is None or not cls.first_order:
        return []
    return [(("sensor", field, "x2"), f"must be 0 for the first-order plant {plant.type}: its "
                                      f"x2 is not a measured state (got "
                                      f"{getattr(sensor, field).x2:g})")
            for field in ("std", "quantization") if getattr(sensor, field).x2 != 0]


def bandwidth_problems(experiment) -> list[tuple[tuple, str]]:
    """A band-limited noise whose corner frequency is not below the Nyquist frequency of the
    control samples (the filter's pole would be ~0: the noise would be white)."""
    sensor, sim = experiment.sensor, experiment.simulation
    if sensor is None or sim is None:
        return []
    control = experiment.control
    period = sim.dt if control is None or control.period is None else control.period
    nyquist = 1.0 / (2.0 * period)
    return [(("sensor", "bandwidth", state), f"must be below the Nyquist frequency of the "
                                             f"control samples, {nyquist:g} Hz (period "
                                             f"{period:g} s), got {f:g}")
            # the corner frequency on x1 and on x2, the largest over the joints
            for state, f in zip(("x1", "x2"), sensor.bandwidth.largest(), strict=True)
            if f >= nyquist]


def _estimator_problems(experiment) -> list[tuple[tuple, str]]:
    """What the estimator's parameters break at the control period (an unstable explicit
    step: :meth:`ffntsm_cli.model.estimators.base.Estimator.problems`)."""
    sensor, sim = experiment.sensor, experiment.simulation
    if sensor is None or sim is None or sensor.estimator is None:
        return []
    control = experiment.control
    period = sim.dt if control is None or control.period is None else control.period
    return [(("sensor", "estimator", field), msg)
            for field, msg in sensor.estimator_plugin().problems(period)]


def _uncertainty_problems(experiment) -> list[tuple[tuple, str]]:
    from ffntsm_cli.config.uncertainty_paths import uncertainty_problems

    return uncertainty_problems(experiment)


def label_problems(labels: list) -> list[tuple[tuple, str]]:
    """Repeated controller labels, each at ``(index, "label")``."""
    seen, problems = {}, []
    for i, label in enumerate(labels):
        if not isinstance(label, str):
            continue
        if label in seen:
            problems.append(((i, "label"), f"controller labels must be unique; "
                                           f"controllers[{seen[label]}] has it too"))
        seen.setdefault(label, i)
    return problems


#: The checks across fields of an experiment: the fields each one reads, and the check
#: (a function of an object with those attributes, returning ``(path, message)`` pairs).
def _written_names(fname: str, fmt) -> list[str]:
    """The files a figure named ``fname`` writes: it, and its stem in ``output.format``."""
    stem, _, ext = fname.rpartition(".")
    return [fname] + ([f"{stem}.{fmt}"] if fmt and ext.lower() != fmt else [])


def _study_figure_problems(experiment) -> list[tuple[tuple, str]]:
    """The study's figures (``uncertainty.figures``) write files of their own: none of them
    is a file of ``output.figures`` or of another study figure (one would replace the other)."""
    if experiment.uncertainty is None:
        return []
    fmt = experiment.output.format
    taken = {n: f"output.figures.{k}" for k, f in experiment.output.figures.items()
             for n in _written_names(f, fmt)}
    problems = []
    for kind, fname in experiment.uncertainty.figures.items():
        names = _written_names(fname, fmt)
        clash = next((n for n in names if n in taken), None)
        if clash is not None:
            problems.append((("uncertainty", "figures", kind),
                             f"figures/{clash} is written by {taken[clash]} too: give this "
                             "figure another name"))
        taken.update({n: f"uncertainty.figures.{kind}" for n in names})
    return problems


CROSS_CHECKS = (
    (("plant", "initial_state"), _initial_state_problems),
    (("metrics", "simulation"), _sampling_problems),
    # one check for both (the fields of either): a report lists them whenever it did before
    (("cases", "plant", "initial_state", "paper", "controllers", "evidence"),
     _case_and_paper_problems),
    (("model", "plant", "simulation", "cases", "paper", "evidence"), _model_problems),
    (("controllers", "simulation"), _stateful_problems),
    (("control", "actuator", "sensor", "simulation", "evidence"), _control_problems),
    (("sensor", "plant"), _sensor_problems),
    (("sensor", "control", "simulation"), bandwidth_problems),
    (("sensor", "control", "simulation"), _estimator_problems),
    (("uncertainty", "plant", "initial_state", "simulation", "cases", "parameters", "sensor"),
     _uncertainty_problems),
    (("uncertainty", "output"), _study_figure_problems),
)


def cross_field_problems(parts: dict) -> list[tuple[tuple, str]]:
    """Run every check of :data:`CROSS_CHECKS` whose fields are all in ``parts``.

    Parameters
    ----------
    parts : dict
        Field name -> validated value (a subset of an experiment's fields).

    Returns
    -------
    list of (path, message)
    """
    from types import SimpleNamespace

    problems = []
    for needs, check in CROSS_CHECKS:
        if all(name in parts for name in needs):
            problems += check(SimpleNamespace(**{n: parts[n] for n in needs}))
    return problems


def validated_parts(model, data: dict) -> dict:
    """The fields of ``data`` that validate on their own (defaults for absent optional ones).

    After a failed validation, pydantic has not run the checks across fields; the loader runs
    :func:`cross_field_problems` on these parts so that one report holds every error.
    """
    from pydantic import TypeAdapter

    parts = {}
    for name, f in model.model_fields.items():
        key = f.alias or name
        if key not in data and f.is_required():
            continue
        try:
            parts[name] = (TypeAdapter(f.annotation).validate_python(data[key]) if key in data
                           else f.get_default(call_default_factory=True))
        except (ValidationError, TypeError, ValueError, RecursionError):
            continue  # reported by the first validation (a default is valid unless patched)
    return parts
