"""The estimator interface: what ``sensor.estimator: {type: NAME, ...}`` runs.

An estimator plugin is a subclass of :class:`Estimator` registered under the entry-point group
``ffntsm.estimators`` (the entry point's name is the ``type`` of the config entry), exactly as
the built-ins are in ffntsm's own ``pyproject.toml``::

    [project.entry-points."ffntsm.estimators"]
    levant = "ffntsm_cli.model.estimators.levant:Levant"

It declares

* ``Params``: its parameters, a :class:`~ffntsm_cli.model.params.Strict` model whose fields
  name their allowed ranges in their messages (:func:`~ffntsm_cli.model.params.between`);
  :meth:`Estimator.values` turns them into the parameter vector ``p`` (at most
  :data:`MAX_PARAMS` floats; by default the fields in their declared order);
* ``n_states`` (at most :data:`MAX_STATES`) and ``x2_index``, the component of its state ``z``
  that the controller gets as ``x2``;
* ``start(y1, p) -> z`` and ``update(z, y1, h, p) -> z``: module-level functions marked
  :func:`~ffntsm_cli.model.jit.jitable`, in ufunc style (they run on floats in the compiled
  kernel and on arrays of shape ``(N,)`` in the numpy loop), ``z`` a tuple of ``n_states``
  values. ``start`` gives the state at the first control sample from its measurement ``y1``;
  ``update`` takes the state of the previous sample to this one, ``h`` seconds later, with
  this sample's measurement ``y1``. Set them as ``start = staticmethod(my_start)``.
* optionally :meth:`Estimator.problems`: conditions that involve the control period (a
  stability bound on an explicit step, say), checked when the file is read.

The engine (:mod:`ffntsm_cli.engine.realistic`) carries ``p`` in the sensor vector and ``z``
in the loop's state, and the kernel generator binds ``start`` and ``update`` as globals of
the generated module (as it does a law), hashing their module's source into the kernel's name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numpy as np

from ffntsm_cli.model.jit import parameter_vector
from ffntsm_cli.model.params import Strict

#: Most states an estimator may have (the loop's state is a tuple of them).
MAX_STATES = 4
#: Most parameters an estimator may have (a fixed block of the sensor vector).
MAX_PARAMS = 8


class Estimator:
    """Base of estimator plugins (module docstring).

    Parameters
    ----------
    config : Params
        The validated ``sensor.estimator`` entry (its ``type`` included).
    """

    Params: ClassVar[type[Strict]] = Strict
    n_states: ClassVar[int] = 0
    x2_index: ClassVar[int] = 0
    start: ClassVar[Callable]
    update: ClassVar[Callable]

    def __init__(self, config):
        self.config = config

    def values(self) -> list[float]:
        """The parameter vector's entries: the ``Params`` fields in their declared order."""
        return [float(getattr(self.config, f)) for f in type(self).Params.model_fields]

    def vector(self) -> np.ndarray:
        """``p`` as the jitable functions take it (read-only float64; at most
        :data:`MAX_PARAMS` entries)."""
        return parameter_vector(self.values())

    def problems(self, h: float) -> list[tuple[str, str]]:
        """``(field, message)`` for each condition the parameters break at the control period
        ``h`` (s); none by default."""
        return []

    @classmethod
    def declaration_problems(cls) -> list[str]:
        """What is wrong with the plugin's declaration itself (sizes, functions): empty when
        it can run."""
        out = []
        if not 1 <= int(cls.n_states) <= MAX_STATES:
            out.append(f"n_states = {cls.n_states} must satisfy 1 <= n_states <= {MAX_STATES}")
        if not 0 <= int(cls.x2_index) < max(int(cls.n_states), 1):
            out.append(f"x2_index = {cls.x2_index} must satisfy 0 <= x2_index < n_states")
        for name in ("start", "update"):
            if not callable(getattr(cls, name, None)):
                out.append(f"{name} must be a jitable function (start = staticmethod(fn))")
        return out

    @classmethod
    def functions(cls) -> tuple[Callable, Callable]:
        """``(start, update)``."""
        return cls.start, cls.update
