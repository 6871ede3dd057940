"""python-control interop: ffntsm's controllers, plants and references as I/O systems.

``ff.interop.as_nlsys(controller, plant=...)`` wraps a controller's law as a static
``control.NonlinearIOSystem`` (no states; inputs ``x1, x2, x1d, dx1d, ddx1d``; output ``u``),
so that a python-control user can interconnect it with a model of their own. The plant's
nominal ``f(x)``, ``b(x)`` enter the law (the equivalent-control part of eq. (33)), so the
controller is built for a plant. :func:`plant_nlsys` and :func:`reference_nlsys` give
ffntsm's own plant (``x1' = x2, x2' = f + b u + d``, eq. (30)) and reference generator as
systems too, for a loop made only of ffntsm's pieces. Needs the optional extra ``control``
(``pip install 'ffntsm_cli[control]'``).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ffntsm_cli.api.result import optional_import

#: The inputs of :func:`as_nlsys`'s system, in order.
CONTROLLER_INPUTS = ("x1", "x2", "x1d", "dx1d", "ddx1d")


def _control(what: str):
    return optional_import("control", "control", what)


def _plugin(group: str, entry):
    """A plugin instance from its config entry (validated as in an experiment)."""
    from ffntsm_cli.api import experiment_around
    from ffntsm_cli.model import registry

    if not isinstance(entry, Mapping):
        return entry  # already an instance
    entry = dict(entry)
    if group == registry.CONTROLLERS:
        entry.setdefault("label", str(entry.get("type", "controller")))
        return registry.create(group, experiment_around({"controllers": [entry]}).controllers[0])
    return registry.create(group, experiment_around({"plant": entry}).plant)


def _one(v) -> np.ndarray:
    return np.array([float(v)])


def as_nlsys(controller, plant, *, name: str | None = None):
    """A controller as a static python-control system.

    Parameters
    ----------
    controller : mapping or Controller
        A controller entry as in an experiment (``{"type": "proposed", "label": "p", ...}``)
        or a controller instance.
    plant : mapping or Plant
        The plant the law is designed for (its nominal ``f(x)``, ``b(x)``): a ``plant:`` entry
        (``{"type": "inverted_pendulum"}``) or an instance. Second-order plants only.
    name : str, optional
        The system's name (default: the controller's label).

    Returns
    -------
    control.NonlinearIOSystem
        No states; inputs ``x1, x2, x1d, dx1d, ddx1d`` (the states and the reference with its
        first two derivatives); output ``u``. Its output function evaluates the controller's
        :meth:`~ffntsm_cli.model.controllers.base.Controller.control` at the instant, as the engine
        does with ``control_update: continuous``.

    Raises
    ------
    ModuleNotFoundError
        Without python-control (``pip install 'ffntsm_cli[control]'``).
    ConfigError
        An invalid controller or plant entry.
    ValueError
        For a first-order plant (its input enters ``x1'``: no ``x2`` to feed back), or a
        controller with states of its own (``state_names``, e.g. ``super_twisting``'s ``v``):
        this system has none to carry them.
    """
    from ffntsm_cli.model import registry
    from ffntsm_cli.model.controllers.base import ControlInput

    ct = _control("ffntsm_cli.api.interop.as_nlsys()")
    ctrl = _plugin(registry.CONTROLLERS, controller)
    plant_ = _plugin(registry.PLANTS, plant)
    if plant_.first_order:
        raise ValueError(f"as_nlsys: plant {type(plant_).__name__} is first order; the "
                         "controller's inputs are those of a second-order plant")
    if ctrl.carried_state_names:
        raise ValueError(f"as_nlsys: controller '{ctrl.label}' carries the states "
                         f"{', '.join(ctrl.carried_state_names)}; the system built here has none "
                         "(simulate it with ffntsm's engine)")

    def output(t, x, inputs, params):
        x1, x2, r, dr, ddr = (_one(v) for v in inputs)
        f, b = plant_.fb(x1, x2)
        u, _ = ctrl.control(ControlInput(float(t), x1, x2, x1 - r, x2 - dr, r, dr, ddr,
                                         np.asarray(f, float), np.asarray(b, float)))
        return np.asarray(u, dtype=float).reshape(1)

    return ct.nlsys(None, output, inputs=list(CONTROLLER_INPUTS), outputs=["u"],
                    name=name or ctrl.label)


def plant_nlsys(plant, disturbance: str = "0", *, name: str = "plant"):
    """ffntsm's plant as a python-control system (eq. (30) form).

    Parameters
    ----------
    plant : mapping or Plant
        A ``plant:`` entry or an instance (second order).
    disturbance : str
        ``d(t, x1, x2)`` as in an experiment.
    name : str
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem
        States ``x1, x2``; input ``u``; outputs ``x1, x2``:
        ``x1' = x2, x2' = f(x) + b(x) u + d(t, x)``.

    Raises
    ------
    ModuleNotFoundError
        Without python-control.
    ValueError
        For a first-order plant.
    """
    from ffntsm_cli.model import registry
    from ffntsm_cli.model.signals import Disturbance

    ct = _control("ffntsm_cli.api.interop.plant_nlsys()")
    plant_ = _plugin(registry.PLANTS, plant)
    if plant_.first_order:
        raise ValueError(f"plant_nlsys: plant {type(plant_).__name__} is first order")
    d = Disturbance(disturbance)

    def update(t, x, u, params):
        x1, x2 = _one(x[0]), _one(x[1])
        f, b = plant_.fb(x1, x2)
        return np.array([x[1], float(f[0] + b[0] * u[0] + np.asarray(d(t, x1, x2)).ravel()[0])])

    return ct.nlsys(update, lambda t, x, u, params: x, inputs=["u"], outputs=["x1", "x2"],
                    states=["x1", "x2"], name=name)


def reference_nlsys(reference: str, *, name: str = "reference"):
    """A reference ``x1d(t)`` and its exact derivatives as a python-control source.

    Parameters
    ----------
    reference : str
        An expression of ``t`` as in an experiment (``"sin(0.5*pi*t)"``).
    name : str
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem
        No states, no inputs; outputs ``x1d, dx1d, ddx1d`` (the derivatives exact, from
        sympy, as the engine uses them).

    Raises
    ------
    ModuleNotFoundError
        Without python-control.
    """
    from ffntsm_cli.model.signals import Reference

    ct = _control("ffntsm_cli.api.interop.reference_nlsys()")
    ref = Reference(reference)

    def output(t, x, u, params):
        return np.array([float(np.asarray(v).ravel()[0]) for v in ref(np.array([float(t)]))])

    return ct.nlsys(None, output, inputs=0, outputs=["x1d", "dx1d", "ddx1d"],
                    name=name)


__all__ = ["CONTROLLER_INPUTS", "as_nlsys", "plant_nlsys", "reference_nlsys"]
