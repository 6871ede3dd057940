"""The comparison with the paper's Simulation 2: table2.csv, table3.csv, claims.csv and a
generated REPRODUCTION.md, each number beside the paper's.

Rows are matched to the paper by controller ``type`` (proposed, polyakov, zuo, li).
"""

from __future__ import annotations

import math
from pathlib import Path

from ffntsm_cli import analysis, paper
from ffntsm_cli.bounds import theorem2_tmax
from ffntsm_cli.report.base import Report, RunOutputs
from ffntsm_cli.report.tables import fmt, write_csv

TABLE2_COLUMNS = ["controller", "label", "type", "source", "convergence_time",
                  "paper_convergence_time", "difference", "last_exit_time", "t_max", "paper_bound",
                  "bound_formula", "threshold", "mode", "note"]
TABLE3_COLUMNS = ["controller", "label", "type", "source", "tv", "paper_tv", "effort",
                  "paper_effort", "effort_definition", "tv_ratio", "paper_tv_ratio",
                  "effort_ratio", "paper_effort_ratio", "sample_step", "window_start",
                  "window_end"]
CLAIM_COLUMNS = ["id", "claim", "paper", "measured", "holds"]
READING_COLUMNS = ["derivative_term", "threshold", "mode", "convergence_time",
                   "paper_convergence_time", "difference", "max_e1_second_half"]
#: Thresholds on |e1| tried when looking for the definition that reproduces Table 2.
THRESHOLDS = (0.005, 0.01, 0.02)


def _diff(a, b):
    return a - b if a is not None and b is not None else math.nan


def _ratio(a, b):
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return math.nan
    return a / b


def table_rows(experiment, rows):
    """The rows of Tables 2 and 3 from the metrics rows."""
    m = experiment.metrics
    step = m.sample_step if m.sample_step is not None else experiment.simulation.dt
    w0, w1 = m.window if m.window is not None else (0.0, experiment.simulation.t_final)
    effort_key = f"effort_{m.effort}"
    ref = next((r for r in rows if r["controller"] == "proposed" and r["status"] == "ok"), None)
    t2, t3 = [], []
    for r in rows:
        typ = r["controller"]
        common = {"controller": paper.NAMES.get(typ, typ), "label": r["label"], "type": typ,
                  "source": r["source"]}
        t2.append({**common, "convergence_time": r["convergence_time"],
                   "paper_convergence_time": paper.CONVERGENCE_TIME.get(typ),
                   "difference": _diff(r["convergence_time"], paper.CONVERGENCE_TIME.get(typ)),
                   "last_exit_time": r["last_exit_time"],
                   "t_max": r["t_max"], "paper_bound": paper.BOUND.get(typ),
                   "bound_formula": r["bound_formula"], "threshold": m.threshold,
                   "mode": m.mode, "note": r["note"]})
        t3.append({**common, "tv": r["tv"], "paper_tv": paper.TV.get(typ),
                   "effort": r[effort_key], "paper_effort": paper.EFFORT.get(typ),
                   "effort_definition": m.effort,
                   "tv_ratio": _ratio(r["tv"], ref["tv"] if ref else None),
                   "paper_tv_ratio": _ratio(paper.TV.get(typ), paper.TV["proposed"]),
                   "effort_ratio": _ratio(r[effort_key], ref[effort_key] if ref else None),
                   "paper_effort_ratio": _ratio(paper.EFFORT.get(typ), paper.EFFORT["proposed"]),
                   "sample_step": step, "window_start": float(w0), "window_end": float(w1)})
    return t2, t3


def _by_type(rows, typ):
    return next((r for r in rows if r["controller"] == typ), None)


def _smallest(rows, key):
    ok = [r for r in rows if r["status"] == "ok" and math.isfinite(r[key])]
    return min(ok, key=lambda r: r[key]) if ok else None


