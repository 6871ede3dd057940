"""The experiment file of a plant of n > 1 joints (issue 13; the grammar: docs/multi_joint.md).

A document whose ``plant.type`` names a plant plugin with ``dof > 1``
(:func:`joint_plant_class`) is validated by :func:`joint_experiment_model` instead of the
one-joint :func:`~ffntsm_cli.config.models.experiment_model`, whose plant union leaves such
plants out (a one-joint file cannot name one). Every per-joint field is a list in joint order
or a map by joint name, and resolves to the list; gains take a number (every joint) or one per
joint (:func:`resolve_controller`). The realistic loop's sections (``model``, ``control``,
``actuator``, ``sensor``) are checked by :mod:`ffntsm_cli.config.joint_realism`, the study's
``uncertainty`` paths by :mod:`ffntsm_cli.config.joint_uncertainty`, ``ablation`` as for one
joint. The sections that the n-joint runner does not take yet (:data:`UNSUPPORTED`) are
refused with a line saying so.
"""

from __future__ import annotations

import copy
from functools import cache
from typing import Any, Literal

from pydantic import Field, ValidationError, model_serializer, model_validator

from ffntsm_cli.config.ablation import AblationConfig, ablation_problems
from ffntsm_cli.config.checks import (
    _control_problems,
    _sampling_problems,
    bandwidth_problems,
    label_problems,
)
from ffntsm_cli.config.field_errors import FieldErrors, error_items
from ffntsm_cli.config.joint_cases import case_problems
from ffntsm_cli.config.joint_realism import (
    SECTIONS,
    JointActuatorConfig,
    JointSensorConfig,
    realism_problems,
)
from ffntsm_cli.config.joint_uncertainty import joint_uncertainty_problems
from ffntsm_cli.config.models import (
    Case,
    ControlConfig,
    EvidenceConfig,
    MetricsConfig,
    OutputConfig,
    SimulationConfig,
    SweepConfig,
)
from ffntsm_cli.config.sweep_grammar import spec_problems
from ffntsm_cli.config.uncertainty import UncertaintyConfig
from ffntsm_cli.model import registry
from ffntsm_cli.model.errors import ExpressionError
from ffntsm_cli.model.joint_signals import check_joint_disturbance
from ffntsm_cli.model.params import Number, Strict, positive
from ffntsm_cli.model.signals import reference_texts

#: Top-level sections of a one-joint file that an n-joint file may not have, and why.
UNSUPPORTED = {"paper": "the paper's Simulations 1 and 2 are one-joint experiments"}
#: Controller fields that are never per joint: the entry's identity and the settings that
#: choose the law (one law per controller).
SCALAR_FIELDS = ("type", "label", "source", "note", "switching", "derivative_term",
                 "exponent_at_one", "reaching_lemma")


def joint_plant_class(type_name):
    """The plant plugin named ``type_name`` when it has more than one joint, else None."""
    if not isinstance(type_name, str):
        return None
    cls = registry.plugins(registry.PLANTS).get(type_name)
    return cls if cls is not None and getattr(cls, "dof", 1) > 1 else None


def is_joint_document(data) -> bool:
    """Whether a parsed experiment document names a plant of n > 1 joints."""
    plant = data.get("plant") if isinstance(data, dict) else None
    return isinstance(plant, dict) and joint_plant_class(plant.get("type")) is not None


def is_joint_experiment(experiment) -> bool:
    """Whether a validated experiment is an n-joint one (:func:`joint_experiment_model`)."""
    return getattr(experiment, "joints", None) is not None


def _joined(joints) -> str:
    return ", ".join(joints)


def per_joint(value, path: tuple, joints, plant: str, what: str = "values"):
    """A per-joint field as a list in joint order, and the problems found.

    Parameters
    ----------
    value : list, dict or scalar
        A list in joint order, or a map by joint name.
    path : tuple
        The field's path (for the problems).
    joints : tuple of str
    plant : str
        The plant's type (for the messages).
    what : str
        What the entries are (``expressions``, ``values``).

    Returns
    -------
    (list or None, list of (path, message))
    """
    n = len(joints)
    if isinstance(value, dict):
        problems = [(path, f"unknown joint {k} (joints: {_joined(joints)})")
                    for k in value if k not in joints]
        problems += [(path, f"no value for joint {j}") for j in joints if j not in value]
        return (None if problems else [value[j] for j in joints]), problems
    if isinstance(value, list):
        if len(value) != n:
            return None, [(path, f"{len(value)} {what} for the {n} joints {_joined(joints)} of "
                                 f"{plant}: give one per joint")]
        return list(value), []
    one = "one expression" if what == "expressions" else "one value"
    return None, [(path, f"{one} for the {n} joints {_joined(joints)} of {plant}: give a "
                         f"list of {n}")]


