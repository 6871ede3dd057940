"""The ablation of an n-joint experiment (``ablation:``; issue 13, "the robustness study").

The one-joint ablation (:mod:`ffntsm_cli.app.ablation`) on n joints: for each condition of
:mod:`ffntsm_cli.config.ablation` the file is rewritten with the non-ideal sections
(``model``, ``uncertainty``, ``sensor``, ``control``, ``actuator``) it does not keep removed
(:func:`ffntsm_cli.app.ablation.run_ablation`, the loop over the conditions), and every
controller runs on it with :func:`~ffntsm_cli.app.joint_robustness.run_joint_study`:

- a condition that keeps ``uncertainty`` is a Monte Carlo study of ``ablation.samples``
  samples drawn as the file says;
- a condition with sensor noise but no ``uncertainty`` runs the file's plant and initial
  state ``ablation.samples`` times, sample ``k`` with the noise of trajectory ``k``;
- a condition without randomness runs once.

The table, the claims and ROBUSTNESS.md are the one-joint ones
(:func:`~ffntsm_cli.app.ablation.condition_rows`, :func:`~ffntsm_cli.app.ablation.claims`,
:func:`ffntsm_cli.report.ablation_doc.write_ablation`), on the whole plant's columns.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.app.ablation import Ablation, run_ablation


def _noisy(experiment) -> bool:
    sen = experiment.sensor
    return sen is not None and any(bool(np.any(np.asarray(v) > 0))
                                   for v in (sen.std.x1, sen.std.x2))


def _condition(executor):
    """``run_condition(experiment, kept, samples, doc)``: one condition's study (module
    docstring) on ``executor``."""
    from ffntsm_cli.app.joint_robustness import run_joint_study
    from ffntsm_cli.app.joint_runner import build_joint

    def run(experiment, kept, samples, doc):
        n = None if "uncertainty" in kept else (samples if _noisy(experiment) else 1)
        return run_joint_study(experiment, build_joint(experiment), doc, executor, samples=n,
                               envelope=False)

    return run


def run_joint_ablation(experiment, data: dict, executor, study=None) -> Ablation:
    """Run every condition of ``experiment.ablation`` (module docstring) with
    :func:`ffntsm_cli.app.ablation.run_ablation`, each condition an n-joint study.

    Parameters
    ----------
    experiment : JointExperiment
        With ``ablation:``.
    data : dict
        Its document (after ``--set``).
    executor : Executor
        Where the conditions' tasks run (an open one, left open).
    study : Study, optional
        The file's own study, reused for the condition that keeps every section when it has
        the same number of samples.

    Returns
    -------
    Ablation
    """
    return run_ablation(experiment, data, study=study, run_condition=_condition(executor))