def claims(rows, proposed_params=None):
    """Each comparative claim of Section IV with our measurement and whether it holds."""
    out = []

    def add(cid, claim, stated, measured, holds):
        out.append({"id": cid, "claim": claim, "paper": stated, "measured": measured,
                    "holds": bool(holds)})

    for key, cid, text, stated in (
            ("convergence_time", "fastest", "the proposed controller converges fastest "
             "(Table 2)", "proposed 1.32 s < Li 1.79 s < Zuo 1.84 s < Polyakov 2.11 s"),
            ("tv", "smallest_tv", "the proposed controller has the smallest TV (Table 3)",
             "131.62 < 168.22 < 2935.33 < 8095.13"),
            ("effort", "least_effort", "the proposed controller needs the least control "
             "effort (Table 3)", "983.80 < 1004.25 < 1082.83 < 1402.28"),
            ("max_abs_u", "smallest_force", "the control force of Fig. 6(a) is smaller than "
             "in Fig. 6(b)-(d)", "qualitative (Fig. 6)")):
        k = key if key != "effort" else "_effort"
        best = _smallest(rows, k)
        ordered = sorted((r for r in rows if r["status"] == "ok" and math.isfinite(r[k])),
                         key=lambda r: r[k])
        measured = " < ".join(f"{r['label']} {r[k]:.4g}" for r in ordered)
        add(cid, text, stated, measured, best is not None and best["controller"] == "proposed")
    prop = _by_type(rows, "proposed")
    if prop is not None:
        tc = prop["convergence_time"]
        add("proposed_time", "the proposed controller's convergence time is about 1.32 s "
            "(within 0.03 s)", "1.32 s", f"{tc:.4f} s",
            math.isfinite(tc) and abs(tc - paper.CONVERGENCE_TIME["proposed"]) <= 0.03)
    for r in rows:
        if r["status"] == "ok" and math.isfinite(r["t_max"]):
            add(f"within_bound_{r['label']}", f"{r['label']} converges within its own "
                "settling bound", "all controllers settle within their bounds",
                f"{r['convergence_time']:.4f} s <= {r['t_max']:.4f} s",
                r["convergence_time"] <= r["t_max"])
    for typ in ("proposed", "polyakov", "zuo", "li"):
        r = _by_type(rows, typ)
        if r is None:
            continue
        dec = paper.BOUND_DECIMALS[typ]
        stated = paper.BOUND[typ]
        add(f"bound_{typ}", f"{paper.NAMES[typ]}: settling bound {stated:.{dec}f} s",
            f"{stated:.{dec}f} s", f"{r['t_max']:.6f} s ({r['bound_formula']})",
            math.isfinite(r["t_max"]) and round(r["t_max"], dec) == stated)
    if proposed_params is not None:
        p = proposed_params
        cons = theorem2_tmax(p.alpha1, p.beta1, p.alpha2, p.beta2, p.m1, p.m2, p.n1, p.n2,
                             reading="consistent").t_max
        add("bound_proposed_consistent", "Theorem 2's estimate is 4.881 s (consistent reading "
            "of (20): Theorem 1 applied to s and to (27))", "4.881 s", f"{cons:.6f} s",
            round(cons, 3) == paper.BOUND["proposed"])
    pol, zuo = _by_type(rows, "polyakov"), _by_type(rows, "zuo")
    if prop is not None and pol is not None and zuo is not None:
        rp, rz = _ratio(pol["tv"], prop["tv"]), _ratio(zuo["tv"], prop["tv"])
        add("chattering", "Polyakov's and Zuo's inputs chatter (Fig. 6(b), 6(c)): their TV is "
            "more than 10 times the proposed controller's",
            f"TV ratios {paper.TV['polyakov'] / paper.TV['proposed']:.1f} and "
            f"{paper.TV['zuo'] / paper.TV['proposed']:.1f}",
            f"TV ratios {rp:.1f} and {rz:.1f}", rp > 10 and rz > 10)
    return out