def _signal_problems(data: dict, key: str, joints, plant: str, check) -> list:
    value = data.get(key, ["0"] * len(joints))
    items, problems = per_joint(value, (key,), joints, plant, "expressions")
    if items is None:
        return problems
    for i, text in enumerate(items):
        if not isinstance(text, str | int | float) or isinstance(text, bool):
            problems.append(((key, i), "must be an expression (text)"))
            continue
        try:
            check(str(text).strip())
        except ExpressionError as exc:
            problems.append(((key, i), f"{exc} (joint {joints[i]})"))
    data[key] = [str(x).strip() for x in items]
    return problems


def _state_problems(data: dict, joints, plant: str) -> list:
    state = data.get("initial_state")
    if not isinstance(state, dict):
        return [(("initial_state",), "must be {x1: [...], x2: [...]}, one value per joint, "
                                     "or a map by joint name")]
    if any(j in state for j in joints) or not set(state) <= {"x1", "x2"}:
        items, problems = per_joint(state, ("initial_state",), joints, plant)
        if items is None:
            return problems
        bad = [(("initial_state", j), "must be {x1: ..., x2: ...}") for j, v in
               zip(joints, items, strict=True) if not isinstance(v, dict) or set(v) != {"x1", "x2"}]
        if bad:
            return bad
        state = {"x1": [v["x1"] for v in items], "x2": [v["x2"] for v in items]}
    out, problems = {}, []
    for key in ("x1", "x2"):
        if key not in state:
            problems.append((("initial_state", key), "required field is missing"))
            continue
        items, more = per_joint(state[key], ("initial_state", key), joints, plant)
        problems += more
        out[key] = items
    data["initial_state"] = out if not problems else state
    return problems


def joint_state(state, joints, plant: str) -> tuple[list, list] | None:
    """An ``initial_state`` value (lists, or a map by joint name) as ``(x1, x2)``, one entry
    per joint, or None when it is not of that shape (its values are not checked)."""
    data = {"initial_state": copy.deepcopy(state)}
    if _state_problems(data, joints, plant):
        return None
    return data["initial_state"]["x1"], data["initial_state"]["x2"]


def resolve_controller(entry: dict, index: int, joints) -> tuple[dict | None, list]:
    """A controller entry with per-joint gains, validated joint by joint.

    Parameters
    ----------
    entry : dict
        ``type``, ``label`` and gains; each gain a number (every joint), a list of one per
        joint or a map by joint name.
    index : int
        Its place in ``controllers`` (for the paths).
    joints : tuple of str

    Returns
    -------
    (dict or None, list of (path, message))
        The resolved entry (every default written out; a gain stays a number where a number
        was given and is a list where one per joint was) and the problems.
    """
    base = ("controllers", index)
    if not isinstance(entry, dict):
        return None, [(base, "must be a mapping (type, label, gains)")]
    name = entry.get("type")
    known = registry.plugins(registry.CONTROLLERS)
    if name not in known:
        return None, [(base + ("type",), f"unknown type {name!r}"
                       f"{registry.suggestion(name, registry.CONTROLLERS)} (known: "
                       f"{', '.join(known)})")]
    n, entry, problems = len(joints), dict(entry), []
    for key, value in list(entry.items()):
        if isinstance(value, dict) and key not in SCALAR_FIELDS:
            items, more = per_joint(value, base + (key,), joints, name)
            problems += more
            entry[key] = items if items is not None else value
            value = entry[key]
        if isinstance(value, list):
            if key in SCALAR_FIELDS:
                problems.append((base + (key,), "chooses the law (or names the entry): one "
                                                "value for every joint"))
            elif len(value) != n:
                problems.append((base + (key,), f"a list of {len(value)} for the {n} joints "
                                                f"{_joined(joints)}: give one number, or one "
                                                "per joint"))
    if problems:
        return None, problems
    model = registry.config_model(registry.CONTROLLERS, name)
    dumps, seen = [], set()
    for j, joint in enumerate(joints):
        one = {k: (v[j] if isinstance(v, list) else v) for k, v in entry.items()}
        try:
            dumps.append(model.model_validate(one).model_dump(mode="json", by_alias=True))
        except ValidationError as exc:
            for err in exc.errors(include_url=False):
                field = tuple(err["loc"])
                listed = bool(field) and isinstance(entry.get(field[0]), list)
                path = base + field + ((j,) if listed else ())
                msg = err["msg"].removeprefix("Value error, ")
                if err["type"] == "extra_forbidden":
                    msg = "unknown field (not allowed here)"
                if (path, msg) not in seen:
                    seen.add((path, msg))
                    problems.append((path, f"{msg} (joint {joint})" if listed else msg))
    if problems:
        return None, problems
    controller = registry.create(registry.CONTROLLERS, model.model_validate(
        {k: (v[0] if isinstance(v, list) else v) for k, v in entry.items()}))
    if controller.kernel() is None:
        return None, [(base + ("type",), f"{name} has no pure law: not supported on n joints")]
    resolved = {}
    for key, value in dumps[0].items():
        resolved[key] = [d[key] for d in dumps] if isinstance(entry.get(key), list) else value
    return resolved, []


