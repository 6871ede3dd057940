"""Sweeps of plants of n > 1 joints (issue 13; docs/multi_joint.md, "sweep").

:mod:`ffntsm_cli.app.sweep` and :mod:`ffntsm_cli.app.sweep_points` plan and validate an
n-joint sweep as a one-joint one (points applied with ``apply_override`` and validated like
``ffntsm run --set``; points that differ only in ``initial_state`` form one group, one batch
per controller); this module holds what differs on n joints:

* :func:`fit_axes`: a swept path reaches a per-joint entry by index or by joint name, in
  whichever spelling the document uses (``initial_state.x1.1`` and ``initial_state.q2.x1``
  are the same field; ``controllers.0.alpha1.1`` on a gain written as one number for every
  joint first writes that number out per joint, so that the axis changes joint 2 alone);
* :func:`group_state`: a point's initial state, ``(q_1..q_n, q'_1..q'_n)``, checked against
  the plant's valid region without validating the whole point again;
* :func:`task_rows`: one batch on the n-joint engine
  (:func:`~ffntsm_cli.engine.joint_kernels.simulate_joints_compiled`), each row that of
  ``metrics.csv`` of ``ffntsm run`` (:func:`~ffntsm_cli.app.joint_runner.joint_row`, from each
  trajectory's record, in chunks of at most :data:`~ffntsm_cli.app.batches.RECORD_BYTES`).

The rows equal those of separate runs: the compiled engine runs one trajectory per call of its
loop whatever the batch, the engine is chosen as a single run would choose it, and each
trajectory's record is copied to the layout of a run of one before its metrics are taken.
Without ``model:`` the law knows the plant exactly, so a sweep over ``plant.*`` changes the
plant and the model the controllers use together, as ``ffntsm run --set plant.FIELD=VALUE``
does; with ``model:`` the controllers keep it.

A file with the realistic loop's sections (``model``, ``control``, ``actuator``, ``sensor``)
runs its batches on the numpy n-joint loop, as ``ffntsm run`` does
(:func:`~ffntsm_cli.engine.joint_realistic.simulate_joints_realistic`), every trajectory with
the noise of trajectory 0 (that of ``ffntsm run`` of its point) and a failing one leaving the
others of its batch running. Those rows equal the separate runs' to about 1e-12 relative, not
to the bit: numpy's vectorised functions need not round a batch's lanes as a lone value.
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np

from ffntsm_cli.app.batches import RECORD_BYTES
from ffntsm_cli.app.joint_runner import batch_rows_of, build_joint, joint_row
from ffntsm_cli.config import validate_data
from ffntsm_cli.config.joint_models import SCALAR_FIELDS, joint_plant_class, joint_state
from ffntsm_cli.config.joint_realism import is_realistic
from ffntsm_cli.config.loader import Source
from ffntsm_cli.engine.joint_kernels import simulate_joints_compiled
from ffntsm_cli.engine.simulate import KERNEL_MIN_WORK
from ffntsm_cli.model.errors import ConfigError, SimulationError

#: Float columns per recorded sample and joint that a batch holds at once (the kernel's six
#: signals and the trajectory's copy of them).
RECORD_COLUMNS = 12


def _joints(doc) -> tuple:
    return tuple(joint_plant_class(doc["plant"]["type"]).joints)


def _is_index(part, n) -> bool:
    return isinstance(part, int) and not isinstance(part, bool) and 0 <= part < n


def _state_path(path, state, joints, key: str):
    """``initial_state`` paths in the document's spelling (lists, or a map by joint)."""
    n = len(joints)
    if len(path) != 3:
        return path
    a, b = path[1], path[2]
    by_joint = isinstance(state, dict) and any(j in state for j in joints)
    if a in ("x1", "x2"):
        if b in joints:
            b = joints.index(b)
        elif not _is_index(b, n):
            raise ConfigError(f"sweep.over.{key}: initial_state.{a} has one entry per joint: "
                              f"give an index from 0 to {n - 1} or a joint "
                              f"({', '.join(joints)})")
        return ("initial_state", joints[b], a) if by_joint else ("initial_state", a, b)
    if b in ("x1", "x2"):
        if _is_index(a, n):
            a = joints[a]
        if a not in joints:
            raise ConfigError(f"sweep.over.{key}: unknown joint {a} (joints: "
                              f"{', '.join(joints)})")
        return ("initial_state", a, b) if by_joint else ("initial_state", b, joints.index(a))
    return path