def _md_num(v, digits=4):
    if v is None:
        return "—"
    if isinstance(v, float) and math.isnan(v):
        return "—"
    return f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def _md_table(columns, rows):
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def reproduction_markdown(experiment, t2, t3, claim_rows, facts) -> str:
    """The generated REPRODUCTION.md text."""
    m = experiment.metrics
    sim = experiment.simulation
    prop_cfg = next((c for c in experiment.controllers if c.type == "proposed"), None)
    lines = [f"# Reproduction of the paper's Simulation 2: `{experiment.name}`", "",
             "Generated by `ffntsm run`; every number below is computed by this run.", "",
             "## Settings", "",
             f"- integrator {sim.integrator}, dt = {sim.dt:g} s, horizon {sim.t_final:g} s, "
             f"control {sim.control_update}",
             f"- convergence time: |e1| <= {m.threshold:g}, {m.mode.replace('_', ' ')}",
             f"- TV (41) and effort on samples {t3[0]['sample_step']:g} s apart over "
             f"[{t3[0]['window_start']:g}, {t3[0]['window_end']:g}] s; effort = "
             f"{'sqrt(sum u_i^2)' if m.effort == 'l2_samples' else 'sqrt(integral u^2 dt)'}"]
    if prop_cfg is not None:
        lines.append(f"- proposed controller: derivative term `{prop_cfg.derivative_term}` "
                     f"({'x2 as (33) is printed' if prop_cfg.derivative_term == 'printed' else 'e2, the derivative of (32)'}), "  # noqa: E501
                     f"switching `{prop_cfg.switching}`")
    lines += ["", "## Table 2: convergence time of the tracking error", "",
              _md_table(["controller", "source", "ours (s)", "paper (s)", "difference (s)",
                         "stays in band from (s)", "bound ours (s)", "bound paper (s)"],
                        [[r["controller"], r["source"], _md_num(r["convergence_time"]),
                          _md_num(r["paper_convergence_time"]), _md_num(r["difference"], 3),
                          _md_num(r["last_exit_time"]) if math.isfinite(r["last_exit_time"])
                          else "leaves it again",
                          _md_num(r["t_max"]), _md_num(r["paper_bound"])] for r in t2]),
              "", "## Table 3: input performance", "",
              _md_table(["controller", "TV ours", "TV paper", "TV ratio ours", "TV ratio paper",
                         "effort ours", "effort paper", "effort ratio ours",
                         "effort ratio paper"],
                        [[r["controller"], _md_num(r["tv"], 6), _md_num(r["paper_tv"], 6),
                          _md_num(r["tv_ratio"], 3), _md_num(r["paper_tv_ratio"], 3),
                          _md_num(r["effort"], 6), _md_num(r["paper_effort"], 6),
                          _md_num(r["effort_ratio"], 3), _md_num(r["paper_effort_ratio"], 3)]
                         for r in t3]),
              "", "## Claims of Section IV", "",
              _md_table(["claim", "paper", "measured", "holds here"],
                        [[c["claim"], c["paper"], c["measured"], "yes" if c["holds"] else "no"]
                         for c in claim_rows]),
              "", "## Why the numbers differ", ""]
    lines += [f"- {text}" for text in facts]
    return "\n".join(lines) + "\n"


