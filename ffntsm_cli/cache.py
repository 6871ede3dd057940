"""The on-disk cache of generated kernels and printed expressions, and its pruning.

Generated kernel modules (:mod:`ffntsm_cli.kernels`), numba's machine code next to them
(``__pycache__``) and printed expression texts (:mod:`ffntsm_cli.signals`) live in one
directory, :func:`cache_dir`. Their names carry hashes of the sources they come from, so an
upgrade or an edited plugin writes new files instead of reusing stale ones; the old ones are
pruned by :func:`prune` once they have not been used for :data:`MAX_AGE_DAYS` days. A run
marks what it uses (:func:`touch`); pruning runs only when a new kernel is written, so warm
runs never scan the directory.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

#: Environment variable naming the cache directory.
CACHE_ENV = "FFNTSM_KERNEL_CACHE"
#: Entries unused for this many days are removed by :func:`prune`.
MAX_AGE_DAYS = 30.0
#: Prefix of the generated kernel modules.
KERNEL_PREFIX = "ffntsm_kernel_"


def cache_dir() -> Path:
    """Where generated kernel modules and numba's cache live (created when missing).

    ``$FFNTSM_KERNEL_CACHE``, else ``$XDG_CACHE_HOME/ffntsm/kernels`` (default
    ``~/.cache/ffntsm/kernels``); a per-user directory under the system's temporary directory
    when that is not writable.
    """
    env = os.environ.get(CACHE_ENV)
    if env:
        base = Path(env)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "ffntsm" / "kernels"
    try:
        base.mkdir(parents=True, exist_ok=True)
        if os.access(base, os.W_OK):
            return base
    except OSError:
        pass
    base = Path(tempfile.gettempdir()) / f"ffntsm-kernels-{os.getuid()}"
    base.mkdir(parents=True, exist_ok=True)
    return base


def touch(path: Path) -> None:
    """Mark a cache entry as used now (a read-only cache is left as it is)."""
    try:
        os.utime(path)
    except OSError:
        pass


def prune(base: Path | None = None, *, max_age_days: float = MAX_AGE_DAYS,
          now: float | None = None) -> list[Path]:
    """Remove the cache entries not used for ``max_age_days`` days.

    A kernel module goes together with numba's files for it (``__pycache__/<name>.*``).

    Parameters
    ----------
    base : Path, optional
        The cache directory (default :func:`cache_dir`).
    max_age_days : float
        Age, by modification time (:func:`touch` on use), beyond which an entry goes.
    now : float, optional
        The current time (seconds since the epoch; for tests).

    Returns
    -------
    list of Path
        The files removed.
    """
    base = cache_dir() if base is None else Path(base)
    limit = (time.time() if now is None else now) - max_age_days * 86400.0
    removed = []
    stale = [p for p in base.glob(f"{KERNEL_PREFIX}*.py") if _mtime(p) < limit]
    stale += [p for p in (base / "expressions").glob("*.json") if _mtime(p) < limit]
    for path in stale:
        numba_files = (list((base / "__pycache__").glob(f"{path.stem}.*"))
                       if path.suffix == ".py" else [])
        for f in [path, *numba_files]:
            try:
                f.unlink()
                removed.append(f)
            except OSError:
                pass
    return removed


def _mtime(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except OSError:
        return float("inf")  # gone already, or unreadable: not ours to remove
