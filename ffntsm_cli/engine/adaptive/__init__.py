"""Error-controlled adaptive integration of the closed loop, every trajectory of a batch with
its own step size.

Modules
-------
:mod:`~ffntsm_cli.engine.adaptive.closed_loop`
    The batch right-hand side (:class:`ClosedLoop`, with the sliding motion on its surface),
    the settling band (:class:`Band`) and the per-trajectory outcomes (:class:`BatchResult`).
:mod:`~ffntsm_cli.engine.adaptive.schemes`
    The embedded schemes: Dormand-Prince 5(4), ROS3, dense output, norms.
:mod:`~ffntsm_cli.engine.adaptive.stepper`
    The per-trajectory step control: error norm, sliding motion, switching between the
    schemes, control updates, faults, recording and event location.
:mod:`~ffntsm_cli.engine.adaptive.driver`
    The entry points: :func:`integrate`, :func:`simulate_adaptive` (the engine's
    ``integrator: adaptive``) and :func:`settling_batch` (the fixed-time evidence).
:mod:`~ffntsm_cli.engine.adaptive.joints`
    The same on plants of n joints: :class:`~ffntsm_cli.engine.adaptive.joints.JointClosedLoop`,
    :func:`~ffntsm_cli.engine.adaptive.joints.simulate_joints_adaptive` and
    :func:`~ffntsm_cli.engine.adaptive.joints.joint_settling_batch`.
"""

from ffntsm_cli.engine.adaptive.closed_loop import (
    FAILURES,
    HORIZON,
    SETTLED,
    Band,
    BatchResult,
    ClosedLoop,
)
from ffntsm_cli.engine.adaptive.driver import (
    MAX_STEPS,
    integrate,
    settling_batch,
    simulate_adaptive,
)

__all__ = ["FAILURES", "HORIZON", "MAX_STEPS", "SETTLED", "Band", "BatchResult", "ClosedLoop",
           "integrate", "settling_batch", "simulate_adaptive"]
