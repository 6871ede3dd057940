"""The files of an n-joint run (issue 13): time series, Table 2/3-style tables, figures.

* ``timeseries/<label>.csv``: ``t``, then per joint ``<j>, d<j>, <j>_d, e1_<j>, e2_<j>,
  s_<j>``, then the inputs ``u1 .. un``, then a stateful controller's states per joint
  (``v_<j>`` for super-twisting's ``v``, ``JointTrajectory.state``), and from the realistic
  loop the applied inputs ``u1_applied .. un_applied`` and with a sensor the measured state
  ``<j>_measured`` then ``d<j>_measured``;
* ``table2.csv``: the convergence times (Table 2's columns) of every controller per joint and
  for the whole plant (``joint: all``, the norm ``|e|`` of ``metrics.norm``), with each
  joint's bound and the overall one (the largest) and the assumption they rest on;
* ``table3.csv``: TV (41) and effort (Table 3's columns) per input and summed (``input: sum``);
* ``tables.md``: both as Markdown;
* ``figures/``: one panel per joint in each of ``output.figures`` (tracking error, with one
  more panel for ``|e|``; states, phase portraits and inputs: a row per joint, a column per
  controller), drawn with the one-joint plotting functions (:mod:`ffntsm_cli.report.plots`)
  on a per-joint view of the record (:class:`JointView`).
"""

from __future__ import annotations

import math

import numpy as np

from ffntsm_cli.model.joint_metrics import error_norm, input_names
from ffntsm_cli.report import plots
from ffntsm_cli.report.figures import save_for
from ffntsm_cli.report.style import MARGINS, figure_style, fixed_margins, legend_above, new_figure
from ffntsm_cli.report.tables import fmt, md_table, write_csv


class JointView:
    """Joint ``j`` of trajectory 0 of a JointTrajectory, as the one-joint plotting functions
    read a Trajectory (``t``, ``label``, ``x1d``, :meth:`column`)."""

    def __init__(self, traj, j: int):
        self.t, self.label, self.x1d = traj.t, traj.label, traj.qd[:, j]
        self._cols = {"x1": traj.q, "x2": traj.dq, "e1": traj.e1, "e2": traj.e2, "s": traj.s,
                      "u": traj.u}
        #: The input the plant received, when the run recorded one (a control period, a
        #: delay or an actuator): what the control figure shows (plots.control_signal).
        self.u_applied = getattr(traj, "u_applied", None)
        if self.u_applied is not None:
            self._cols["u_applied"] = self.u_applied
        self._j = j

    def column(self, name: str, i: int = 0):
        """The record of ``name`` (``x1, x2, e1, e2, s, u``, ``u_applied``) of this joint."""
        return self._cols[name][:, i, self._j]


def timeseries_columns(traj, i: int = 0) -> dict[str, np.ndarray]:
    """The record of trajectory ``i`` by the time series' column names (module docstring):
    ``t``, then per joint ``<j>, d<j>, <j>_d, e1_<j>, e2_<j>, s_<j>``, the inputs, the
    controller's states per joint; each an array of shape ``(K,)``."""
    cols = {"t": traj.t}
    for j, name in enumerate(traj.joints):
        cols.update({name: traj.q[:, i, j], f"d{name}": traj.dq[:, i, j],
                     f"{name}_d": traj.qd[:, j], f"e1_{name}": traj.e1[:, i, j],
                     f"e2_{name}": traj.e2[:, i, j], f"s_{name}": traj.s[:, i, j]})
    for j, name in enumerate(input_names(len(traj.joints))):
        cols[name] = traj.u[:, i, j]
    for state, values in getattr(traj, "state", {}).items():
        cols.update({f"{state}_{name}": values[:, i, j] for j, name in enumerate(traj.joints)})
    applied = getattr(traj, "u_applied", None)
    if applied is not None:  # the realistic loop: the applied inputs, then what was measured
        cols.update({f"{u}_applied": applied[:, i, j]
                     for j, u in enumerate(input_names(len(traj.joints)))})
    for key, values in getattr(traj, "measured", {}).items():
        cols.update({f"{'d' if key == 'dq' else ''}{name}_measured": values[:, i, j]
                     for j, name in enumerate(traj.joints)})
    return cols


def write_joint_timeseries(path, traj) -> None:
    """The record of trajectory 0, one column per joint and quantity (module docstring)."""
    cols = timeseries_columns(traj)
    rows = np.column_stack(list(cols.values())).tolist()
    lines = [",".join(cols)] + [",".join(map(repr, r)) for r in rows]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")


