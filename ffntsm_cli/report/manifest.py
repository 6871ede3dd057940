"""The run manifest: what ran, with which software, how long; written last."""

from __future__ import annotations

import json
import platform
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

PACKAGES = ("ffntsm_cli", "numpy", "scipy", "sympy", "pydantic", "typer", "matplotlib",
            "pyyaml", "rich")


def package_versions() -> dict[str, str]:
    """Installed versions of ffntsm and its dependencies."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def git_sha(where: Path) -> str | None:
    """The git commit of the working tree at ``where``, if it is a git checkout."""
    try:
        res = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True,
                             text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() or None if res.returncode == 0 else None


def write_manifest(path: Path, *, config: str, overrides: list[str], timings: dict,
                   status: dict, extra: dict | None = None) -> None:
    """Write ``manifest.json``; ``success`` is the last key, and the file is written last."""
    data = {
        "config": config,
        "overrides": list(overrides),
        "command": sys.argv,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "packages": package_versions(),
        "git_sha": git_sha(Path(config).resolve().parent),
        "wall_time_s": timings,
        "controllers": status,
        **(extra or {}),
        "success": all(v == "ok" for v in status.values()),
    }
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