def _adaptive_problems(experiment) -> list:
    """``integrator: adaptive`` on n joints (:mod:`ffntsm_cli.engine.adaptive.joints`): the law
    at every stage (``control_update: continuous``), no controller with states, no sweep, no
    section of the realistic loop or the study (fixed-step on n joints)."""
    sim = experiment.simulation
    if sim.integrator != "adaptive":
        return []
    problems = []
    if sim.control_update != "continuous":
        problems.append((("simulation", "control_update"), "must be continuous with integrator "
                         "adaptive on n joints (the law is evaluated at every stage)"))
    for i, entry in enumerate(experiment.controllers):
        model = registry.config_model(registry.CONTROLLERS, entry["type"])
        ctrl = registry.create(registry.CONTROLLERS, model.model_validate(
            {k: (v[0] if isinstance(v, list) else v) for k, v in entry.items()}))
        if ctrl.carried_state_names:
            problems.append((("simulation", "integrator"), f"controllers[{i}] ({entry['type']} "
                             f"{entry['label']!r}) carries a state "
                             f"{tuple(ctrl.carried_state_names)}: on n joints it runs on rk4 "
                             "or euler, not adaptive"))
    if experiment.sweep is not None:
        problems.append((("simulation", "integrator"), "a sweep on n joints runs on rk4 or "
                         "euler, not adaptive"))
    for name in ("model", "uncertainty", "ablation"):  # control, actuator, sensor: as n = 1
        if getattr(experiment, name, None) is not None:  # fixed-step on n joints
            problems.append(((name,), "runs on simulation.integrator rk4 or euler on n joints "
                                      "(the numpy n-joint loop), not adaptive"))
    return problems


def _prepare(data: dict) -> dict:
    """Turn every per-joint field of a raw document into its list (the canonical form) and
    check the counts; raise :class:`FieldErrors` with every problem."""
    data = dict(data)
    cls = joint_plant_class(data["plant"]["type"])
    joints, plant = tuple(cls.joints), data["plant"]["type"]
    problems = [((key,), f"not supported for plants of n > 1 joints yet ({plant} has "
                         f"{len(joints)}: {_joined(joints)}); {why}")
                for key, why in UNSUPPORTED.items() if key in data]
    problems += realism_problems(data, joints, plant, per_joint)  # model, actuator, sensor
    problems += _signal_problems(data, "reference", joints, plant, reference_texts)
    problems += _signal_problems(data, "disturbance", joints, plant,
                                 lambda s: check_joint_disturbance(s, joints))
    problems += _state_problems(data, joints, plant)
    controllers = data.get("controllers")
    if isinstance(controllers, list):
        resolved = []
        for i, entry in enumerate(controllers):
            item, more = resolve_controller(entry, i, joints)
            problems += more
            resolved.append(item if item is not None else entry)
        labels = [c.get("label") if isinstance(c, dict) else None for c in controllers]
        problems += [(("controllers", *p), m) for p, m in label_problems(labels)]
        data["controllers"] = resolved
    metrics = data.get("metrics")
    if isinstance(metrics, dict) and isinstance(metrics.get("threshold"), list | dict):
        items, more = per_joint(metrics["threshold"], ("metrics", "threshold"), joints, plant)
        problems += more
        if items is not None:
            data["metrics"] = {**metrics, "threshold": items}
    if isinstance(data.get("sweep"), dict):
        try:  # the per-joint metrics are known here, where the joints are
            SweepConfig.model_validate(data["sweep"], context={"joints": joints})
        except ValidationError as exc:
            problems += [(("sweep", *p), m) for p, m in error_items(exc)]
    if problems:
        raise FieldErrors(problems)
    return data


class JointSweepConfig(SweepConfig):
    """The ``sweep:`` section of an n-joint file: :class:`SweepConfig`, whose ``metric`` may
    also name a per-joint or per-input column. :func:`_prepare` (the experiment's
    before-validator) checks the whole section with the plant's joints; this check leaves the
    metric to it, so that the schema does not refuse those columns again."""

    @model_validator(mode="after")
    def _spec(self):
        problems = [p for p in spec_problems(self) if p[0] != ("metric",)]
        if problems:
            raise FieldErrors(problems)
        return self


class JointInitialState(Strict):
    """``q(0)`` (``x1``) and ``q'(0)`` (``x2``), one value per joint."""

    x1: list[Number]
    x2: list[Number]


