"""Which compiled kernel a fixed-step run of :func:`ffntsm_cli.engine.simulate.simulate` takes
(:func:`kernel_for`), and the kernel a run will need, known before it runs
(:func:`kernel_need`: what :mod:`ffntsm_cli.engine.compile_ahead` builds in child processes)."""

from __future__ import annotations

import numpy as np

from ffntsm_cli.engine.parameters import (
    ParameterBlock,
    constants_of,
    controller_state,
    discrete_state,
    pure,
)
from ffntsm_cli.engine.realistic import estimator_functions

#: ``auto`` runs the numpy loop below this much work (trajectory-steps, weighted for batches;
#: see :func:`_work`): about 0.3 s of numpy, what loading numba and a cached kernel costs.
KERNEL_MIN_WORK = 2000


def _work(n_traj: int, n: int, groups: int = 1) -> float:
    """Trajectory-steps as the numpy loop feels them: its cost per step is a fixed overhead
    per group of trajectories sharing their parameters (it runs each group apart,
    :meth:`ParameterBlock.groups`) plus a small share per trajectory (about 400 trajectories
    double it)."""
    return (n + 1) * (groups + n_traj / 400.0)


def kernel_for(plant, controller, disturbance, n_traj, n, engine, parameters, z0, model=None,
               realistic=False, names=(), estimator=None, nd=0, plan_only=False):
    """The kernel module for this run, or ``(None, why not)`` (``plan_only``: its
    :class:`~ffntsm_cli.engine.kernels.Need` in place of the module, nothing built)."""
    if engine == "auto" and _work(n_traj, n, len(np.unique(parameters.index))) < KERNEL_MIN_WORK:
        return None, f"run below {KERNEL_MIN_WORK} steps of work: the numpy loop is quicker"
    ck, pk = pure(controller), pure(plant)
    src = disturbance.kernel_source()
    if ck is None:
        return None, f"controller {type(controller).__name__} has no pure law (kernel())"
    if pk is None:
        return None, f"plant {type(plant).__name__} has no pure terms (kernel())"
    mk = None if model is None else pure(model)
    if model is not None and mk is None:
        return None, f"model {type(model).__name__} has no pure terms (kernel())"
    if src is None:
        return None, "the disturbance has no printable expression"
    from ffntsm_cli.engine import kernels

    sizes = (parameters.controller.shape[1], parameters.plant.shape[1], z0.shape[1])
    return (kernels.plan if plan_only else kernels.load)(
        ck.law, pk.terms, pk.valid, pk.first_order, src, sizes,
        None if mk is None else (mk.terms, parameters.model.shape[1]), realistic,
        constants=names, estimator=estimator, discrete=nd)


def kernel_need(plant, controller, reference, disturbance, x0, options, model=None):
    """The :class:`~ffntsm_cli.engine.kernels.Need` of the kernel that
    ``simulate(plant, controller, reference, disturbance, x0, options, model=model)`` loads
    (the same arguments to :func:`kernel_for`), or None when it loads none (numpy engine, the
    adaptive integrator, a small run, a plugin without a pure form; bad arguments, which the
    run itself reports)."""
    if options.engine == "numpy" or options.method not in ("rk4", "euler"):
        return None
    try:
        x0 = np.atleast_2d(np.asarray(x0, dtype=float))
        model = None if model is plant else model
        names, values = constants_of(reference, disturbance)
        parameters = ParameterBlock.of(controller, plant, x0.shape[0], model=model,
                                       constants=values)
        z0 = controller_state(controller, x0.shape[0])
        nd = discrete_state(controller, x0.shape[0]).shape[1]
        need, _ = kernel_for(plant, controller, disturbance, x0.shape[0], options.steps,
                             options.engine, parameters, z0, model, options.realistic, names,
                             estimator_functions(options), nd, plan_only=True)
    except Exception:  # noqa: BLE001 - the run raises it, with its message
        return None
    return need
