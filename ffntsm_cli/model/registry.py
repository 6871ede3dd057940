"""Discovery of plant, controller, report and estimator plugins through ``importlib.metadata``
entry points.

The built-in plugins are declared in ``pyproject.toml`` exactly as a third-party package would
declare its own::

    [project.entry-points."ffntsm.controllers"]
    proposed = "ffntsm_cli.model.controllers.proposed:Proposed"

The entry point's name is the ``type`` of a config entry. A plugin that fails to import is an
error naming the entry point, never silently skipped.
"""

from __future__ import annotations

import difflib
from functools import cache
from importlib.metadata import entry_points
from typing import Literal

from pydantic import create_model

from ffntsm_cli.model.errors import FfntsmError

PLANTS = "ffntsm.plants"
CONTROLLERS = "ffntsm.controllers"
REPORTS = "ffntsm.reports"
ESTIMATORS = "ffntsm.estimators"


@cache
def _installed():
    """The entry points of every installed distribution: one scan of ``site-packages`` for
    the groups (each scan reads every distribution's ``entry_points.txt``)."""
    return entry_points()


#: The entry points of the installed distributions, scanned once per process: what
#: :func:`plugins` loads from (the run's manifest records the same, ffntsm_cli.report.provenance).
installed_entry_points = _installed


@cache
def plugins(group: str) -> dict[str, type]:
    """All plugins of an entry-point group, by name, sorted.

    Parameters
    ----------
    group : str
        ``"ffntsm.plants"``, ``"ffntsm.controllers"``, ``"ffntsm.reports"`` or
        ``"ffntsm.estimators"``.

    Returns
    -------
    dict of str to class

    Raises
    ------
    FfntsmError
        When an entry point cannot be loaded, or none is installed (a broken install).
    """
    found = {}
    for ep in _installed().select(group=group):
        try:
            found[ep.name] = ep.load()
        except Exception as exc:  # a broken plugin must be reported, not skipped
            raise FfntsmError(
                f"plugin {ep.name!r} of group {group} ({ep.value}) failed to load: {exc}"
            ) from exc
    if not found:
        raise FfntsmError(
            f"no plugins registered in group {group}: is ffntsm_cli installed "
            "(pip install -e .)?")
    return dict(sorted(found.items()))


def suggestion(name: str, group: str) -> str:
    """``did you mean 'x'?`` text for an unknown plugin name (empty when nothing is close)."""
    close = difflib.get_close_matches(str(name), list(plugins(group)), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


@cache
def config_model(group: str, name: str):
    """The plugin's parameter model with ``type: Literal[name]`` added (the union member)."""
    cls = plugins(group)[name]
    return create_model(
        f"{cls.__name__}Config", __base__=cls.Params, type=(Literal[name], ...),  # type: ignore
    )


def create(group: str, config):
    """Instantiate the plugin named by ``config.type`` with the validated ``config``."""
    return plugins(group)[config.type](config)
