"""The Python API: ``import ffntsm_cli as ff``.

A thin layer over the use cases the command line calls: :func:`load` is
:func:`ffntsm_cli.config.load_experiment` (a path or a mapping, with overrides), :func:`run` is
:func:`ffntsm_cli.app.runner.run_experiment` (in memory unless asked to write), and the sweeps,
bounds and settling times are those of :mod:`ffntsm_cli.app.sweep` and
:mod:`ffntsm_cli.model.bounds`.
docs/api.md documents the whole surface with executed examples.
"""

from __future__ import annotations

from collections.abc import Mapping
from os import PathLike

from ffntsm_cli.api.result import Result
from ffntsm_cli.model.errors import ConfigError, SimulationError


def _source(source):
    """A path or a mapping for the loader (an Experiment is dumped back to its fields)."""
    from pydantic import BaseModel

    if isinstance(source, str | PathLike | Mapping):
        return source
    if isinstance(source, BaseModel):  # an Experiment from load()
        return source.model_dump(mode="json", by_alias=True)
    raise TypeError(f"an experiment is a YAML path, a mapping of its fields or what "
                    f"ffntsm_cli.load() returned, not {type(source).__name__}")


def load(source, overrides=()):
    """Load and validate an experiment.

    Parameters
    ----------
    source : str, Path or mapping
        A YAML experiment file, or the experiment as a mapping of its fields (as
        ``yaml.safe_load`` of such a file gives; it is not modified).
    overrides : sequence of str
        ``PATH=VALUE`` items as ``ffntsm run --set`` takes them
        (``"controllers.0.alpha1=2.5"``); values are parsed as YAML.

    Returns
    -------
    Experiment
        The validated config (a pydantic model).

    Raises
    ------
    ConfigError
        When anything is invalid. Its ``lines`` are every error line that
        ``ffntsm validate`` prints (``file:line:col field = value: reason``; a mapping's
        lines start with ``<dict>``).
    """
    from ffntsm_cli.config import load_experiment

    return load_experiment(_source(source), list(overrides))[0]


def validate(source, overrides=()) -> list[str]:
    """The error lines of an experiment, empty when it is valid.

    Parameters
    ----------
    source : str, Path or mapping
        As :func:`load`.
    overrides : sequence of str
        As :func:`load`.

    Returns
    -------
    list of str
        The lines of the :class:`ConfigError` that :func:`load` raises (those that
        ``ffntsm validate`` prints after ``error:``), or ``[]``.
    """
    try:
        load(source, overrides)
    except ConfigError as exc:
        return exc.lines
    return []


def run(source, overrides=(), *, out=None, write: bool = False, force: bool = False,
        progress=None, executor: str = "local", workers: int | None = None) -> Result:
    """Run an experiment: every controller, its metrics, and (when asked) its run directory.

    Parameters
    ----------
    source : str, Path, mapping or Experiment
        As :func:`load` (or what it returned).
    overrides : sequence of str
        As :func:`load`.
    out : str or Path, optional
        Write the run directory there (as ``ffntsm run --out``). Giving it implies ``write``.
    write : bool
        Write the run directory (default ``output.directory/<name>``). Without ``out`` or
        ``write`` the run stays in memory and nothing is written.
    force : bool
        Replace an existing run directory.
    progress : callable, optional
        ``progress(label, fraction)`` during the simulations.
    executor : {"local", "process", "dask"}
        Where the Monte Carlo study of an ``uncertainty:`` section runs (as ``ffntsm run
        --executor``; default here: in this process). The study's files are the same
        whichever runs it.
    workers : int, optional
        Processes of the ``process`` executor.

    Returns
    -------
    Result
        The metrics rows, the trajectories and the failures, and the study's rows
        (``result.robustness``, ``result.robustness_summary``); the same numbers the command
        line writes (the same calls).

    Raises
    ------
    ConfigError
        Invalid experiment, or the run directory exists and ``force`` is False.
    FfntsmError
        The experiment has a ``sweep:`` section (:func:`run_sweep` runs it).
    """
    from ffntsm_cli.app.runner import run_experiment

    write = write or out is not None
    return Result(run_experiment(_source(source), list(overrides), out=out, force=force,
                                 progress=progress, write=write, executor=executor,
                                 workers=workers))


