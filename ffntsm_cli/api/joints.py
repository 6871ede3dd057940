"""The Python API's view of a plant of n > 1 joints (issue 13; docs/api.md, "Plants of n
joints"): what :class:`~ffntsm_cli.api.result.Result` and
:class:`~ffntsm_cli.api.result.Response` use when the experiment's plant has several joints.

The signals are the columns of the run's ``timeseries/<label>.csv`` and the tables the rows
of its ``table2.csv`` and ``table3.csv``, from the same functions
(:mod:`ffntsm_cli.report.joint_report`), so that the API and the files agree.
"""

from __future__ import annotations

#: The index of each n-joint table: a row per controller and joint (``table2``) or input
#: (``table3``).
TABLE_INDEX = {"table2": ["label", "joint"], "table3": ["label", "input"]}


def joint_signals(trajectory) -> dict:
    """Name -> 1-D array of trajectory 0 of a :class:`~ffntsm_cli.engine.multi_joint.
    JointTrajectory`: ``t``, per joint ``<j>, d<j>, <j>_d, e1_<j>, e2_<j>, s_<j>``, the inputs
    ``u1 .. un``, then the controller's states per joint (``v_<j>``)."""
    from ffntsm_cli.report.joint_report import timeseries_columns

    return dict(timeseries_columns(trajectory))


def joint_table(experiment, rows, what: str) -> tuple[list[dict], list[str]]:
    """The rows and columns of an n-joint run's ``table2.csv`` or ``table3.csv``."""
    from ffntsm_cli.app.joint_runner import assumption
    from ffntsm_cli.report.joint_report import TABLE2, TABLE3, table_rows

    t2, t3 = table_rows(experiment, tuple(experiment.joints), rows, assumption(experiment))
    return (t2, TABLE2) if what == "table2" else (t3, TABLE3)


def joint_plot(kind: str, trajectories, plant, norm: str, ax=None, joint=None):
    """The report's figure ``kind`` of the n-joint ``trajectories`` (``ax`` None), or joint
    ``joint``'s curves (a name or an index) drawn on ``ax`` with the one-joint plot functions;
    the Figure or ``ax``.

    Raises
    ------
    ValueError
        ``ax`` without ``joint``, or an unknown joint.
    """
    from ffntsm_cli.report import plots
    from ffntsm_cli.report.figures import DPI
    from ffntsm_cli.report.joint_report import JointView, joint_figure

    joints = tuple(plant.joints)
    if ax is None:
        return joint_figure(kind, trajectories, plant, norm, DPI)
    if joint is None:
        raise ValueError(f"this plant has {len(joints)} joints ({', '.join(joints)}): give "
                         "joint= (a name or an index) to draw on one axes, or no ax for the "
                         "report's figure")
    if isinstance(joint, int) and not isinstance(joint, bool) and 0 <= joint < len(joints):
        j = joint
    elif joint in joints:
        j = joints.index(joint)
    else:
        raise ValueError(f"unknown joint {joint!r} (joints: {', '.join(joints)}, or an index "
                         f"from 0 to {len(joints) - 1})")
    units = tuple(plant.units)
    inputs = getattr(plant, "input_units", None) or (units[2] if len(units) > 2 else "",) * len(
        joints)
    for i, tr in enumerate(trajectories):
        view = JointView(tr, j)
        if kind == "tracking_error":  # one line style per controller, as in the report
            plots.plot_tracking_error(ax, view, unit=units[0], style=i)
        elif kind == "states":
            plots.plot_states(ax, view, names=tuple(plant.state_names), units=units[:2])
        elif kind == "phase":
            plots.plot_phase(ax, view, units=units[:2])
        else:
            plots.plot_control(ax, view, unit=inputs[j])
    return ax
