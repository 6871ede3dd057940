"""Run directories: checked before a run, staged beside it, moved into place atomically.

``ffntsm run`` and ``ffntsm sweep`` both write their files into ``.tmp-<name>-<pid>/`` next to
the run directory (:func:`staged_dir`) and rename it into place only when every file is
written, so a failed, interrupted or terminated run leaves nothing half-written. The
guarantees, one implementation for both commands:

- Without ``force`` an existing run directory is never replaced, not even one that another
  process finished while this one ran: the final step is a plain ``rename`` onto the missing
  name, which the OS refuses when a (non-empty) directory has appeared there; the loser's files
  are removed and it reports "already exists".
- With ``force`` only an empty directory or a previous run (its ``manifest.json`` is an ffntsm
  manifest, :func:`ffntsm_cli.report.manifest.is_run_manifest`) is replaced, and the old run is
  moved aside (``.old-<name>-<pid>``) until the new one is in place, then removed. A symlink is
  replaced by the new directory; what it pointed to is left alone.
- What a killed process (SIGKILL, a power cut) left beside the run directory is swept up by
  the next run of the same target once its pid is dead: a ``.tmp-*`` is removed; an ``.old-*``
  is put back when the run directory is missing (the old run was moved aside and the new one
  never arrived), and removed otherwise. A pid on another host of a shared filesystem cannot be
  checked, so the sweep trusts only the pid's absence on this host.
- OS errors while writing (no space, file too large, a name too long) and text that cannot be
  encoded become one :class:`~ffntsm_cli.model.errors.FfntsmError` naming the file.
"""

from __future__ import annotations

import errno
import os
import shutil
from contextlib import contextmanager
from pathlib import Path

from ffntsm_cli.app.interrupts import raise_if_stopped
from ffntsm_cli.model.errors import FfntsmError
from ffntsm_cli.report.manifest import is_run_manifest

#: Longest file name (bytes) assumed where the filesystem does not say (POSIX NAME_MAX).
NAME_MAX = 255
#: The prefixes of the staged and the moved-aside directories (``<prefix><name>-<pid>``).
TMP, OLD = ".tmp-", ".old-"
#: Widest pid the length check allows for (Linux's pid_max is at most 2**22).
PID_WIDTH = len(str(2**22))


