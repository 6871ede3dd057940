"""ablation.csv, ablation_claims.csv and ROBUSTNESS.md of a run with ``ablation:``.

The numbers are those of :mod:`ffntsm_cli.app.ablation`; this module only writes them, the
markdown from the same rows as the CSV files beside it.
"""

from __future__ import annotations

import math
from pathlib import Path

from ffntsm_cli.report.tables import write_csv

ABLATION_COLUMNS = ("condition", "sections", "label", "controller", "samples", "failed",
                    "share_held", "median_convergence_time", "median_tv", "median_effort",
                    "median_max_abs_u")
CLAIM_COLUMNS = ("condition", "claim", "statement", "proposed", "best_other",
                 "best_other_label", "holds")


def _num(x, unit: str = "", digits: int = 4) -> str:
    x = float(x)
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "never" if unit == " s" else "inf"
    return f"{x:.{digits}g}{unit}"


def _g(v) -> str:
    """A number as ``{:g}``; one per joint or input as ``[a, b]``."""
    return f"[{', '.join(f'{x:g}' for x in v)}]" if isinstance(v, list) else f"{v:g}"


def describe_sections(experiment) -> dict[str, str]:
    """One line per non-ideal section of the file: what it changes."""
    out = {}
    if experiment.model is not None:
        out["model"] = "the controllers use a nominal model other than the plant"
    if experiment.uncertainty is not None:
        vary = ", ".join(f"`{k}` ~ {v}" for k, v in experiment.uncertainty.vary.items())
        out["uncertainty"] = (f"the true plant is drawn ({vary}, seed "
                              f"{experiment.uncertainty.seed}); the controllers keep the "
                              "nominal model")
    if experiment.sensor is not None and not hasattr(experiment.sensor, "vector"):  # n joints
        sen = experiment.sensor
        out["sensor"] = (f"{sen.noise} noise, std {_g(sen.std.x1)} on the positions and "
                         f"{_g(sen.std.x2)} on the rates, quantization "
                         f"{_g(sen.quantization.x1)} / {_g(sen.quantization.x2)}")
    elif experiment.sensor is not None:
        v, sen = experiment.sensor.vector(), experiment.sensor
        est = (f" (x2 estimated from the measured x1 by the {sen.estimator.type} estimator)"
               if "x2" not in sen.measured else "")
        out["sensor"] = (f"{('no', 'gaussian', 'uniform')[int(v[0])]} noise, std "
                         f"{v[1]:g} rad on x1 and {v[2]:g} rad/s on x2, quantization "
                         f"{v[3]:g} / {v[4]:g}{est}")
    if experiment.control is not None:
        c = experiment.control
        period = experiment.simulation.dt if c.period is None else c.period
        out["control"] = (f"control period {period:g} s (zero-order hold), delay of "
                          f"{c.delay} sample(s)")
    if experiment.actuator is not None:
        parts = {k: v for k, v in experiment.actuator.model_dump().items() if v is not None}
        out["actuator"] = "actuator " + ", ".join(f"{k} {_g(v)}" for k, v in parts.items())
    return out


def write_ablation(tmp: Path, experiment, names, sections, samples, rows, claims,
                   summary=None) -> None:
    """Write ablation.csv, ablation_claims.csv and ROBUSTNESS.md into ``tmp``.

    Parameters
    ----------
    tmp : Path
        The staged run directory.
    experiment : Experiment
        The validated config (for the descriptions of its sections).
    names, sections, samples, rows, claims
        The fields of :class:`ffntsm_cli.app.ablation.Ablation`.
    summary : list of dict, optional
        The rows of robustness_summary.csv of the file's own study.
    """
    write_csv(tmp / "ablation.csv", list(ABLATION_COLUMNS), rows)
    write_csv(tmp / "ablation_claims.csv", list(CLAIM_COLUMNS), claims)
    (tmp / "ROBUSTNESS.md").write_text(markdown(experiment, names, sections, samples, rows,
                                                claims, summary), encoding="utf-8")


