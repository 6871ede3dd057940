"""``ffntsm bench``: the cost of the realistic loop (issue 12) against the ideal one.

The closed loop is the bench's Simulation 2 (:mod:`ffntsm_cli.app.bench`) with every part of
the realistic loop on at once, each doing real work at every step:

* a nominal model other than the plant (the pendulum's mass 20 % off: the law evaluates the
  model's ``f^, b^`` beside the plant's ``f, b``);
* a sensor: Gaussian noise on ``x1``, quantization of ``x1``, and ``x2`` estimated by Levant's
  differentiator from the noisy ``x1`` (``measured: [x1]``);
* a control period of one step ``dt`` (the ideal loop's own sampling, so that both evaluate
  the law equally often) and a delay of two samples;
* an actuator with a limit, a rate limit, a first-order lag and a dead zone.

The targets (issue 12): per trajectory-step, the realistic loop costs at most
:data:`REALISTIC_TARGET` times the ideal loop, compiled, for one trajectory with a record and
for a batch without one. Both ratios are of two times measured here in the same run.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ffntsm_cli.app.bench_table import Row, ratio, target

#: Most the realistic loop may cost per trajectory-step, as a multiple of the ideal loop's.
REALISTIC_TARGET = 1.5


def realistic_options(options):
    """``options`` with every part of the realistic loop on (module docstring)."""
    from ffntsm_cli.engine.realistic import sensor_vector
    from ffntsm_cli.model.actuator import actuator_vector
    from ffntsm_cli.model.differentiator import LevantParams

    levant = LevantParams(L=20.0)
    sensor = sensor_vector("gaussian", std=(1e-4, 0.0), quantization=(1e-5, 0.0),
                           levant=(levant.L, levant.lambda1, levant.lambda0))
    actuator = actuator_vector(limit=25.0, rate_limit=2e4, lag=1e-3, dead_zone=1e-3)
    return dataclasses.replace(options, control_steps=1, control_delay=2,
                               actuator=tuple(actuator), sensor=tuple(sensor), sensor_seed=1)


def nominal_model(plant):
    """The bench pendulum's model: its pole mass 20 % above the plant's."""
    from ffntsm_cli.model.registry import PLANTS, config_model, create

    m = float(plant.params.m)
    return create(PLANTS, config_model(PLANTS, "inverted_pendulum")(
        type="inverted_pendulum", m=1.2 * m))


def realistic_part(z, plant, ctrl, ref, dist, x0, xb, t_single: float, t_batch: float,
                   best, log):
    """Time the realistic loop as the bench timed the ideal one.

    Parameters
    ----------
    z : Sizes
        The bench's horizons, step, batch size and repeats.
    plant, ctrl, ref, dist
        The bench's closed loop.
    x0, xb : tuple, ndarray
        The single trajectory's initial state and the batch's.
    t_single, t_batch : float
        Seconds of the ideal loop, one trajectory with a record over ``z.horizon`` and the
        batch without one over ``z.batch_horizon``, measured in this run.
    best : callable
        ``best(fn, repeat) -> (seconds, result)``, the bench's timer.
    log : callable
        Progress lines.

    Returns
    -------
    rows, targets : list
        Two :class:`~ffntsm_cli.app.bench_table.Row` and the two targets.
    """
    from ffntsm_cli.engine.options import SimulationOptions
    from ffntsm_cli.engine.simulate import simulate

    model = nominal_model(plant)

    def sim(states, **kw):
        options = realistic_options(SimulationOptions(dt=z.dt, **kw))
        return simulate(plant, ctrl, ref, dist, states, options, model=model)

    sim(x0, t_final=1000 * z.dt, engine="kernel", record=False)  # compile or load
    log("realistic loop: kernel ready")
    t_real, tr = best(lambda: sim(x0, t_final=z.horizon, engine="kernel"), z.repeat)
    u = np.asarray(tr.column("u_applied"))
    n = int(round(z.horizon / z.dt))
    rows = [Row("ffntsm single, realistic loop", z.horizon, t_real, t_real * 10.0 / z.horizon,
                (float(tr.x1[-1, 0]), float(tr.x2[-1, 0])),
                note=f"{t_real / n * 1e9:.0f} ns/step, max |u applied| "
                     f"{float(np.max(np.abs(u))):.3g} N")]
    t_real_batch, sb = best(lambda: sim(xb, t_final=z.batch_horizon, engine="kernel",
                                        record=False), z.repeat)
    rows.append(Row(f"ffntsm batch {z.batch}, realistic loop", z.batch_horizon, t_real_batch,
                    float("nan"), note=f"{int(np.asarray(sb.ok).sum())} ok"))
    targets = [target("realistic loop / ideal loop, single (per step)",
                      ratio(t_real, t_single), "<=", REALISTIC_TARGET),
               target("realistic loop / ideal loop, batch (per step)",
                      ratio(t_real_batch, t_batch), "<=", REALISTIC_TARGET)]
    return rows, targets
