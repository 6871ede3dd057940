"""``cases:`` on n joints: every controller on every case's plant, as for one joint.

A case replaces fields of the top-level ``plant`` (``{label: heavy, plant: {m2: 2.0}}`` on
the arm: a payload); an n-joint plant cannot change ``type``, so a case keeps the number of
joints and their names. ``ffntsm run`` runs every controller on every case's plant, each run
labelled ``<case>.<controller>`` (:func:`ffntsm_cli.app.cases.run_label`), with the file's
reference, disturbance and initial state; the controllers see the case's plant (the exact
model) unless the file has a ``model:``, which then stays as written in every case (the cases
vary the truth). :func:`case_problems` checks the section; :func:`case_experiments` gives the
experiment of each case.
"""

from __future__ import annotations

import numpy as np

from ffntsm_cli.config.checks import case_plants

#: The sections a file with ``cases`` cannot have on n joints (each studies one plant).
ALONE = ("sweep", "evidence", "uncertainty", "ablation")


def case_problems(experiment) -> list[tuple[tuple, str]]:
    """Every case's label (unique), plant fields (the plant's own, its type unchanged) and
    the initial state (in that case's plant's valid region), and the sections that do not
    combine with cases (:data:`ALONE`), each at its path."""
    plants, problems = case_plants(experiment)
    q = np.array(experiment.initial_state.x1, dtype=float)[None, :]
    dq = np.array(experiment.initial_state.x2, dtype=float)[None, :]
    for i, plant in enumerate(plants):
        if plant is not None and not bool(plant.inside(q, dq)[0]):
            problems.append((("cases", i, "plant"), f"the initial state must lie in the valid "
                                                   f"region {plant.valid_region} of this "
                                                   f"case's plant"))
    if experiment.cases:
        problems += [((name,), "does not combine with cases on n joints: run one experiment "
                               "per plant (a sweep over plant fields runs several)")
                     for name in ALONE if getattr(experiment, name, None) is not None]
    return problems


def case_experiments(experiment) -> list[tuple[str | None, object]]:
    """``[(case label, the experiment with that case's plant)]``, or ``[(None,
    experiment)]`` without cases."""
    if not experiment.cases:
        return [(None, experiment)]
    return [(case.label, experiment.model_copy(update={
        "plant": case.plant_config(experiment.plant)})) for case in experiment.cases]