def markdown(experiment, names, sections, samples, rows, claims, summary) -> str:
    """The text of ROBUSTNESS.md."""
    what = describe_sections(experiment)
    u_unit = " N" if not hasattr(experiment, "joints") else ""
    effort = experiment.metrics.effort
    band = experiment.metrics.threshold
    into = f"|e1| <= {band:g} rad"
    if hasattr(experiment, "joints"):  # n joints: the whole plant's |e|
        into = f"|e| ({experiment.metrics.norm}) <= {_g(band)}"
    lines = [f"# Robustness: {experiment.name}", "",
             experiment.description.strip(), "",
             f"Written by `ffntsm run` from the experiment `{experiment.name}` "
             "(`config.resolved.yaml` beside this page): every number below is read from "
             "`ablation.csv`, `ablation_claims.csv` and `robustness_summary.csv`, also beside "
             "it.", "", "## The conditions", "",
             "Each condition runs the comparison with the non-ideal sections it names and "
             "without the others; `ideal` has none, `all` is the file as written.", ""]
    for s, text in what.items():
        lines.append(f"- `{s}`: {text}.")
    lines += ["", "| condition | sections | samples |", "|---|---|---|"]
    lines += [f"| {n} | {'+'.join(sections[n]) or 'none'} | {samples[n]} |" for n in names]
    lines += ["", "## Ablation", "",
              f"Medians over all samples of a condition. The convergence time is the "
              f"{experiment.metrics.mode.replace('_', ' ')} into {into}; a run "
              "that fails, or never enters the band, counts as infinitely slow (a median of "
              "`never` means at least half the samples did not converge), and a failed run as "
              f"infinite TV and effort. *held*: the share of samples that entered the band and "
              f"stayed in it to the end. Effort: `{effort}`.", "",
              "| condition | controller | failed | held | median t_c | median TV | "
              "median effort | median max abs(u) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['condition']} | {r['label']} | {r['failed']}/{r['samples']} | "
                     f"{_num(r['share_held'], digits=3)} | "
                     f"{_num(r['median_convergence_time'], ' s')} | {_num(r['median_tv'])} | "
                     f"{_num(r['median_effort'])} | {_num(r['median_max_abs_u'], u_unit)} |")
    if claims:
        lines += ["", "## The paper's comparative claims, condition by condition", "",
                  "A claim holds when the proposed controller's median is finite and strictly "
                  "smaller than every other controller's.", "",
                  "| condition | claim | proposed | best other | holds |", "|---|---|---|---|---|"]
        for c in claims:
            unit = " s" if c["claim"] == "fastest" else ""
            lines.append(f"| {c['condition']} | {c['statement']} | {_num(c['proposed'], unit)}"
                         f" | {_num(c['best_other'], unit)} ({c['best_other_label']}) | "
                         f"{'yes' if c['holds'] else 'no'} |")
        lines += ["", "Survives under: " + _survivors(claims, names)]
    if summary:
        lines += ["", "## The Monte Carlo study of the file", "",
                  "From `robustness_summary.csv` (percentiles over the samples with a value).",
                  "", "| controller | samples | failed | held | within bound | t_c p5 | t_c p50 | "
                  "t_c p95 | TV p50 |", "|---|---|---|---|---|---|---|---|---|"]
        for s in summary:
            lines.append(f"| {s['label']} | {s['samples']} | {s['failed']} | "
                         f"{_num(s['share_held'], digits=3)} | "
                         f"{_num(s['share_within_bound'], digits=3)} | "
                         f"{_num(s['convergence_time_p5'], ' s')} | "
                         f"{_num(s['convergence_time_p50'], ' s')} | "
                         f"{_num(s['convergence_time_p95'], ' s')} | {_num(s['tv_p50'])} |")
    return "\n".join(lines) + "\n"


def _survivors(claims, names) -> str:
    parts = []
    for cid in dict.fromkeys(c["claim"] for c in claims):
        held = [c["condition"] for c in claims if c["claim"] == cid and c["holds"]]
        parts.append(f"`{cid}`: {', '.join(held) if held else 'no condition'}")
    return "; ".join(parts) + "."
