"""What a sweep runs: the effective spec, and its points applied and validated.

:func:`load_sweep` reads the base experiment and the spec (the file's ``sweep:`` section,
replaced field by field from the command line); :func:`prepare` applies each point to the base
document with :func:`~ffntsm_cli.config.loader.apply_override` and validates it like
``ffntsm run --set``, every point before anything runs. Points that differ only in
``initial_state`` form one :class:`Group`: the first is validated in full, the others by their
initial state alone. :mod:`ffntsm_cli.app.sweep` plans and runs the groups; on plants of
n > 1 joints, :mod:`ffntsm_cli.app.joint_sweep` fits the paths and checks the states.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, ValidationError

from ffntsm_cli.config import load_experiment, validate_data
from ffntsm_cli.config.field_errors import error_items
from ffntsm_cli.config.joint_models import is_joint_document, is_joint_experiment
from ffntsm_cli.config.loader import (
    Source,
    apply_override,
    format_path,
    mark_user_source,
    parse_value,
)
from ffntsm_cli.config.models import InitialState, SweepConfig
from ffntsm_cli.config.sweep_grammar import Axis
from ffntsm_cli.model import registry
from ffntsm_cli.model.errors import ConfigError
from ffntsm_cli.report.tables import fmt

# --------------------------------------------------------------------------------------------
# loading: the base experiment and the spec, from the file and the command line


def parse_over(item: str) -> tuple[str, Any]:
    """``PATH=SPEC`` from the command line; the spec is read as YAML (as in the file).

    Raises
    ------
    ConfigError
        When there is no ``=``.
    """
    if "=" not in item:
        raise ConfigError(f"command line --over {item}: expected PATH=SPEC, e.g. "
                          "controllers.0.alpha1=linspace(0.5,3,11)")
    key, raw = item.split("=", 1)
    return key.strip(), parse_value(raw)


def _spec_errors(exc: ValidationError, origins: dict, config: str) -> ConfigError:
    lines = []
    for path, msg in error_items(exc):
        origin = origins.get(path) or origins.get(path[:1])
        where = f"command line {origin}:" if origin else f"{config}:"
        lines.append(f"{where} {format_path(('sweep', *path))}: {msg}")
    return ConfigError(lines)


def load_sweep(config, overrides=(), over=(), *, mode=None, samples=None, seed=None,
               metric=None, plot=None):
    """The base experiment and the effective sweep spec.

    The file's ``sweep:`` section is the default; ``over`` (``PATH=SPEC`` items) replaces its
    ``over`` entirely, and each other argument given replaces that field.

    Returns
    -------
    (experiment, data, spec) : tuple
        The validated experiment, its document after ``overrides``, and the SweepConfig.

    Raises
    ------
    ConfigError
        For an invalid file, override or spec, or nothing to sweep.
    """
    experiment, data = load_experiment(config, list(overrides))
    if not is_joint_experiment(experiment) and experiment.cases:
        raise ConfigError(f"{config}: a sweep does not combine with cases: sweep the plant "
                          "fields instead (e.g. --over 'plant.m=[0.1, 0.2]')")
    given = {"mode": mode, "samples": samples, "seed": seed, "metric": metric, "plot": plot}
    given = {k: v for k, v in given.items() if v is not None}
    if not over and not given:
        if experiment.sweep is None:
            raise ConfigError(f"{config}: nothing to sweep: add a sweep: section or "
                              "--over PATH=SPEC (e.g. --over controllers.0.alpha1="
                              "linspace(0.5,3,11))")
        return experiment, data, experiment.sweep
    raw = experiment.sweep.model_dump() if experiment.sweep is not None else {}
    origins = {}
    if over:
        raw["over"] = {}
        for item in over:
            key, value = parse_over(item)
            if key in raw["over"]:
                raise ConfigError(f"command line --over {item}: {key} is given twice")
            raw["over"][key] = value
            origins[("over", key)] = f"--over {item}"
        origins[("over",)] = "--over"
    elif "over" not in raw:
        raise ConfigError(f"{config}: nothing to sweep: add a sweep: section or --over "
                          "PATH=SPEC")
    for k, v in given.items():
        raw[k] = v
        origins[(k,)] = f"--{k} {v}"
    try:
        spec = SweepConfig.model_validate(raw, context={"joints": getattr(experiment, "joints",
                                                                            None)})
    except ValidationError as exc:
        raise _spec_errors(exc, origins, str(config)) from None
    return experiment, data, spec


# --------------------------------------------------------------------------------------------
# points: applied, validated, grouped by everything but the initial state


class PointSource(Source):
    """Where a point's error comes from: the sweep point and its values (not a file line)."""

    def __init__(self, name: str, point: int, items: list[str]):
        super().__init__(name, {}, {})
        self.point = point
        self.items = items

    def where(self, path) -> str:
        """``config: sweep point K (path=value, ...):`` for every field."""
        return f"{self.name}: sweep point {self.point} ({', '.join(self.items)}):"


@dataclass
class Group:
    """Points that differ only in their initial state: one batch per controller.

    Attributes
    ----------
    experiment : Experiment
        The validated config of the group's first point.
    doc : dict
        Its document (the base with the point's values applied, no ``sweep``).
    points : list of int
        The point indices.
    x0 : list of tuple
        Their initial states: ``(x1, x2)``, or on n joints ``(q_1..q_n, q'_1..q'_n)``.
    """

    experiment: BaseModel
    doc: dict
    points: list[int] = field(default_factory=list)
    x0: list[tuple[float, float]] = field(default_factory=list)