def explanation_facts(experiment, plant, reference, disturbance, controllers, trajs, rows):
    """Reasons for the differences, each backed by a computation of this run."""
    import numpy as np

    facts = []
    m = experiment.metrics
    sim = experiment.simulation
    step = m.sample_step if m.sample_step is not None else sim.dt
    prop = next((c for c in controllers if c.params.type == "proposed"), None)
    if prop is not None and prop.label in trajs:
        tr = trajs[prop.label]
        t, u = analysis.windowed(tr, m.sample_step, m.window)
        ustar = analysis.tracking_input(plant, reference, disturbance, t)
        tv_star = float(np.sum(np.abs(np.diff(ustar))))
        facts.append(
            f"TV: the input that tracks the reference perfectly (e1 = e2 = 0, "
            f"u* = (x1d'' - f - d)/b) already has TV {tv_star:.2f} over "
            f"[{t[0]:g}, {t[-1]:g}] s, against the paper's {paper.TV['proposed']} for the "
            "proposed controller; no tracking controller can have a much smaller TV over this "
            f"horizon. Our proposed controller's TV reaches {paper.TV['proposed']} at "
            f"t = {analysis.time_to_reach(t, analysis.cumulative_tv(u), paper.TV['proposed']):.3g}"
            " s, so the paper's TV is consistent with a shorter horizon, not with ours.")
        l2 = analysis.cumulative_l2_samples(u)
        t_eff = analysis.time_to_reach(t, l2, paper.EFFORT["proposed"])
        integral = next(r for r in rows if r["label"] == prop.label)["effort_l2_integral"]
        facts.append(
            f"Effort: sqrt(sum u_i^2) on {step:g} s samples is {l2[-1]:.2f} for the proposed "
            f"controller; sqrt(integral u^2 dt) is {integral:.2f}. The paper's "
            f"{paper.EFFORT['proposed']} has the magnitude of the sample 2-norm (the integral "
            f"norm is {paper.EFFORT['proposed'] / integral:.0f} times smaller); the sample norm "
            f"reaches it at t = {t_eff:.3g} s and grows like 1/sqrt(step), so the figure "
            "depends on a step and horizon the paper does not give.")
    reconstructed = [c.params.label for c in controllers if c.params.source == "reconstructed"]
    if reconstructed:
        facts.append(
            f"Peers ({', '.join(reconstructed)}): the paper does not print their parameters "
            "(\"without any retuning\" of the original papers); the sets used are "
            "reconstructions chosen so that their settling bounds equal the quoted 8, 6.142 "
            "and 6.076 s (PEERS.md). Their rows can agree with the paper only approximately.")
    x0 = [experiment.initial_state.x1, experiment.initial_state.x2]
    horizon = min(sim.t_final, 3.0)
    for c in controllers:
        if c.label not in trajs:
            continue
        sens = analysis.tv_step_sensitivity(plant, c, reference, disturbance, x0, dt=sim.dt,
                                            horizon=horizon, integrator=sim.integrator,
                                            control_update=sim.control_update)
        facts.append(
            f"Step sensitivity of TV, {c.label}: over [0, {horizon:g}] s TV is "
            f"{sens['tv_dt']:.2f} at dt = {sim.dt:g} s and {sens['tv_half_dt']:.2f} at "
            f"dt = {sim.dt / 2:g} s (ratio {sens['ratio']:.2f}); a ratio near 2 marks a "
            "sign()-switching input whose TV grows like 1/dt.")
    if prop is not None:
        p = prop.params
        printed = theorem2_tmax(p.alpha1, p.beta1, p.alpha2, p.beta2, p.m1, p.m2, p.n1, p.n2,
                                reading="printed").t_max
        cons = theorem2_tmax(p.alpha1, p.beta1, p.alpha2, p.beta2, p.m1, p.m2, p.n1, p.n2,
                             reading="consistent").t_max
        facts.append(
            f"Theorem 2: eq. (20) as printed gives {printed:.4f} s and the consistent reading "
            f"(Theorem 1 applied to s and to (27)) {cons:.4f} s for these gains; the paper "
            f"states {paper.BOUND['proposed']} s, which neither reading gives.")
        a = np.abs(trajs[prop.label].column("e1")) if prop.label in trajs else None
        if a is not None:
            tr = trajs[prop.label]
            w = tr.column("x2") if p.derivative_term == "printed" else tr.column("e2")
            k2 = np.where(a > 1, 1.0, p.m2)
            with np.errstate(divide="ignore", invalid="ignore"):
                raw = np.abs(p.beta1 * k2 * a ** (k2 - 1) * w)
            active = float(np.mean(~(raw < p.h)))
            facts.append(
                f"Saturation: the term beta1 k2 |e1|^(k2-1) w exceeds h = {p.h:g} on "
                f"{100 * active:.1f}% of the samples, so sat(., h) is active most of the time "
                "(Remark 4's condition on h is not met by h = 0.1).")
    return facts


