"""The double integrator ``x1' = x2, x2' = u + d`` (f = 0, b = 1)."""

from __future__ import annotations

import numpy as np

from ffntsm_cli.plants.base import Plant, PlantParams


class DoubleIntegratorParams(PlantParams):
    """The double integrator has no parameters."""


class DoubleIntegrator(Plant):
    """``x1' = x2, x2' = u + d``: eq. (3) with ``f = 0`` and ``b = 1``."""

    Params = DoubleIntegratorParams
    state_names = ("x1", "x2")

    def fb(self, x1, x2):
        """``f = 0``, ``b = 1``."""
        return np.zeros_like(x1), np.ones_like(x1)
