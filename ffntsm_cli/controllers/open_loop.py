"""No control at all: ``u = 0``. For plants that are themselves the system under study,
such as ``sliding_dynamics`` (system (6) / eq. (27)) in Simulation 1."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ffntsm_cli.controllers.base import ControlInput, Controller, ControllerParams


class OpenLoopParams(ControllerParams):
    """The open loop has no gains."""


class OpenLoop(Controller):
    """``u = 0``; the reported sliding variable is ``s = e1``."""

    Params = OpenLoopParams
    summary = "no control (u = 0), for open-loop plants such as sliding_dynamics"
    #: With ``u = 0`` the closed loop is the plant, so the plant's own bound (if any) applies.
    closed_loop_is_plant: ClassVar[bool] = True

    def surface(self, e1, e2):
        """``s = e1``."""
        return e1

    def control(self, c: ControlInput):
        """``u = 0``, ``s = e1``."""
        return np.zeros_like(c.x1), c.e1
