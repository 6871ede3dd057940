"""What ``uncertainty:`` may vary on a plant of n joints, and its checks (issue 13, "the
robustness study"; docs/multi_joint.md, section "uncertainty").

The section is the one-joint :class:`~ffntsm_cli.config.uncertainty.UncertaintyConfig`
(``samples``, ``seed``, ``vary``, ``figures``); its paths are

- ``plant.<field>``: a number of the true plant's parameters, in the plugin's range (the
  controllers keep the nominal model: ``model:``, else the plant as written);
- ``initial_state.x1.<i>``, ``initial_state.x2.<i>``: joint ``i``'s position or rate at
  ``t = 0`` (``i`` from 0; a sample outside the valid region is an ``invalid`` row).

- ``sensor.seed`` (with a ``sensor:`` section): the noise's seed, whole numbers
  ``0 <= seed < 2^63``; sample ``k`` has the noise of trajectory ``k`` under its drawn seed
  (without it, under the file's seed).

``parameters.*`` of one joint is not there (n-joint files have no ``parameters:``).
"""

from __future__ import annotations

from ffntsm_cli.config.uncertainty_paths import SENSOR_SEED, plant_paths


def joint_study_paths(experiment) -> dict[str, tuple]:
    """The paths an n-joint study may vary: path -> ``(ValidRange, the file's value)``."""
    from ffntsm_cli.config.uncertainty import ValidRange

    out = plant_paths(experiment.plant)
    for key in ("x1", "x2"):
        for i, value in enumerate(getattr(experiment.initial_state, key)):
            out[f"initial_state.{key}.{i}"] = (ValidRange(), float(value))
    if experiment.sensor is not None:
        out[SENSOR_SEED] = (ValidRange(0, 2.0**63, lo_open=False, integer=True,
                                       source="a noise seed"), float(experiment.sensor.seed))
    return out


def joint_uncertainty_problems(experiment) -> list[tuple[tuple, str]]:
    """Unknown paths (with the closest valid one) and distributions that can never fall in
    their field's range, each at ``("uncertainty", "vary", path)``."""
    from ffntsm_cli.config.field_errors import FieldErrors
    from ffntsm_cli.config.uncertainty import draw_samples, unknown_paths

    spec = experiment.uncertainty
    if spec is None:
        return []
    paths = joint_study_paths(experiment)
    problems = [(("uncertainty", *p), m + " (an n-joint study can vary plant.<field>, "
                                          "initial_state.x1.<i>, initial_state.x2.<i> and, with a "
                                          "sensor, sensor.seed)")
                for p, m in unknown_paths(spec, paths)]
    known = {k: v for k, v in spec.vary.items() if k.strip() in paths}
    if known:
        try:
            draw_samples(spec.model_copy(update={"vary": known, "samples": 1}),
                         {k: r for k, (r, _) in paths.items()},
                         {k: x for k, (_, x) in paths.items()})
        except FieldErrors as exc:
            problems += [(("uncertainty", *p), m) for p, m in exc.items]
    return problems
