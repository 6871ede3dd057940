"""The controller interface.

A controller plugin is a subclass of :class:`Controller` registered under the entry-point
group ``ffntsm.controllers``; the entry point's name is the ``type`` used in configs. It
declares its parameters as a :class:`ControllerParams` model and implements
:meth:`Controller.control` (vectorised over a batch of states) and, when the theory gives one,
:meth:`Controller.bound`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ffntsm_cli.params import Strict

Source = Literal["paper", "reconstructed", "user"]


class ControllerParams(Strict):
    """Fields every controller entry has; plugins add their gains. ``type`` is added by the
    registry from the entry-point name."""

    label: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    source: Source = "user"
    note: str = ""


@dataclass(frozen=True)
class ControlInput:
    """What a controller sees at one evaluation instant (arrays of shape ``(N,)``).

    Attributes
    ----------
    t : float
        Time, s.
    x1, x2 : ndarray
        Plant states.
    e1, e2 : ndarray
        Tracking errors ``x1 - x1d`` and ``x2 - x1d'`` (eq. (31)).
    x1d, dx1d, ddx1d : float or ndarray
        Reference and its exact derivatives.
    f, b : ndarray
        Nominal drift and input gain of the plant at ``(x1, x2)``.
    """

    t: float
    x1: np.ndarray
    x2: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    x1d: np.ndarray
    dx1d: np.ndarray
    ddx1d: np.ndarray
    f: np.ndarray
    b: np.ndarray


class Controller:
    """Base class of controller plugins.

    Parameters
    ----------
    params : ControllerParams
        Validated parameters (an instance of :attr:`Params` with ``type`` set).
    """

    Params: ClassVar[type[ControllerParams]] = ControllerParams
    #: One line for ``ffntsm list``.
    summary: ClassVar[str] = ""

    def __init__(self, params: ControllerParams):
        self.params = params

    @property
    def label(self) -> str:
        """The experiment's label of this controller."""
        return self.params.label

    def surface(self, e1, e2):
        """Sliding variable ``s(e1, e2)``."""
        raise NotImplementedError

    def control(self, c: ControlInput):
        """Control input and sliding variable at one instant.

        Parameters
        ----------
        c : ControlInput
            States, errors, reference derivatives and plant terms.

        Returns
        -------
        (u, s) : tuple of ndarray
        """
        raise NotImplementedError

    def bound(self):
        """The settling-time bound implied by the parameters (a :class:`ffntsm_cli.bounds.Bound`),
        or None when the theory gives none."""
        return None
