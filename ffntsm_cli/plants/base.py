"""The plant interface: nominal ``f``, ``b`` and the region where the model is valid."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ffntsm_cli.params import Strict


class PlantParams(Strict):
    """Parameters of a plant; subclasses add fields. ``type`` is added by the registry."""


class Plant:
    """A second-order plant ``x1' = x2, x2' = f(x) + b(x) u + d`` (eq. (3)).

    Subclasses set :attr:`Params` and :attr:`valid_region`, and implement :meth:`fb`
    (and :meth:`valid` when the model is not valid everywhere). A first-order plant
    ``x1' = f + b u + d`` sets :attr:`first_order` and implements :meth:`rate` instead.

    Parameters
    ----------
    params : PlantParams
        Validated parameters.
    """

    Params: ClassVar[type[PlantParams]] = PlantParams
    #: Human description of the valid region, used in error messages.
    valid_region: ClassVar[str] = "all of R^2"
    #: Units of (x1, x2, u) for figure labels.
    units: ClassVar[tuple[str, str, str]] = ("", "", "")
    #: Names of (x1, x2) for figure labels.
    state_names: ClassVar[tuple[str, str]] = ("x1", "x2")
    #: True for a first-order plant ``x1' = f(t, x1) + b(t, x1) u + d``: the engine then
    #: integrates ``x1`` only, through :meth:`rate`, and records ``x2`` as ``x1'``.
    first_order: ClassVar[bool] = False

    def __init__(self, params: PlantParams):
        self.params = params

    def fb(self, x1, x2):
        """Nominal drift ``f(x)`` and input gain ``b(x)``, elementwise.

        Parameters
        ----------
        x1, x2 : ndarray
            States.

        Returns
        -------
        (f, b) : tuple of ndarray
        """
        raise NotImplementedError

    def rate(self, t, x1):
        """First-order plants only: drift and input gain of ``x1' = f + b u + d``.

        Parameters
        ----------
        t : float
            Time, s.
        x1 : ndarray
            State.

        Returns
        -------
        (f, b) : tuple of ndarray
        """
        raise NotImplementedError

    def valid(self, x1, x2):
        """Boolean mask: where the state lies in the model's valid region."""
        return np.isfinite(x1) & np.isfinite(x2)

    def validate_initial_state(self, x1: float, x2: float) -> str | None:
        """A message when the initial state is outside the valid region, else None."""
        if not bool(np.all(self.valid(np.asarray(x1), np.asarray(x2)))):
            return f"initial state must lie in the valid region {self.valid_region}"
        return None