TABLE2 = ["label", "controller", "source", "joint", "convergence_time", "first_entry_time",
          "last_exit_time", "t_max", "threshold", "mode", "norm", "bound_formula", "assumption"]
TABLE3 = ["label", "controller", "source", "input", "tv", "effort", "effort_definition",
          "effort_l2_samples", "effort_l2_integral", "max_abs_u", "sample_step", "window_start",
          "window_end"]


#: The ``assumption`` of a controller without a bound (super-twisting), as for one joint.
NO_BOUND = "no settling-time bound: finite-time, not fixed-time (t_max nan)"


def table_rows(experiment, joints, rows, assumption: str):
    """The rows of ``table2.csv`` and ``table3.csv`` (module docstring)."""
    m, n = experiment.metrics, len(joints)
    bands = m.thresholds(n)
    t2, t3 = [], []
    for row in rows:
        head = {k: row.get(k) for k in ("label", "controller", "source")}
        why = assumption if row.get("bound_formula") else NO_BOUND
        for j, joint in enumerate(joints):
            t2.append({**head, "joint": joint, **{k: row.get(f"{k}_{joint}") for k in (
                "convergence_time", "first_entry_time", "last_exit_time", "t_max")},
                "threshold": bands[j], "mode": m.mode, "norm": "",
                "bound_formula": row.get("bound_formula"), "assumption": why})
        t2.append({**head, "joint": "all", **{k: row.get(k) for k in (
            "convergence_time", "first_entry_time", "last_exit_time", "t_max")},
            "threshold": m.threshold if not isinstance(m.threshold, list) else "per joint",
            "mode": m.mode, "norm": m.norm, "bound_formula": row.get("bound_formula"),
            "assumption": why})
        window = m.window or (0.0, experiment.simulation.t_final)
        sim = experiment.simulation
        common = {"effort_definition": m.effort, "sample_step": m.sample_step or
                  sim.dt * sim.record_every, "window_start": window[0],
                  "window_end": window[1]}
        for name in (*input_names(n), "sum"):
            sfx = "" if name == "sum" else f"_{name}"
            t3.append({**head, "input": name, "tv": row.get(f"tv{sfx}"),
                       "effort": row.get(f"effort_{m.effort}{sfx}"),
                       "effort_l2_samples": row.get(f"effort_l2_samples{sfx}"),
                       "effort_l2_integral": row.get(f"effort_l2_integral{sfx}"),
                       "max_abs_u": row.get(f"max_abs_u{sfx}"), **common})
    return t2, t3


def _cell(v) -> str:
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:.4g}"
    return fmt(v)


def tables_markdown(experiment, t2, t3, assumption: str) -> str:
    """``tables.md``: Table 2 (convergence per joint and overall) and Table 3 (TV and effort
    per input and summed)."""
    c2 = ["label", "joint", "convergence_time", "last_exit_time", "t_max", "threshold"]
    c3 = ["label", "input", "tv", "effort", "max_abs_u"]
    lines = [f"# {experiment.name}: Tables 2 and 3 per joint", "",
             f"Convergence: {experiment.metrics.mode} of |e1_i| <= threshold per joint; "
             f"`all`: of |e| ({experiment.metrics.norm} norm). Bounds: {assumption}.", ""]
    unbounded = list(dict.fromkeys(r["label"] for r in t2 if r.get("joint") == "all"
                                   and not r.get("bound_formula")))
    if unbounded:
        lines += [f"No bound (t_max nan) for {', '.join(unbounded)}: the theory gives none "
                  "independent of the initial state (super-twisting: finite-time, not "
                  "fixed-time), as for one joint.", ""]
    lines += ["## Table 2: convergence time (s) and bound", ""]
    lines += md_table(c2, [[_cell(r[c]) for c in c2] for r in t2])
    lines += ["", f"## Table 3: TV (41) and effort ({experiment.metrics.effort}), per input "
              "and summed", ""]
    lines += md_table(c3, [[_cell(r[c]) for c in c3] for r in t3])
    return "\n".join(lines) + "\n"


def _grid(rows, cols, size=(3.4, 2.3), dpi=200, legend=True):
    top = MARGINS["top"] + (0.0 if legend else -0.25)
    fig = new_figure((size[0] * cols + 0.4, size[1] * rows + top), dpi)
    axes = np.atleast_2d(fig.subplots(rows, cols, squeeze=False))
    fixed_margins(fig, rows, cols, {**MARGINS, "top": top})
    return fig, axes


