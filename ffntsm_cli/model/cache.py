"""The on-disk cache of generated kernels and printed expressions, and its pruning.

Generated kernel modules (:mod:`ffntsm_cli.engine.kernels`), numba's machine code next to them
(``__pycache__``) and printed expression texts (:mod:`ffntsm_cli.model.expression_cache`) live
in one directory, :func:`cache_dir`. Their names carry hashes of the sources they come from, so an
upgrade or an edited plugin writes new files instead of reusing stale ones; the old ones are
pruned by :func:`prune` once they have not been used for :data:`MAX_AGE_DAYS` days. A run
marks what it uses (:func:`touch`); pruning runs only when a new kernel is written, so warm
runs never scan the directory.

The cache holds executable code: numba unpickles the index files it finds in ``__pycache__``
and runs the machine code next to them. So a cache directory is used only when it is safe
(:func:`checked`): ffntsm creates it with mode 0700, and on every use it (and its
``__pycache__`` and ``expressions``) must be a directory owned by the current user that
neither group nor others may write, and every entry read from it must be owned by the user.
Anything else is refused with a :class:`CacheError` (one line, exit 1): a cache that another
user could have written is never loaded, and ffntsm never quietly runs without it.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
import time
from pathlib import Path

from ffntsm_cli.model.errors import FfntsmError

#: Environment variable naming the cache directory.
CACHE_ENV = "FFNTSM_KERNEL_CACHE"
#: Entries unused for this many days are removed by :func:`prune`.
MAX_AGE_DAYS = 30.0
#: Prefix of the generated kernel modules.
KERNEL_PREFIX = "ffntsm_kernel_"
#: The subdirectories of the cache (numba's files, the printed expressions).
SUBDIRS = ("__pycache__", "expressions")
_HINT = f"set {CACHE_ENV} to a directory of yours"


class CacheError(FfntsmError):
    """The kernel cache directory is unsafe (another user could have written code into it) or
    unusable; the message is one line and says what to do."""


def cache_dir() -> Path:
    """Where generated kernel modules and numba's cache live, checked (see :func:`checked`).

    ``$FFNTSM_KERNEL_CACHE``, else ``$XDG_CACHE_HOME/ffntsm/kernels`` (default
    ``~/.cache/ffntsm/kernels``), else, when that one cannot be used, a per-user directory
    ``ffntsm-kernels-<uid>`` under the system's temporary directory.

    Raises
    ------
    CacheError
        When the directory chosen (``$FFNTSM_KERNEL_CACHE``, or both defaults) is refused.
    """
    env = os.environ.get(CACHE_ENV)
    if env:
        return checked(Path(env))
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = (Path(xdg) if xdg else Path.home() / ".cache") / "ffntsm" / "kernels"
    try:
        return checked(base)
    except CacheError as first:
        try:
            return checked(Path(tempfile.gettempdir()) / f"ffntsm-kernels-{_uid()}")
        except CacheError as second:
            raise CacheError(f"{_reason(first)}, and {_reason(second)}; {_HINT}") from None


def checked(base: Path) -> Path:
    """``base`` when it may hold ffntsm's executable cache (created with mode 0700 if missing).

    ``base`` and its :data:`SUBDIRS` must be directories owned by the current user, not
    writable by group or others, and ``base`` writable by the user.

    Raises
    ------
    CacheError
        Naming the directory and what is wrong with it.
    """
    base = Path(base)
    try:
        base.mkdir(mode=0o700, parents=True, exist_ok=True)
        _check_owned(base, directory=True)
        if not os.access(base, os.W_OK | os.X_OK):
            raise CacheError(f"kernel cache {base}: not writable by you; {_HINT}")
        for sub in SUBDIRS:
            (base / sub).mkdir(mode=0o700, exist_ok=True)
            _check_owned(base / sub, directory=True)
    except OSError as exc:
        raise CacheError(f"kernel cache {base}: cannot be used ({exc.strerror or exc}); "
                         f"{_HINT}") from None
    return base


def check_entry(path: Path) -> None:
    """Refuse a cache file that the current user does not own or others may write (a missing
    file is fine: it will be written).

    Raises
    ------
    CacheError
    """
    try:
        _check_owned(Path(path), directory=False)
    except FileNotFoundError:
        pass


def _check_owned(path: Path, *, directory: bool) -> None:
    st = os.stat(path)
    what = "kernel cache" if directory else "kernel cache entry"
    if directory and not stat.S_ISDIR(st.st_mode):
        raise CacheError(f"{what} {path}: not a directory; {_HINT}")
    uid = _uid()
    if uid is not None and st.st_uid != uid:
        raise CacheError(f"{what} {path}: owned by uid {st.st_uid}, not by you (uid {uid}); "
                         f"it holds code ffntsm would run, so it is refused; {_HINT}")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise CacheError(f"{what} {path}: writable by group or others (mode "
                         f"{stat.S_IMODE(st.st_mode):o}); it holds code ffntsm would run, so "
                         f"it is refused (chmod go-w it); {_HINT}")


def _uid() -> int | None:
    getuid = getattr(os, "getuid", None)
    return getuid() if getuid is not None else None  # pragma: no cover - not POSIX


def _reason(exc: CacheError) -> str:
    """The message of a :class:`CacheError` without its hint (to join two of them)."""
    return str(exc).removesuffix(f"; {_HINT}")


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


@contextlib.contextmanager
def building(base: Path, name: str):
    """Hold an exclusive lock on the kernel ``name`` of the cache ``base`` while it is compiled
    or loaded, so that processes that need the same kernel at the same time (the workers of a
    sweep, two runs started together) compile it once: the others wait here, then load what
    the first wrote.

    The lock is ``flock`` on ``__pycache__/<name>.lock`` (mode 0600; pruned with the kernel's
    other files). Without ``fcntl`` (Windows), or when the lock file cannot be created (a full
    disk, a read-only cache), nothing is locked: the kernel is then built as before, at worst
    twice.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    path = Path(base) / "__pycache__" / f"{name}.lock"
    try:
        check_entry(path)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    except OSError:
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock
