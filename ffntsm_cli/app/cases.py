"""The one case expansion: an experiment's plugins, built once, and every simulation it runs.

Without ``cases:`` an experiment runs each controller on its plant. With them it runs every
controller on every case's plant (the top-level ``plant`` with the case's fields replaced,
:meth:`ffntsm_cli.config.models.Case.plant_config`), each run labelled
``<case>.<controller>`` (:func:`run_label`). :func:`build` does this once; the runner, the
reports (through :attr:`ffntsm_cli.report.base.RunOutputs.runs`) and ``ffntsm bound CONFIG``
(:mod:`ffntsm_cli.app.config_bounds`) read its :class:`Built`. With ``model:`` every run's
controllers see that nominal model (:func:`nominal_model`), also in every case: the cases
vary the truth, the model stays as written.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ffntsm_cli.model import registry
from ffntsm_cli.model.signals import Disturbance, Reference
from ffntsm_cli.report.base import ControllerRun

if TYPE_CHECKING:
    from ffntsm_cli.model.controllers.base import Controller
    from ffntsm_cli.model.plants.base import Plant


def run_label(case_label: str, controller_label: str) -> str:
    """Label of the run of one controller in one case: ``<case>.<controller>``."""
    return f"{case_label}.{controller_label}"


@dataclass(frozen=True)
class Built:
    """An experiment's plugins, instantiated.

    Attributes
    ----------
    plant : Plant
        The top-level plant.
    reference, disturbance : Reference, Disturbance
        The compiled signals.
    runs : tuple of ControllerRun
        Every simulation, case by case, each in the order of ``controllers``.
    """

    plant: Plant
    reference: Reference
    disturbance: Disturbance
    runs: tuple[ControllerRun, ...]

    @property
    def controllers(self) -> list[Controller]:
        """The controller of every run, in order (one per case and controller with cases)."""
        return [run.controller for run in self.runs]


def nominal_model(experiment, plant_config=None) -> Plant | None:
    """The controllers' nominal model on a run whose plant is ``plant_config`` (default: the
    top-level ``plant``): the ``model:`` section's plant, or None when the laws see the run's
    plant itself (no ``model:``, or one equal to that plant; the engine then runs the loop
    without a model, :func:`ffntsm_cli.engine.simulate.simulate`).

    Parameters
    ----------
    experiment : Experiment
        A validated config.
    plant_config : PlantParams, optional
        The run's plant (a case's, :meth:`ffntsm_cli.config.models.Case.plant_config`).

    Returns
    -------
    Plant or None
    """
    model = experiment.model
    if model is None or model == (experiment.plant if plant_config is None else plant_config):
        return None
    return registry.create(registry.PLANTS, model)


def build(experiment) -> Built:
    """Instantiate the plant, signals and every run of a validated experiment.

    Parameters
    ----------
    experiment : Experiment
        A validated config.

    Returns
    -------
    Built
    """
    plant = registry.create(registry.PLANTS, experiment.plant)
    constants = experiment.parameters or {}
    return Built(plant, Reference(experiment.reference, constants),
                 Disturbance(experiment.disturbance, constants),
                 tuple(expand(experiment, plant)))


def expand(experiment, plant: Plant) -> list[ControllerRun]:
    """The simulations of an experiment: one per controller, or per case and controller.

    Parameters
    ----------
    experiment : Experiment
        A validated config.
    plant : Plant
        The top-level plant (the plant of every run without ``cases:``).

    Returns
    -------
    list of ControllerRun
    """
    if not experiment.cases:
        model = nominal_model(experiment)
        return [ControllerRun(None, j, plant, registry.create(registry.CONTROLLERS, c), model)
                for j, c in enumerate(experiment.controllers)]
    runs = []
    for case in experiment.cases:
        config = case.plant_config(experiment.plant)
        case_plant, model = registry.create(registry.PLANTS, config), nominal_model(
            experiment, config)
        runs += [ControllerRun(case.label, j, case_plant, registry.create(
            registry.CONTROLLERS, c.model_copy(update={"label": run_label(case.label, c.label)})),
            model) for j, c in enumerate(experiment.controllers)]
    return runs