def simulate_one(controller: Mapping, plant: Mapping, *, x0=(1.0, 0.5), reference="0",
             disturbance="0", dt: float = 0.001, t_final: float = 10.0, metrics=None,
             **simulation) -> Result:
    """One controller on one plant, without an experiment file.

    Parameters
    ----------
    controller : mapping
        A controller entry as in an experiment's ``controllers:`` list (``type``, ``label``
        and its gains, e.g. ``{"type": "proposed", "label": "p"}``).
    plant : mapping
        The ``plant:`` entry (``{"type": "inverted_pendulum"}``).
    x0 : (float, float)
        Initial state ``(x1, x2)``.
    reference, disturbance : str
        Expressions of ``t`` (and ``x1``, ``x2`` for the disturbance), as in an experiment.
    dt, t_final : float
        Step and horizon, s.
    metrics : mapping, optional
        The ``metrics:`` section (threshold, mode, ...).
    **simulation
        Other fields of the ``simulation:`` section (``integrator``, ``control_update``,
        ``record_every``, ...).

    Returns
    -------
    Result
        With one metrics row and one trajectory (``result.trajectories[label]``).

    Raises
    ------
    ConfigError
        An invalid field (the lines name it as in an experiment, ``<dict> controllers[0]...``).
    SimulationError
        The run stopped (NaN/Inf, blow-up, state outside the plant's region): names the
        controller and the time.
    """
    doc = {"name": "simulate", "plant": dict(plant), "reference": reference,
           "disturbance": disturbance, "initial_state": {"x1": x0[0], "x2": x0[1]},
           "controllers": [dict(controller)],
           "simulation": {"dt": dt, "t_final": t_final, **simulation},
           "output": {"figures": {}, "timeseries": False}}
    if metrics is not None:
        doc["metrics"] = dict(metrics)
    result = run(doc)
    for exc in result.failures.values():
        raise exc
    return result


def bound(controller: Mapping):
    """The settling-time bound of a controller's parameters (``t_max`` of ``metrics.csv``).

    Parameters
    ----------
    controller : mapping
        A controller entry (``{"type": "proposed", "label": "p", "alpha1": 2}``); its
        parameters are validated as in an experiment.

    Returns
    -------
    Bound or None
        :class:`ffntsm_cli.model.bounds.Bound` (``t_max``, ``parts``, ``formula``, ``equation``), or
        None for a law the theory gives no bound for.

    Raises
    ------
    ConfigError
        An invalid parameter (the lines as :func:`load` words them, ``<dict> controllers[0]...``).
    """
    from ffntsm_cli.model import registry

    entry = dict(controller)
    entry.setdefault("label", str(entry.get("type", "controller")))
    experiment = experiment_around({"controllers": [entry]})
    return registry.create(registry.CONTROLLERS, experiment.controllers[0]).bound()


def experiment_around(part: Mapping):
    """A minimal experiment holding ``part`` (its ``controllers`` or ``plant``), validated.

    So that a controller or plant entry given alone gets the experiment's checks and error
    lines (``<dict> controllers[0].m2 = 3: ...``). The rest is a double integrator at rest
    with the open loop.
    """
    doc = {"name": "entry", "plant": {"type": "double_integrator"},
           "initial_state": {"x1": 0.0, "x2": 0.0},
           "controllers": [{"type": "open_loop", "label": "u0"}], **part}
    return load(doc)


__all__ = ["ConfigError", "Result", "SimulationError", "bound", "load", "run", "simulate_one",
           "validate"]
