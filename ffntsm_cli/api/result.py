"""What the Python API returns: a run's metrics and its trajectories as named 1-D arrays.

In the spirit of python-control's ``TimeResponseData``: :class:`Response` holds one
controller's recorded signals (``t``, ``x1``, ``x2``, ``x1d``, ``e1``, ``e2``, ``s``, ``u``) as
1-D arrays; :class:`Result` holds a run's metrics rows (those of ``metrics.csv``) and a
:class:`Response` per controller that ran to the end. Both convert to pandas (an optional
extra) and :meth:`Result.plot` draws with the report's plot functions
(:mod:`ffntsm_cli.report.plots`, :mod:`ffntsm_cli.report.figures`).
"""

from __future__ import annotations

import dataclasses
import importlib
from pathlib import Path

import numpy as np

from ffntsm_cli.api.joints import TABLE_INDEX, joint_plot, joint_signals, joint_table

#: The signals first in a :class:`Response` (then any other the record holds).
SIGNALS = ("t", "x1", "x2", "x1d", "e1", "e2", "s", "u")
#: The figure kinds of :meth:`Result.plot` (those of ``output.figures``).
PLOT_KINDS = ("tracking_error", "states", "phase", "control")


def optional_import(module: str, extra: str, needed_by: str):
    """Import an optional dependency, or say which extra installs it.

    Parameters
    ----------
    module : str
        The module to import (``"pandas"``).
    extra : str
        The ffntsm extra that installs it (``"pandas"`` for ``pip install 'ffntsm_cli[pandas]'``).
    needed_by : str
        What needs it, for the message (``"Result.to_pandas()"``).

    Returns
    -------
    module

    Raises
    ------
    ModuleNotFoundError
        When the module is not installed, naming the command that installs it.
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ModuleNotFoundError(
            f"{needed_by} needs {module}, which is not installed: "
            f"pip install 'ffntsm_cli[{extra}]' (or pip install {module})", name=module) from None


class Response:
    """One controller's recorded response, every signal a named 1-D array.

    Parameters
    ----------
    trajectory : Trajectory
        The engine's record (:class:`ffntsm_cli.engine.simulate.Trajectory`) of one trajectory.

    Attributes
    ----------
    label : str
        The controller's label.
    signals : tuple of str
        The names of the recorded signals: :data:`SIGNALS` (``t, x1, x2, x1d, e1, e2, s, u``),
        then whatever else the record holds (``u_applied``, the input the actuator applied,
        when ``control:`` or ``actuator:`` is set), then the controller's states by name
        (super-twisting's ``v``; ``state_<name>`` where the name is a signal's). For a plant
        of n > 1 joints, the columns of ``timeseries/<label>.csv``: ``t``, per joint ``<j>,
        d<j>, <j>_d, e1_<j>, e2_<j>, s_<j>``, the inputs ``u1 .. un``, the controller's states
        per joint (``v_<j>``).
    joints : tuple of str or None
        The plant's joints (None for a plant of one joint).
    dt : float
        Spacing of the recorded samples, s.
    info : dict
        Which engine ran it (``engine``) and why (``engine_note``).
    trajectory : Trajectory
        The record itself (what the report's plot functions take).

    Notes
    -----
    ``u[k]`` is the input applied from ``t[k]`` on. Each signal is also an attribute
    (``response.e1``) and an item (``response["e1"]``).
    """

    def __init__(self, trajectory):
        self.trajectory = trajectory
        self.label = trajectory.label
        joints = getattr(trajectory, "joints", None)
        self.joints = None if joints is None else tuple(joints)
        if self.joints is not None:  # n joints: the time series' columns (api/joints.py)
            self._arrays = joint_signals(trajectory)
            t = self._arrays["t"]
            self.dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
            self.info = dict(getattr(trajectory, "info", None) or {})
            self.signals = tuple(self._arrays)
            return
        self.dt = trajectory.dt
        self.info = dict(trajectory.info)
        names = [f.name for f in dataclasses.fields(trajectory)
                 if isinstance(getattr(trajectory, f.name), np.ndarray)]
        names.sort(key=lambda n: SIGNALS.index(n) if n in SIGNALS else len(SIGNALS))
        self._arrays = {n: trajectory.column(n) for n in names}
        # a stateful controller's states (super-twisting's v), after the signals; a name that
        # is a signal's already is given as state_<name>
        for name, values in trajectory.state.items():
            key = name if name not in self._arrays else f"state_{name}"
            self._arrays[key] = np.asarray(values)[:, 0] if np.ndim(values) == 2 else values
        self.signals = tuple(self._arrays)

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("_arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(f"{type(self).__name__} has no signal {name!r} "
                             f"(signals: {', '.join(arrays)})")

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._arrays:
            raise KeyError(f"no signal {name!r} (signals: {', '.join(self.signals)})")
        return self._arrays[name]

    def __repr__(self) -> str:
        t = self._arrays["t"]
        return (f"Response({self.label!r}, {len(t)} samples, t = {t[0]:g} .. {t[-1]:g} s, "
                f"signals: {', '.join(self.signals)})")

    def to_pandas(self):
        """The signals as a DataFrame, one column per signal, indexed by ``t``.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ModuleNotFoundError
            Without pandas (``pip install 'ffntsm_cli[pandas]'``).
        """
        pd = optional_import("pandas", "pandas", "Response.to_pandas()")
        frame = pd.DataFrame({k: v for k, v in self._arrays.items() if k != "t"},
                             index=pd.Index(self._arrays["t"], name="t"))
        return frame


class Result:
    """A run's metrics and trajectories (what :func:`ffntsm_cli.run` returns).

    Parameters
    ----------
    run : RunResult
        What :func:`ffntsm_cli.app.runner.run_experiment` returned.

    Attributes
    ----------
    experiment : Experiment
        The validated config.
    metrics : list of dict
        One row per controller in config order, the columns of ``metrics.csv``
        (:data:`ffntsm_cli.model.metrics.METRIC_COLUMNS`, and the chattering columns with
        ``metrics.chattering``, every one present: ``error`` is None for a run that ran to the
        end); a failed run has status ``failed``, NaN metrics and its error. For a plant of
        n > 1 joints, the n-joint ``metrics.csv``'s columns (the whole plant's, then per joint
        and per input: ``convergence_time_q1``, ``tv_u2``).
    joints : tuple of str or None
        The plant's joints (None for a plant of one joint).
    trajectories : dict of str to Response
        Label -> response of every controller that ran to the end.
    failures : dict of str to SimulationError
        Label -> why that controller's run stopped.
    run_dir : Path or None
        The run directory, when the run wrote one.
    robustness, robustness_summary : list of dict or None
        With an ``uncertainty:`` section, the rows of ``robustness.csv`` (one per sample and
        controller: the drawn values, the metrics, status and error) and of
        ``robustness_summary.csv`` (one per controller); None without one.
    robustness_envelope : list of dict or None
        The rows of ``robustness_envelope.csv`` (per controller and grid time, the
        percentiles of ``e1`` over the samples) when the study computed the envelope
        (``uncertainty.figures`` has ``envelope``); else None.
    """

    def __init__(self, run):
        from ffntsm_cli.app.joint_runner import joint_columns
        from ffntsm_cli.app.metric_rows import metric_columns

        self.experiment = run.experiment
        joints = getattr(run.experiment, "joints", None)
        self.joints = None if joints is None else tuple(joints)
        columns = (metric_columns(run.experiment.metrics) if self.joints is None
                   else joint_columns(self.joints))
        self._columns = columns
        self.metrics = [{**{c: row.get(c) for c in columns}, **row} for row in run.rows]
        self.trajectories = {label: Response(tr) for label, tr in run.trajectories.items()}
        self.failures = dict(run.failures)
        self.run_dir = Path(run.run_dir) if run.run_dir is not None else None
        self._built = run.built
        study, self._study_columns = run.robustness, {}
        self.robustness = self.robustness_summary = self.robustness_envelope = None
        if study is not None:  # every column of the files in every row, in their order
            from ffntsm_cli.app.robustness_summary import summary_columns

            self._study_columns = {"robustness": study.columns,
                                   "robustness_summary": summary_columns(study.effort)}
            self.robustness, self.robustness_summary = (
                [{c: row.get(c) for c in self._study_columns[name]} for row in rows]
                for name, rows in (("robustness", study.rows),
                                   ("robustness_summary", study.summary)))
        if study is not None and study.envelope is not None:
            from ffntsm_cli.app.robustness_envelope import COLUMNS, envelope_rows

            self._study_columns["robustness_envelope"] = list(COLUMNS)
            self.robustness_envelope = envelope_rows(study.grid, study.envelope)

    @property
    def ok(self) -> bool:
        """True when every controller ran to the end."""
        return not self.failures

    @property
    def labels(self) -> list[str]:
        """The controllers' labels, in config order."""
        return [row["label"] for row in self.metrics]

    def __repr__(self) -> str:
        where = f", run_dir={str(self.run_dir)!r}" if self.run_dir is not None else ""
        return (f"Result({self.experiment.name!r}, controllers: {', '.join(self.labels)}, "
                f"ok={self.ok}{where})")

    def to_pandas(self, what: str = "metrics"):
        """The metrics, the paper's tables, or every trajectory, as a DataFrame.

        Parameters
        ----------
        what : {"metrics", "table2", "table3", "trajectories", "robustness", \
                "robustness_summary", "robustness_envelope"}
            ``metrics``: one row per controller indexed by ``label`` (``metrics.csv``).
            ``table2``, ``table3``: the paper's Table 2 (convergence time and bound) or
            Table 3 (TV (41) and control effort), ours beside the paper's, indexed by
            ``label``: the rows and columns of ``table2.csv`` / ``table3.csv``, for an
            experiment with ``paper: simulation2``; for a plant of n > 1 joints, that run's
            ``table2.csv`` (indexed by ``label`` and ``joint``, ``all`` the whole plant) and
            ``table3.csv`` (by ``label`` and ``input``, ``sum`` the inputs summed).
            ``trajectories``: the responses stacked, a ``label`` column then ``t`` and the
            signals (long format: one row per controller and sample).
            ``robustness``, ``robustness_summary``: the Monte Carlo study's rows (an
            experiment with ``uncertainty:``), as in ``robustness.csv`` and
            ``robustness_summary.csv``; ``robustness_envelope``: the envelope of ``e1``, as
            in ``robustness_envelope.csv``.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ValueError
            For another ``what``, a paper table of an experiment without
            ``paper: simulation2``, or a study's table of one without ``uncertainty:`` (or
            the envelope of a study that did not compute it).
        ModuleNotFoundError
            Without pandas, as :meth:`Response.to_pandas`.
        """
        pd = optional_import("pandas", "pandas", "Result.to_pandas()")
        if what == "metrics":
            return pd.DataFrame(self.metrics, columns=self._columns).set_index("label")
        if what in ("table2", "table3"):
            rows, columns = self._paper_table(what)
            index = TABLE_INDEX[what] if self.joints is not None else "label"
            return pd.DataFrame(rows, columns=columns).set_index(index)
        if what == "trajectories":
            frames = [r.to_pandas().reset_index().assign(label=label)
                      for label, r in self.trajectories.items()]
            if not frames:
                return pd.DataFrame(columns=["label", "t"])
            frame = pd.concat(frames, ignore_index=True)
            return frame[["label", *[c for c in frame.columns if c != "label"]]]
        if what in ("robustness", "robustness_summary", "robustness_envelope"):
            rows = getattr(self, what)
            if rows is None:
                why = ("this study did not compute the envelope (uncertainty.figures has no "
                       "envelope, or the integrator is adaptive)" if self.robustness is not None
                       else "this experiment has no uncertainty: section")
                raise ValueError(f"{what} is the Monte Carlo study's table; {why}")
            return pd.DataFrame(rows, columns=self._study_columns[what])
        raise ValueError(f"unknown table {what!r}; use 'metrics', 'table2', 'table3', "
                         "'trajectories', 'robustness', 'robustness_summary' or "
                         "'robustness_envelope'")

    def _paper_table(self, what: str) -> tuple[list[dict], list[str]]:
        """The rows and columns of ``table2.csv`` or ``table3.csv`` (the same calls)."""
        from ffntsm_cli.app.paper_tables import table_rows
        from ffntsm_cli.report.simulation2 import TABLE2_COLUMNS, TABLE3_COLUMNS

        if self.joints is not None:  # the n-joint run's table2.csv / table3.csv
            return joint_table(self.experiment, self.metrics, what)
        if self.experiment.paper != "simulation2":
            raise ValueError(f"{what} is a table of the paper's Simulation 2; it needs "
                             f"paper: simulation2 (this experiment has paper: "
                             f"{self.experiment.paper or 'null'})")
        t2, t3 = table_rows(self.experiment, self.metrics)
        return (t2, TABLE2_COLUMNS) if what == "table2" else (t3, TABLE3_COLUMNS)

    def plot(self, kind: str = "tracking_error", ax=None, *, labels=None, joint=None):
        """Draw one of the report's figures, or its curves on your own axes.

        Parameters
        ----------
        kind : {"tracking_error", "states", "phase", "control"}
            The figure (Figures 3-6 of the paper for ``paper: simulation2``).
        ax : matplotlib.axes.Axes, optional
            Draw the curves of the selected controllers on this axes with the report's plot
            function of ``kind`` and return it. Without it, return a new Figure laid out as
            the run directory's figure (one panel per controller except ``tracking_error``).
        labels : sequence of str, optional
            The controllers to draw (default: every one that ran to the end).
        joint : str or int, optional
            For a plant of n > 1 joints with ``ax``: the joint whose curves are drawn (its
            name or index). Without ``ax`` the figure is the run directory's: a panel per
            joint (and ``|e|`` for ``tracking_error``), or a row per joint and a column per
            controller.

        Returns
        -------
        matplotlib.axes.Axes or matplotlib.figure.Figure

        Raises
        ------
        ValueError
            For an unknown kind, or a label that has no trajectory (with the reason when its
            run failed).
        """
        from ffntsm_cli.report import figures, plots

        if kind not in PLOT_KINDS:
            raise ValueError(f"unknown plot kind {kind!r}; use one of {', '.join(PLOT_KINDS)}")
        trajs = [self._trajectory(label).trajectory
                 for label in (labels if labels is not None else self.trajectories)]
        plant = self._built.plant
        if self.joints is not None:
            return joint_plot(kind, trajs, plant, self.experiment.metrics.norm, ax, joint)
        if ax is None:
            return figures.build(kind, trajs, plant, {tr.label: tr.label for tr in trajs})
        for i, tr in enumerate(trajs):
            if kind == "tracking_error":  # one line style per controller, as in the report
                plots.plot_tracking_error(ax, tr, unit=plant.units[0], style=i)
            elif kind == "states":
                plots.plot_states(ax, tr, names=plant.state_names, units=plant.units[:2])
            elif kind == "phase":
                plots.plot_phase(ax, tr, units=plant.units[:2])
            else:
                plots.plot_control(ax, tr, unit=plant.units[2])
        return ax

    def _trajectory(self, label: str) -> Response:
        if label in self.trajectories:
            return self.trajectories[label]
        if label in self.failures:
            raise ValueError(f"{label!r} has no trajectory: its run failed "
                             f"({self.failures[label]})")
        raise ValueError(f"no controller labelled {label!r} (labels: {', '.join(self.labels)})")