def _entry_path(doc, path, joints, resolved):
    """A path whose last part names a joint (index or name), in the spelling of the entry it
    indexes; a gain or threshold written as one number is first written out per joint."""
    n, head, last = len(joints), tuple(path[:-1]), path[-1]
    if not (_is_index(last, n) or last in joints) or not head:
        return path
    cur, res = doc, resolved
    for part in head[:-1]:
        cur = cur[part] if isinstance(cur, dict | list) and _has(cur, part) else None
        res = res[part] if isinstance(res, dict | list) and _has(res, part) else None
    field = head[-1]
    gain = _gain_path(head)
    value = cur.get(field) if isinstance(cur, dict) else None
    if value is None and isinstance(res, dict):
        value = copy.deepcopy(res.get(field))
    if gain and isinstance(cur, dict) and isinstance(value, int | float) and \
            not isinstance(value, bool):
        value = cur[field] = [value] * n  # one number for every joint, written out per joint
    if isinstance(value, list) and last in joints:
        last = joints.index(last)
    elif isinstance(value, dict) and _is_index(last, n):
        last = joints[last]
    return (*head, last)


def _gain_path(head) -> bool:
    """Whether ``head`` is a field that takes one number for every joint or one per joint:
    a controller's gain, or ``metrics.threshold``."""
    head = tuple(head)
    return (len(head) == 3 and head[0] == "controllers" and head[2] not in SCALAR_FIELDS) \
        or head == ("metrics", "threshold")


def _has(container, part) -> bool:
    if isinstance(container, list):
        return _is_index(part, len(container))
    return part in container


def fit_axes(base: dict, axes, name: str):
    """The axes of an n-joint sweep with their paths in the spelling of ``base`` (module
    docstring), and ``base`` with the gains they index written out per joint.

    Parameters
    ----------
    base : dict
        The base document (modified in place).
    axes : list of Axis
    name : str
        The config file, for the errors.

    Returns
    -------
    list of Axis
        Each with its ``key`` as written and its ``path`` fitted.

    Raises
    ------
    ConfigError
        One line, for an ``initial_state`` path that names no joint.
    """
    joints, out, resolved = _joints(base), [], None
    for a in axes:
        path = a.path
        try:
            if path[0] == "initial_state":
                path = _state_path(path, base.get("initial_state"), joints, a.key)
            elif isinstance(path[-1], int) and not _is_index(path[-1], len(joints)) and \
                    _gain_path(path[:-1]):
                raise ConfigError(f"sweep.over.{a.key}: index {path[-1]}: {len(joints)} "
                                  f"joints ({', '.join(joints)}): give an index from 0 to "
                                  f"{len(joints) - 1} or a joint name")
            elif isinstance(path[-1], int) or path[-1] in joints:
                if resolved is None:
                    resolved = validate_data(copy.deepcopy(base), Source(name, {}, {})
                                             ).model_dump(mode="json", by_alias=True)
                path = _entry_path(base, path, joints, resolved)
        except ConfigError as exc:
            raise ConfigError(f"{name}: {exc.lines[0]}") from None
        out.append(replace(a, path=tuple(path)))
    return out


def first_state(experiment) -> tuple:
    """A validated experiment's ``(q_1..q_n, q'_1..q'_n)``."""
    return (*experiment.initial_state.x1, *experiment.initial_state.x2)


