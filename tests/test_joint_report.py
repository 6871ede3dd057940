"""The n-joint report (``ffntsm_cli/report/joint_report.py``): what its figures draw.

Truth used: an actuator's limit bounds the input the plant receives, so the control figure,
which shows that input, never draws beyond it while the controller's command does.
"""

from __future__ import annotations

import copy

import numpy as np

from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.report.joint_report import joint_figure
from tests.test_joint_study import ARM


def test_the_control_figure_shows_the_input_each_joint_received():
    doc = copy.deepcopy(ARM)
    del doc["uncertainty"]
    doc["actuator"] = {"limit": [8.0, 3.0]}
    result = run_experiment(doc, write=False)
    tr = result.trajectories["proposed"]
    assert np.max(np.abs(tr.u[:, 0, 0])) > 8.0 >= np.max(np.abs(tr.u_applied[:, 0, 0]))
    assert np.max(np.abs(tr.u[:, 0, 1])) > 3.0 >= np.max(np.abs(tr.u_applied[:, 0, 1]))
    fig = joint_figure("control", [tr], result.built.plant, "euclidean", 100)
    for ax, limit in zip(fig.axes, (8.0, 3.0), strict=True):
        y = np.concatenate([line.get_ydata() for line in ax.get_lines()])
        assert np.max(np.abs(y)) <= limit and ax.get_ylabel().startswith("applied")
