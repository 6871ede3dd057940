"""The fixed-time evidence's files on n > 1 joints (the numbers and the method:
:mod:`ffntsm_cli.app.joint_evidence`).

Written into the run directory beside the n-joint run's own files:

* ``evidence.csv``: one row per controller: the overall bound (the largest of its joints'),
  the worst settling time and its initial state, the median, the counts of trajectories
  settled, not settled and failed (and the redraws outside the valid region), ``holds`` (every
  trajectory settled and the worst within the bound), the margin and a verdict;
* ``settling_vs_x0.png``: settling time against ``|x0|``, one panel per controller, with its
  bound (the one-joint figure, :func:`ffntsm_cli.report.evidence.settling_figure`);
* ``EVIDENCE.md``: the definition, the settings and the table.
"""

from __future__ import annotations

from pathlib import Path

from ffntsm_cli.report.evidence import FIGURE, REPORT, TABLE, _md_table, settling_figure
from ffntsm_cli.report.figures import save_for
from ffntsm_cli.report.tables import write_csv

COLUMNS = ["label", "controller", "bound", "t_max", "n", "redrawn", "settled", "not_settled",
           "failed", "failures", "integrator", "dt", "worst_time", "worst_r", "worst_x0",
           "median_time", "closest_not_settled", "holds", "margin", "verdict"]


def _method(cfg, sim) -> str:
    """The definition of the settling time and the integrator that measured it."""
    band = (f"every joint is in the band `|e1_i| <= {cfg.threshold:g}` and "
            f"`|e2_i| <= {cfg.threshold2:g}`, within `t_max = {cfg.t_max:g}` s.")
    if sim.integrator == "adaptive":
        step = "" if sim.max_step is None else f", `max_step = {sim.max_step:g}` s"
        return (f"**Settling time**: the first instant at which {band} **Adaptive**: each "
                "trajectory runs on the n-joint adaptive integrator (Dormand-Prince 5(4), ROS3 "
                f"on stiff stretches) with `rtol = {sim.rtol:g}`, `atol = {sim.atol:g}`{step}, "
                "the law evaluated at every stage, and the band entry is located between steps "
                "on the dense output (not resolved to a sample).")
    return (f"**Settling time**: the first sample `t_k = k dt` at which {band} **Fixed step**: "
            "the n-joint engines have no adaptive integrator, so each trajectory runs on the "
            f"compiled n-joint engine with `{sim.integrator}` at "
            f"`dt = {sim.dt:g}` s, the control sampled at `k dt` and held (the one-joint "
            "evidence uses the adaptive integrator); the settling time is resolved to `dt`, and "
            "the sample's range is where the fixed step is stable.")


def report_text(experiment, r, redrawn, rows) -> str:
    """EVIDENCE.md of an n-joint experiment."""
    cfg, sim = experiment.evidence, experiment.simulation
    n = len(experiment.joints)
    lines = [
        f"# Fixed-time evidence: {experiment.name}",
        "",
        f"Plant `{experiment.plant.type}` (joints {', '.join(experiment.joints)}), reference "
        f"`{experiment.reference}`, disturbance `{experiment.disturbance}`. {cfg.n} initial "
        f"states `x0 = r u`, `u` uniform on the unit sphere of R^{2 * n} (every joint's "
        f"position and rate), `r` log-uniform over [{cfg.r_min:g}, {cfg.r_max:g}], "
        f"`numpy.random.default_rng({cfg.seed})`; {redrawn} draws outside the valid region "
        "were redrawn.",
        "",
        _method(cfg, sim) + " The bound is each controller's overall one, the largest of its "
        "joints' (exact model, `|d_i|` below joint i's switching gain). `holds` needs every "
        "trajectory settled and the worst within the bound.",
        "",
        "## Worst case against each bound (`evidence.csv`)",
        "",
        *_md_table(["label", "t_max", "n", "settled", "not_settled", "failed", "worst_time",
                    "median_time", "worst_r", "holds", "margin"], rows),
        "",
        *[f"- **{row['label']}**, {row['bound']}: {row['verdict']}." for row in rows],
        "",
        f"![settling time against |x0|]({FIGURE})",
        "",
    ]
    return "\n".join(lines)


def write_joint_evidence(run_dir: Path, experiment, r, redrawn, evidence, rows) -> None:
    """Write ``evidence.csv``, ``settling_vs_x0.png`` and ``EVIDENCE.md`` into ``run_dir``."""
    write_csv(run_dir / TABLE, COLUMNS, rows)
    out = experiment.output
    save_for(settling_figure(r, evidence, experiment.evidence.t_max, dpi=out.dpi), run_dir,
             FIGURE, out)
    (run_dir / REPORT).write_text(report_text(experiment, r, redrawn, rows), encoding="utf-8")