def _items(axes, values) -> list[str]:
    return [f"{a.key}={fmt(v)}" for a, v in zip(axes, values, strict=True)]


def _apply(doc: dict, axes, values, origins=None) -> None:
    for a, v in zip(axes, values, strict=True):
        item = f"{a.key}={fmt(v)}"
        try:
            apply_override(doc, a.path, copy.deepcopy(v), item)
        except ConfigError as exc:
            text = exc.lines[0].removeprefix(f"command line --set {item}: ")
            origin = (origins or {}).get(a.key)
            where = f"command line {origin}: " if origin else ""
            raise ConfigError(f"{where}sweep.over.{a.key}: {text}") from None


def prepare(data: dict, axes: list[Axis], points: list[tuple], name: str,
            origins: dict[str, str] | None = None) -> list[Group]:
    """Apply and validate every point; group the points that differ only in initial state.

    A point is the base document with its values applied by ``apply_override`` (controllers
    whose parameters change are marked ``source: user``, as with ``--set``) and validated by
    ``validate_data``. In a group, the first point is validated in full and the others by
    their initial state (``InitialState`` and the plant's ``validate_initial_state``); a point
    that fails that check is validated in full, so its error is exactly the one of
    ``ffntsm run --set``.

    Parameters
    ----------
    data : dict
        The base document (after ``--set``).
    axes : list of Axis
        The swept fields.
    points : list of tuple
        One value per axis for each point (:func:`expand`).
    name : str
        The config file, for the errors.
    origins : dict of str to str, optional
        Axis key -> where it was given on the command line (``"--over ITEM"``); an axis whose
        path does not fit the document is then reported as coming from there, not the file.

    Returns
    -------
    list of Group
        In order of first appearance.

    Raises
    ------
    ConfigError
        Naming the first invalid point and its field, and how many points are invalid.
    """
    base = copy.deepcopy(data)
    base.pop("sweep", None)
    joint = is_joint_document(base)  # n > 1 joints: the law knows the plant (no model yet)
    if joint:
        from ffntsm_cli.app import joint_sweep  # (imported here: one joint does without it)

        axes = joint_sweep.fit_axes(base, axes, name)
    else:
        hold_model(base, axes)
    ic = [i for i, a in enumerate(axes) if a.initial]
    par = [i for i, a in enumerate(axes) if not a.initial]
    ic_axes = [axes[i] for i in ic]
    paths = [a.path for a in axes]
    if points:  # a path that does not fit the document is an error of the axis, not a point
        try:
            _apply(copy.deepcopy(base), axes, points[0], origins)
        except ConfigError as exc:
            line = exc.lines[0]
            raise ConfigError(line if line.startswith("command line ") else f"{name}: {line}"
                              ) from None
    groups: dict[str, Group] = {}
    plants: dict[str, Any] = {}
    first_error, bad = None, 0
    for k, values in enumerate(points):
        key = json.dumps([values[i] for i in par])
        group = groups.get(key)
        try:
            if group is None:
                doc = copy.deepcopy(base)
                _apply(doc, axes, values)
                mark_user_source(doc, paths)
                exp = validate_data(doc, PointSource(name, k, _items(axes, values)))
                group = groups[key] = Group(exp, doc)
                plants[key] = registry.create(registry.PLANTS, exp.plant)
                x0 = (tuple(exp.initial_state.x1) + tuple(exp.initial_state.x2) if joint
                      else (exp.initial_state.x1, exp.initial_state.x2))
            else:
                x0 = _initial_state(group, plants[key], ic_axes, [values[i] for i in ic],
                                    PointSource(name, k, _items(axes, values)), joint)
        except ConfigError as exc:
            bad += 1
            first_error = first_error or exc
            continue
        group.points.append(k)
        group.x0.append(x0)
    if first_error is not None:
        raise ConfigError(first_error.lines + [f"{bad} of {len(points)} sweep points are "
                                               "invalid (the first is shown)"])
    return list(groups.values())


def hold_model(doc: dict, axes) -> None:
    """Give ``doc`` the ``model:`` its plant is as written, when an axis varies the plant and
    the document has no model: a sweep over ``plant.*`` varies the truth, and the controllers
    keep the nominal model (points where the plant is as written run without a mismatch,
    :func:`ffntsm_cli.app.cases.nominal_model`)."""
    if ("model" not in doc and isinstance(doc.get("plant"), dict)
            and any(a.path[:1] == ("plant",) for a in axes)):
        doc["model"] = copy.deepcopy(doc["plant"])


def _initial_state(group: Group, plant, axes, values, source, joint=False) -> tuple:
    state = {"initial_state": copy.deepcopy(group.doc.get("initial_state"))}
    _apply(state, axes, values)
    if joint:
        from ffntsm_cli.app.joint_sweep import group_state

        return group_state(group, plant, state["initial_state"], source)
    try:
        s = InitialState.model_validate(state["initial_state"])
        ok = plant.validate_initial_state(s.x1, s.x2) is None
    except ValidationError:
        ok = False
    if not ok:  # the full validation gives the exact error of `ffntsm run --set`
        doc = {**group.doc, "initial_state": state["initial_state"]}
        s = validate_data(doc, source).initial_state
    return (s.x1, s.x2)
