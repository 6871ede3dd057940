"""Where a run came from: the software, the machine, the repositories and the seeds.

:func:`provenance` gathers what ``manifest.json`` records beside the run's own facts, so that
a run can be traced to the code that made it and re-checked (``ffntsm verify``). Every field
has a value: a config outside a git repository says so in words, never ``null``.
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from ffntsm_cli.model.registry import installed_entry_points

#: What a SHA field says when the file is in no git checkout (or git is not installed).
NOT_IN_GIT = "not in a git repository"
#: The libraries a run uses (numba and llvmlite compile the kernels).
LIBRARIES = ("numpy", "scipy", "numba", "llvmlite", "sympy", "pydantic", "typer", "matplotlib",
             "pyyaml", "rich")
#: The plugin groups whose distributions are recorded.
PLUGIN_GROUPS = ("ffntsm.plants", "ffntsm.controllers", "ffntsm.reports", "ffntsm.estimators")


def git_state(where: Path) -> dict:
    """The commit of the git checkout holding ``where``, and whether it had local changes.

    Parameters
    ----------
    where : Path
        A directory (or a file, whose directory is used).

    Returns
    -------
    dict
        ``{"sha": ..., "dirty": bool}``; outside a checkout ``{"sha": NOT_IN_GIT}``.
    """
    where = Path(where)
    cwd = where if where.is_dir() else where.parent
    sha = _git(cwd, "rev-parse", "HEAD")
    if sha is None:
        return {"sha": NOT_IN_GIT}
    changes = _git(cwd, "status", "--porcelain", "--untracked-files=no")
    return {"sha": sha, "dirty": bool(changes)}


def _git(cwd: Path, *args: str) -> str | None:
    try:
        res = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True,
                             timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() if res.returncode == 0 else None


def plugin_distributions() -> dict[str, dict[str, dict[str, str]]]:
    """Every installed plugin's distribution and version, by entry-point group and name: those
    of the registry's one scan of the installed distributions
    (:func:`ffntsm_cli.model.registry.installed_entry_points`, made once per process), which
    are the plugins a run can load; read once per process (a new dict each call).

    Returns
    -------
    dict
        ``{group: {name: {"distribution": ..., "version": ..., "object": "module:Class"}}}``.
    """
    return {group: {name: dict(entry) for name, entry in found}
            for group, found in _plugin_distributions()}


@functools.cache
def _plugin_distributions() -> tuple:
    out, names = [], {}
    installed = installed_entry_points()
    for group in PLUGIN_GROUPS:
        found = {}
        for ep in installed.select(group=group):
            dist = ep.dist
            if dist is None:
                name = ("unknown", "unknown")
            else:  # each distribution's METADATA parsed once (it was 0.1 s a manifest)
                if id(dist) not in names:
                    meta = dist.metadata
                    names[id(dist)] = (dist, (meta["Name"], meta["Version"]))
                name = names[id(dist)][1]
            found[ep.name] = (("distribution", name[0]), ("version", name[1]),
                              ("object", ep.value))
        out.append((group, tuple(sorted(found.items()))))
    return tuple(out)


@functools.cache
def _library_versions() -> tuple[tuple[str, str], ...]:
    return tuple(_library_version(name) for name in LIBRARIES)


def _library_version(name: str) -> tuple[str, str]:
    try:
        return name, version(name)
    except PackageNotFoundError:
        return name, "not installed"


def library_versions() -> dict[str, str]:
    """Installed versions of the numerical libraries (``"not installed"`` when absent); read
    once per process (a new dict each call)."""
    return dict(_library_versions())


def cpu() -> dict:
    """The processor (see :func:`_cpu`); read once per process (a new dict each call)."""
    return dict(_cpu())


@functools.cache
def _cpu() -> dict:
    """The processor: its model name, architecture, LLVM's name for it and the core count.

    LLVM's host CPU name is what numba compiles the kernels for, so two machines with the
    same name run the same machine code.

    Returns
    -------
    dict
        ``model``, ``machine``, ``llvm_host_cpu`` and ``cores``.
    """
    model = platform.processor() or ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            model = next((line.split(":", 1)[1].strip() for line in fh
                          if line.startswith("model name")), model)
    except OSError:
        pass
    try:
        import llvmlite.binding as llvm

        host = llvm.get_host_cpu_name()
    except Exception:  # llvmlite missing or broken: the rest of the record still stands
        host = "unknown"
    return {"model": model or "unknown", "machine": platform.machine(),
            "llvm_host_cpu": host, "cores": os.cpu_count()}


def seeds(experiment) -> dict[str, int]:
    """Every random seed of an experiment, by its field path (empty when nothing is random).

    Parameters
    ----------
    experiment : Experiment or None
        The validated config as run (for a sweep, with the seed actually drawn).

    Returns
    -------
    dict
        ``{"evidence.seed": 0}``, ``{"sweep.seed": 11}``, or empty.
    """
    if experiment is None:
        return {}
    out = {}
    for section in ("evidence", "sweep"):
        part = getattr(experiment, section, None)
        seed = getattr(part, "seed", None)
        if seed is not None:
            out[f"{section}.seed"] = int(seed)
    return out


def provenance(config: str | Path, experiment=None) -> dict:
    """What ``manifest.json`` records about the software, the machine and the randomness.

    Parameters
    ----------
    config : str or Path
        The experiment file that was run.
    experiment : Experiment, optional
        The validated config, for its seeds.

    Returns
    -------
    dict
        ``ffntsm`` (version, the git SHA of the installed package's checkout), ``config_git``
        (the config file's checkout), ``python``, ``libraries``, ``plugins``, ``cpu`` and
        ``seeds``.
    """
    import ffntsm_cli

    package = Path(ffntsm_cli.__file__).resolve().parent
    return {
        "ffntsm": {"version": ffntsm_cli.__version__, "git": git_state(package)},
        "config_git": ("not a file: the experiment was given as a mapping" if config == "<dict>"
                       else git_state(Path(config).resolve().parent)),
        "python": platform.python_version(),
        "libraries": library_versions(),
        "plugins": plugin_distributions(),
        "cpu": cpu(),
        "seeds": seeds(experiment),
    }