def tracking_figure(trajs, joints, units, norm, dpi):
    """``e1`` of every joint (a panel each, every controller on it) and ``|e|`` (log)."""
    n = len(joints)
    rows = math.ceil((n + 1) / 2)
    fig, axes = _grid(rows, 2, size=(4.2, 2.6), dpi=dpi)
    flat = axes.ravel()
    handles = []
    for j, joint in enumerate(joints):
        for i, tr in enumerate(trajs):
            drawn = plots.plot_tracking_error(flat[j], JointView(tr, j), unit=units[0], style=i)
            handles += drawn if j == 0 else []
        flat[j].set_ylabel(f"$e_1$ of {joint} ({units[0]})")
        flat[j].set_title(f"({chr(97 + j)}) joint {joint}", y=1.0, pad=4.0)
    ax = flat[n]
    for i, tr in enumerate(trajs):
        e = error_norm(tr.e1[:, 0, :], norm)
        plots.plot_series(ax, tr.t, np.where(e > 0, e, np.nan), lw=1.2, **plots.line_style(i))
    ax.set_yscale("log")
    ax.set_xlabel(plots.TIME_LABEL)
    ax.set_ylabel(f"$|e|$ ({norm}, {units[0]})")
    ax.set_title(f"({chr(97 + n)}) whole plant", y=1.0, pad=4.0)
    for extra in flat[n + 1:]:
        extra.set_visible(False)
    legend_above(fig, handles)
    return fig


def panel_figure(kind, trajs, joints, units, dpi, names=("x1", "x2"), input_units=None):
    """States, phase portraits or inputs: a row per joint, a column per controller."""
    n, k = len(joints), len(trajs)
    input_units = input_units or (units[2] if len(units) > 2 else "",) * n
    fig, axes = _grid(n, k, dpi=dpi, legend=kind == "states")
    handles = []
    inputs = input_names(n)
    for j, joint in enumerate(joints):
        for c, tr in enumerate(trajs):
            ax, view = axes[j, c], JointView(tr, j)
            if kind == "states":
                drawn = plots.plot_states(ax, view, names=names, units=units[:2])
                handles = handles or drawn
                ax.set_ylabel(f"{joint}, d{joint}")
            elif kind == "phase":
                plots.plot_phase(ax, view, units=units[:2])
                ax.set_xlabel(f"$e_1$ of {joint} ({units[0]})")
                ax.set_ylabel(f"$e_2$ ({units[1]})")
            else:
                plots.plot_control(ax, view, unit=input_units[j])
                unit = f" ({input_units[j]})" if input_units[j] else ""
                applied = "applied " if view.u_applied is not None else ""
                ax.set_ylabel(f"{applied}${inputs[j][0]}_{inputs[j][1:]}${unit}")
            ax.set_title(f"{tr.label}: {joint if kind != 'control' else inputs[j]}",
                         y=1.0, pad=4.0)
    if handles:
        legend_above(fig, handles)
    return fig


def joint_figure(kind: str, trajs, plant, norm: str, dpi: float):
    """The figure ``kind`` (``tracking_error``, ``states``, ``phase``, ``control``) of the
    trajectories ``trajs`` of ``plant`` (module docstring), drawn in the report's style."""
    joints, units = tuple(plant.joints), tuple(plant.units)
    with figure_style():
        if kind == "tracking_error":
            return tracking_figure(trajs, joints, units, norm, dpi)
        return panel_figure(kind, trajs, joints, units, dpi, tuple(plant.state_names),
                            getattr(plant, "input_units", None))


def write_joint_figures(directory, output, trajs, plant, norm) -> None:
    """Every figure of ``output.figures`` (module docstring) into ``directory``."""
    with figure_style():
        for kind, fname in output.figures.items():
            save_for(joint_figure(kind, trajs, plant, norm, output.dpi), directory, fname,
                     output)


def write_joint_report(tmp, experiment, plant, trajs, rows, assumption: str) -> None:
    """Time series, tables and figures of an n-joint run into ``tmp``."""
    joints = tuple(plant.joints)
    ok = [trajs[r["label"]] for r in rows if r["label"] in trajs]
    if experiment.output.timeseries:
        (tmp / "timeseries").mkdir()
        for tr in ok:
            write_joint_timeseries(tmp / "timeseries" / f"{tr.label}.csv", tr)
    t2, t3 = table_rows(experiment, joints, rows, assumption)
    write_csv(tmp / "table2.csv", TABLE2, t2)
    write_csv(tmp / "table3.csv", TABLE3, t3)
    (tmp / "tables.md").write_text(tables_markdown(experiment, t2, t3, assumption),
                                   encoding="utf-8")
    if experiment.output.figures and ok:
        (tmp / "figures").mkdir()
        write_joint_figures(tmp / "figures", experiment.output, ok, plant, experiment.metrics.norm)
