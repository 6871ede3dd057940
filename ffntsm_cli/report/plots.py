"""Plotting functions: each takes an ``ax``, draws one thing and returns the ``ax``.

None of them creates figures or calls ``plt.show()``; :mod:`ffntsm_cli.report.figures`
composes them into the saved PNG files, and a notebook user can compose them too.
"""

from __future__ import annotations


def _unit(u: str) -> str:
    return f" ({u})" if u else ""


def plot_tracking_error(ax, traj, *, label=None, unit: str = ""):
    """``e1(t)`` of one trajectory."""
    ax.plot(traj.t, traj.column("e1"), label=label or traj.label, lw=1.2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"tracking error e1{_unit(unit)}")
    ax.grid(True, alpha=0.3)
    return ax


def plot_states(ax, traj, *, names=("x1", "x2"), units=("", "")):
    """``x1(t)``, ``x2(t)`` against the reference ``x1d(t)``."""
    ax.plot(traj.t, traj.x1d, "k--", lw=1.0, label=f"reference {names[0]} x1d")
    ax.plot(traj.t, traj.column("x1"), lw=1.2, label=f"{names[0]} x1{_unit(units[0])}")
    ax.plot(traj.t, traj.column("x2"), lw=1.0, label=f"{names[1]} x2{_unit(units[1])}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("states")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    return ax


def plot_phase(ax, traj, *, units=("", "")):
    """Phase portrait ``e2`` against ``e1``, with the start marked."""
    e1, e2 = traj.column("e1"), traj.column("e2")
    ax.plot(e1, e2, lw=1.0, label="trajectory")
    ax.plot(e1[:1], e2[:1], "o", ms=4, label="start")
    ax.set_xlabel(f"e1{_unit(units[0])}")
    ax.set_ylabel(f"e2{_unit(units[1])}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return ax


def plot_control(ax, traj, *, unit: str = ""):
    """Control input ``u(t)``."""
    ax.plot(traj.t, traj.column("u"), lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"control input u{_unit(unit)}")
    ax.grid(True, alpha=0.3)
    return ax
