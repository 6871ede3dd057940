"""Run the example estimator plugin `eso` on both engines and print how far apart they are.

Needs the plugin installed (pip install -e examples/custom_estimator). The plugin is found
through its entry point (group ``ffntsm.estimators``), as ffntsm finds its own. Prints one
JSON object: the engine each run used and the largest relative difference of the estimate,
the state and the input between them, and the estimate's error at the end.
"""

from __future__ import annotations

import json

import numpy as np

from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.realistic import sensor_vector
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model import registry
from ffntsm_cli.model.signals import Disturbance, Reference


def plugin(group, name, **params):
    """The plugin ``name`` of ``group`` with ``params`` (validated by its Params)."""
    return registry.create(group, registry.config_model(group, name)(type=name, **params))


def main():
    eso = plugin(registry.ESTIMATORS, "eso", omega=60.0)
    sen = sensor_vector("gaussian", (1e-5, 0.0), (0.0, 0.0),
                        estimator=(type(eso).x2_index, eso.values()))
    plant = plugin(registry.PLANTS, "double_integrator")
    # the open loop keeps the plant linear: an ulp of difference between numba's and numpy's
    # sin or log (the noise draws) stays an ulp instead of being amplified by a sliding mode
    law = plugin(registry.CONTROLLERS, "open_loop", label="open_loop")
    x0 = np.array([[2.0, -1.0], [1.0, 0.5], [-0.5, 0.2]])
    runs = {}
    for engine in ("numpy", "kernel"):
        o = SimulationOptions(dt=1e-3, t_final=3.0, engine=engine, sensor=tuple(sen),
                              sensor_seed=1, estimator="eso")
        runs[engine] = simulate(plant, law, Reference("0"), Disturbance("0.5*sin(2*t)"), x0, o)
    a, b = runs["numpy"], runs["kernel"]

    def rel(u, v):
        return float(np.max(np.abs(u - v)) / max(np.max(np.abs(u)), 1e-300))

    print(json.dumps({"engines": [a.info["engine"], b.info["engine"]],
                      "x2_estimate": rel(a.x2_measured, b.x2_measured), "x1": rel(a.x1, b.x1),
                      "u": rel(a.u, b.u),
                      "estimate_error_end": float(np.max(np.abs(a.x2_measured - a.x2)[-1]))}))


if __name__ == "__main__":
    main()