class JointMetricsConfig(MetricsConfig):
    """:class:`~ffntsm_cli.config.models.MetricsConfig` with ``threshold`` a number (every
    joint) or one per joint, and ``norm``: the whole arm's error ``|e|`` from the joints'
    ``e1`` (``euclidean``: ``sqrt(sum e1_i^2)``; ``max``: ``max |e1_i|``)."""

    threshold: positive("threshold", "metrics") | list[positive("threshold", "metrics")] = 0.01
    norm: Literal["euclidean", "max"] = "euclidean"

    def thresholds(self, n: int) -> list[float]:
        """The band of each of ``n`` joints."""
        t = self.threshold
        return list(t) if isinstance(t, list) else [t] * n


@cache
def joint_experiment_model():
    """Build the n-joint :class:`JointExperiment` model from the registered plugins (cached)."""
    members = tuple(registry.config_model(registry.PLANTS, name)
                    for name in registry.plugins(registry.PLANTS) if joint_plant_class(name))
    from typing import Annotated, Union

    plant_union = members[0] if len(members) == 1 else Annotated[
        Union[members], Field(discriminator="type")]  # noqa: UP007

    class JointExperiment(Strict):
        """One experiment on a plant of n > 1 joints (module docstring; docs/multi_joint.md).

        ``reference`` and ``disturbance`` hold one expression per joint, ``initial_state``
        one position and one rate per joint, ``controllers`` the resolved entries
        (:func:`resolve_controller`).
        """

        name: str = Field(pattern=r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*$", max_length=80)
        description: str = ""
        plant: plant_union
        model: plant_union | None = None
        reference: list[str]
        disturbance: list[str]
        disturbance_enters: Literal["acceleration", "input"] | None = None
        initial_state: JointInitialState
        controllers: list[dict[str, Any]] = Field(min_length=1, max_length=64)
        cases: list[Case] | None = Field(default=None, min_length=1, max_length=64)
        simulation: SimulationConfig = Field(default_factory=SimulationConfig)
        control: ControlConfig | None = None
        actuator: JointActuatorConfig | None = None
        sensor: JointSensorConfig | None = None
        metrics: JointMetricsConfig = Field(default_factory=JointMetricsConfig)
        output: OutputConfig = Field(default_factory=OutputConfig)
        evidence: EvidenceConfig | None = None
        sweep: JointSweepConfig | None = None
        uncertainty: UncertaintyConfig | None = None
        ablation: AblationConfig | None = None

        @model_serializer(mode="wrap")
        def _without_absent_sections(self, handler):
            data = handler(self)
            for name in ("disturbance_enters", "cases", "evidence", "sweep", "uncertainty",
                         "ablation", *SECTIONS):  # absent
                if getattr(self, name) is None:
                    data.pop(name, None)
            return data

        @model_validator(mode="before")
        @classmethod
        def _per_joint(cls, data):
            if not isinstance(data, dict) or not is_joint_document(data):
                return data
            return _prepare(data)

        @model_validator(mode="after")
        def _checks(self):
            problems = []
            problems += _adaptive_problems(self)
            if self.model is not None and self.evidence is not None:  # as control, sensor...
                problems.append((("model",), "does not combine with evidence: on n joints the "
                                             "fixed-time evidence runs the exact model"))
            problems += _sampling_problems(self)  # metrics.sample_step and window, as n = 1
            problems += _control_problems(self)  # control, actuator, sensor: as n = 1
            problems += bandwidth_problems(self)  # sensor.bandwidth below Nyquist, as n = 1
            problems += self._state_region()
            problems += case_problems(self)  # cases: docs/multi_joint.md
            problems += joint_uncertainty_problems(self)
            problems += ablation_problems({n: getattr(self, n) for n in type(self).model_fields})
            if problems:
                raise FieldErrors(problems)
            return self

        def _state_region(self) -> list:
            import numpy as np

            plant = registry.create(registry.PLANTS, self.plant)
            q, dq = np.array(self.initial_state.x1), np.array(self.initial_state.x2)
            if bool(plant.inside(q[None, :], dq[None, :])[0]):
                return []
            for j, joint in enumerate(self.joints):  # the joint whose own values are at fault
                for key, arr in (("x1", q), ("x2", dq)):
                    trial = arr.copy()
                    trial[j] = 0.0
                    a, b = (trial, dq) if key == "x1" else (q, trial)
                    if bool(plant.inside(a[None, :], b[None, :])[0]):
                        return [(("initial_state", key, j), f"must lie in the valid region "
                                 f"{plant.valid_region} (joint {joint})")]
            return [(("initial_state",), f"must lie in the valid region {plant.valid_region}")]

        @property
        def joints(self) -> tuple[str, ...]:
            """The plant's joint names."""
            return tuple(joint_plant_class(self.plant.type).joints)

    return JointExperiment