def _name_max(parent: Path) -> int:
    try:
        return os.pathconf(parent, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        return NAME_MAX


def _parent(run_dir: Path) -> Path:
    """The nearest existing parent of ``run_dir``."""
    parent = run_dir.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    return parent


def os_error(exc: OSError, run_dir: Path, tmp: Path | None = None) -> FfntsmError:
    """One line for an OS error: the file (as it would be named in the run directory, not the
    staged one) and the OS's reason."""
    where = exc.filename if exc.filename is not None else run_dir
    if tmp is not None:
        try:
            where = run_dir / Path(where).relative_to(tmp)
        except ValueError:
            pass
    reason = exc.strerror or str(exc)
    if exc.errno == errno.ENOSPC:
        reason += " (free some space or choose another --out)"
    elif exc.errno == errno.EFBIG:
        reason += " (a file size limit: see `ulimit -f`)"
    return FfntsmError(f"{_by(exc)}{where}: cannot write the run ({reason}); nothing was "
                       "written")


def encode_error(exc: UnicodeEncodeError, run_dir: Path) -> FfntsmError:
    """One line for text that cannot be written (a lone surrogate in a note, say)."""
    text = exc.object[max(0, exc.start - 20):exc.end + 20]
    return FfntsmError(f"{_by(exc)}{run_dir}: cannot write {text!r} as {exc.encoding} "
                       f"({exc.reason}); a text field of the config (a note, a label) holds a "
                       "character that is not valid Unicode; nothing was written")


def _by(exc: BaseException) -> str:
    """``report plugin 'x': `` when the error came from a report plugin (its note)."""
    notes = getattr(exc, "__notes__", [])
    return "".join(f"{n}: " for n in notes if n.startswith("report plugin "))


def check_run_dir(run_dir: Path, force: bool) -> None:
    """Refuse a run directory that cannot be written or must not be replaced.

    Called before anything runs, so that a bad ``--out`` is reported at once, not after the
    simulations.

    Parameters
    ----------
    run_dir : Path
        The run directory that :func:`staged_dir` will create.
    force : bool
        Whether an existing run may be replaced.

    Raises
    ------
    FfntsmError
        When ``run_dir`` exists and ``force`` is False; when it is a file, or a non-empty
        directory whose ``manifest.json`` is not an ffntsm manifest (not a run: ``--force``
        does not replace it); when its name is too long for the filesystem; or when its nearest
        existing parent is not a writable directory.
    """
    run_dir = Path(run_dir)
    try:
        parent = _parent(run_dir)
        limit = _name_max(parent if parent.is_dir() else Path("."))
        size, allowed = len(os.fsencode(run_dir.name)), limit - len(TMP) - 1 - PID_WIDTH
        if size > allowed:
            raise FfntsmError(
                f"{run_dir.parent}: the run directory's name {run_dir.name[:40]!r}... is too long "
                f"({size} bytes; at "
                f"most {allowed} here, which leaves room for the staging prefix {TMP!r} and a "
                "pid); choose a shorter --out or name")
        if run_dir.exists() or run_dir.is_symlink():
            _check_replaceable(run_dir, force)
        if not parent.is_dir():
            raise FfntsmError(f"{run_dir}: {parent} is a file, not a directory; choose another "
                              "--out")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise FfntsmError(f"{run_dir}: cannot write in {parent} (permission denied)")
    except OSError as exc:
        raise FfntsmError(f"{run_dir}: cannot use this --out ({exc.strerror or exc})") from None


def _check_replaceable(run_dir: Path, force: bool) -> None:
    """Raise unless the existing ``run_dir`` may be replaced (``force`` and a run, or empty)."""
    if not run_dir.is_dir():
        raise FfntsmError(f"{run_dir} is a file, not a run directory; choose another --out")
    if not force:
        raise FfntsmError(f"{run_dir} already exists; use --force to replace it")
    if any(run_dir.iterdir()) and not is_run_manifest(run_dir / "manifest.json"):
        what = ("its manifest.json is not an ffntsm manifest"
                if (run_dir / "manifest.json").exists() else "no manifest.json")
        raise FfntsmError(f"{run_dir} is not an ffntsm run directory ({what}); --force "
                          "replaces only a previous run: choose another --out")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # someone else's process, or unknown: leave its files alone
    return True


def _leftovers(run_dir: Path):
    """``(kind, path)`` of the staged (``TMP``) and moved-aside (``OLD``) directories of
    ``run_dir`` whose process is dead."""
    parent = run_dir.parent
    if not parent.is_dir():
        return
    for p in parent.iterdir():
        for kind in (TMP, OLD):
            head = f"{kind}{run_dir.name}-"
            pid = p.name[len(head):]
            if p.name.startswith(head) and pid.isdigit() and int(pid) != os.getpid() \
                    and not _pid_alive(int(pid)):
                yield kind, p


def _remove(path: Path) -> None:
    """Remove a directory tree, or only the link when ``path`` is a symlink."""
    if path.is_symlink() or not path.is_dir():
        path.unlink(missing_ok=True)
    else:
        shutil.rmtree(path, ignore_errors=True)


def sweep_leftovers(run_dir: Path) -> None:
    """Clean up after a killed run of ``run_dir`` (see the module's docstring)."""
    try:
        for kind, p in list(_leftovers(run_dir)):
            if kind == OLD and not (run_dir.exists() or run_dir.is_symlink()):
                p.rename(run_dir)  # the old run, moved aside, whose replacement never came
            else:
                _remove(p)
    except OSError:
        pass  # best effort: a leftover we cannot touch does not stop this run


@contextmanager
def staged_dir(run_dir: Path, force: bool = False):
    """A temporary directory next to ``run_dir``, renamed into place when the block succeeds.

    The block writes its files into the yielded directory. On success it becomes
    ``run_dir`` (:func:`publish`); on any exception, including KeyboardInterrupt (and so the
    SIGTERM/SIGHUP of :func:`ffntsm_cli.app.interrupts.signals_interrupt`), the temporary
    directory is removed, and so are the parent directories that this call created, and
    ``run_dir`` is left as it was.

    Parameters
    ----------
    run_dir : Path
        The final directory.
    force : bool
        Whether an existing run may be replaced.

    Yields
    ------
    Path
        The temporary directory.

    Raises
    ------
    FfntsmError
        When the directory cannot be created, written (an OSError or text that cannot be
        encoded, inside the block) or moved into place; or when ``run_dir`` appeared (another
        run) and ``force`` is False.
    """
    run_dir = Path(run_dir)
    created = [p for p in reversed(run_dir.absolute().parents) if not p.exists()]
    tmp = run_dir.parent / f"{TMP}{run_dir.name}-{os.getpid()}"
    try:
        try:
            run_dir.parent.mkdir(parents=True, exist_ok=True)
            sweep_leftovers(run_dir)
            if tmp.exists():
                shutil.rmtree(tmp)
            tmp.mkdir()
        except OSError as exc:
            raise FfntsmError(f"{run_dir}: cannot create the run directory "
                              f"({exc.strerror or exc})") from None
        try:
            try:
                yield tmp
            except OSError as exc:
                raise os_error(exc, run_dir, tmp) from None
            except UnicodeEncodeError as exc:
                raise encode_error(exc, run_dir) from None
            raise_if_stopped()  # a stop signal whose exception was swallowed: not published
            publish(tmp, run_dir, force)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    except BaseException:
        for p in reversed(created):  # the parents this call made, deepest first
            try:
                p.rmdir()
            except OSError:
                break
        raise


def publish(tmp: Path, run_dir: Path, force: bool) -> None:
    """Move the complete run ``tmp`` to ``run_dir``.

    Without ``force`` this is one ``rename`` onto a missing name: if another process created
    ``run_dir`` meanwhile, the OS refuses (a non-empty directory is never the target of a
    rename; nor is a file or a symlink that of a directory) and so does this function. With
    ``force`` the existing run (checked again: it may have changed while this one ran) is moved
    aside, ``tmp`` takes its name, and the old run is removed; if that rename fails the old
    run is put back.

    Raises
    ------
    FfntsmError
        ``run_dir`` exists and may not be replaced, or the OS refused the rename.
    """
    if not force:
        try:
            tmp.rename(run_dir)
        except OSError as exc:
            if run_dir.exists() or run_dir.is_symlink():
                raise FfntsmError(
                    f"{run_dir} already exists (another run wrote it while this one ran); "
                    "this run's files were removed; use --force to replace it") from None
            raise FfntsmError(f"{run_dir}: cannot move the run into place "
                              f"({exc.strerror or exc})") from None
        return
    if run_dir.exists() or run_dir.is_symlink():
        _check_replaceable(run_dir, force=True)
        old = run_dir.parent / f"{OLD}{run_dir.name}-{os.getpid()}"
        try:
            run_dir.rename(old)
        except OSError as exc:
            raise FfntsmError(f"{run_dir}: cannot move the old run aside "
                              f"({exc.strerror or exc})") from None
        try:
            tmp.rename(run_dir)
        except OSError as exc:
            try:
                old.rename(run_dir)
            except OSError:  # another --force run took the name meanwhile: it won
                _remove(old)
                raise FfntsmError(f"{run_dir} was replaced by another run while this one "
                                  "ran; this run's files were removed") from None
            raise FfntsmError(f"{run_dir}: cannot move the run into place "
                              f"({exc.strerror or exc}); the old run is kept") from None
        _remove(old)
        return
    publish(tmp, run_dir, force=False)