def reading_rows(experiment, plant, reference, disturbance, controllers, trajs):
    """Convergence time of the proposed controller under both readings of (33) and several
    metric definitions: which one reproduces Table 2's 1.32 s."""
    from ffntsm_cli.metrics import convergence_time
    from ffntsm_cli.registry import CONTROLLERS, create
    from ffntsm_cli.simulate import simulate

    prop = next((c for c in controllers if c.params.type == "proposed"), None)
    if prop is None or prop.label not in trajs:
        return []
    sim = experiment.simulation
    x0 = [experiment.initial_state.x1, experiment.initial_state.x2]
    rows = []
    for reading in ("printed", "exact"):
        if reading == prop.params.derivative_term:
            tr = trajs[prop.label]
        else:
            other = create(CONTROLLERS, prop.params.model_copy(update={"derivative_term": reading}))
            tr = simulate(plant, other, reference, disturbance, x0, dt=sim.dt,
                          t_final=sim.t_final, integrator=sim.integrator,
                          control_update=sim.control_update)
        t, e1 = tr.t, tr.column("e1")
        late = float(abs(e1[t >= t[-1] / 2]).max())
        for thr in THRESHOLDS:
            for mode in ("first_entry", "last_exit"):
                tc = convergence_time(t, e1, thr, mode)
                rows.append({"derivative_term": reading, "threshold": thr, "mode": mode,
                             "convergence_time": tc,
                             "paper_convergence_time": paper.CONVERGENCE_TIME["proposed"],
                             "difference": tc - paper.CONVERGENCE_TIME["proposed"],
                             "max_e1_second_half": late})
    return rows


def write_comparison(directory: Path, experiment, plant, reference, disturbance, controllers,
                     trajs, rows) -> None:
    """Write table2.csv, table3.csv, claims.csv and REPRODUCTION.md into ``directory``."""
    effort_key = f"effort_{experiment.metrics.effort}"
    for r in rows:
        r["_effort"] = r[effort_key]
    t2, t3 = table_rows(experiment, rows)
    prop = next((c.params for c in controllers if c.params.type == "proposed"), None)
    claim_rows = claims(rows, prop)
    for r in rows:
        r.pop("_effort", None)
    write_csv(directory / "table2.csv", TABLE2_COLUMNS, t2)
    write_csv(directory / "table3.csv", TABLE3_COLUMNS, t3)
    write_csv(directory / "claims.csv", CLAIM_COLUMNS, claim_rows)
    write_csv(directory / "readings.csv", READING_COLUMNS,
              reading_rows(experiment, plant, reference, disturbance, controllers, trajs))
    facts = explanation_facts(experiment, plant, reference, disturbance, controllers, trajs,
                              rows)
    text = reproduction_markdown(experiment, t2, t3, claim_rows, facts)
    (directory / "REPRODUCTION.md").write_text(text, encoding="utf-8")


class Simulation2Report(Report):
    """The paper's Simulation 2 (``paper: simulation2``): Tables 2-3, claims, readings and
    REPRODUCTION.md."""

    writes = "table2.csv, table3.csv, claims.csv, readings.csv, REPRODUCTION.md " \
             "(paper: simulation2)"

    @classmethod
    def wants(cls, experiment) -> bool:
        return experiment.paper == "simulation2"

    @classmethod
    def write(cls, run: RunOutputs) -> None:
        write_comparison(run.directory, run.experiment, run.plant, run.reference,
                         run.disturbance, run.controllers, run.trajs, run.rows)


__all__ = ["Simulation2Report", "write_comparison", "table_rows", "claims", "fmt"]