def group_state(group, plant, state: dict, source) -> tuple:
    """The initial state ``state`` (the document's ``initial_state`` with a point's values
    applied) of a point of ``group``: checked here (numbers, the plant's valid region) when
    it can be, else by validating the whole point, whose error is then exactly that of
    ``ffntsm run --set``."""
    joints = tuple(plant.joints)
    x = joint_state(state, joints, group.doc["plant"]["type"])
    numbers = x is not None and all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        for v in (*x[0], *x[1]))
    if numbers:
        q, dq = np.array(x[0], dtype=float), np.array(x[1], dtype=float)
        if bool(plant.inside(q[None, :], dq[None, :])[0]):
            return (*(float(v) for v in x[0]), *(float(v) for v in x[1]))
    doc = {**group.doc, "initial_state": state}
    return first_state(validate_data(doc, source))


def batch_options(experiment):
    """The engine options of a batch: those of ``ffntsm run`` of one of its points (a run
    too small for the compiled engine runs on numpy, and so does its batch)."""
    options = experiment.simulation.options()
    if options.engine == "auto" and options.steps + 1 < KERNEL_MIN_WORK:
        options = replace(options, engine="numpy")
    return options


def batch_rows(experiment, built, vlaw, x0) -> list[dict]:
    """One ``metrics.csv`` row per initial state of ``x0`` (N, 2n), for controller ``vlaw``.

    A chunk in which some trajectory fails is run again one trajectory at a time, as
    ``ffntsm run`` runs it, so that a failed row has the run's error and the others their
    metrics.
    """
    x0 = np.asarray(x0, dtype=float).reshape(len(x0), -1)
    if is_realistic(experiment):
        return _realistic_rows(experiment, built, vlaw, x0)
    options = batch_options(experiment)
    per = RECORD_COLUMNS * len(built.joints) * (options.steps // options.record_every + 1) * 8
    size = max(1, RECORD_BYTES // per)

    def run(states):
        return simulate_joints_compiled(built.plant, vlaw, built.references, states, options,
                                        built.disturbance)

    rows = []
    for lo in range(0, len(x0), size):
        chunk = x0[lo:lo + size]
        try:
            tr = run(chunk)
        except SimulationError:
            for x in chunk:
                try:
                    rows += batch_rows_of(experiment, vlaw, built.joints, run(x))
                except SimulationError as exc:
                    rows.append(joint_row(experiment, vlaw, built.joints, error=exc))
            continue
        rows += batch_rows_of(experiment, vlaw, built.joints, tr)
    return rows


def _realistic_rows(experiment, built, vlaw, x0) -> list[dict]:
    """:func:`batch_rows` of a file with the realistic loop's sections (module docstring)."""
    from ffntsm_cli.app.joint_runner import run_setup
    from ffntsm_cli.engine.joint_realistic import simulate_joints_realistic

    _, options, kwargs = run_setup(experiment)
    per = ((RECORD_COLUMNS + 4) * len(built.joints) * (options.steps // options.record_every + 1)
           * 8)
    size = max(1, RECORD_BYTES // per)
    rows = []
    for lo in range(0, len(x0), size):
        chunk, faults = x0[lo:lo + size], {}
        tr = simulate_joints_realistic(built.plant, vlaw, built.references, chunk, options,
                                       built.disturbance, trajectories=np.zeros(len(chunk), int),
                                       faults=faults, **kwargs)
        rows += batch_rows_of(experiment, vlaw, built.joints, tr, faults)
    return rows


def task_rows(task: dict) -> list[dict]:
    """:func:`ffntsm_cli.app.sweep.run_task` of an n-joint document: controller
    ``task["controller"]`` from every state of ``task["x0"]``."""
    experiment = validate_data(task["doc"], Source("sweep task", {}, {}))
    built = build_joint(experiment)
    return batch_rows(experiment, built, built.laws[task["controller"]], task["x0"])
