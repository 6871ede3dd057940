"""The kernel and expression cache: where it is, and pruning what a month has not used."""

import os
import time

from ffntsm_cli import cache


def _file(path, age_days, now):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("x")
    t = now - age_days * 86400.0
    os.utime(path, (t, t))
    return path


def test_cache_dir_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "k"))
    assert cache.cache_dir() == tmp_path / "k" and (tmp_path / "k").is_dir()
    monkeypatch.delenv(cache.CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "ffntsm" / "kernels"


def test_prune_removes_old_kernels_with_their_numba_files_and_keeps_recent(tmp_path):
    now = time.time()
    old = _file(tmp_path / "ffntsm_kernel_law_terms_aaaa.py", 31, now)
    old_nb = [_file(tmp_path / "__pycache__" / f"ffntsm_kernel_law_terms_aaaa.{ext}", 31, now)
              for ext in ("drive-116.py311.nbi", "drive-116.py311.1.nbc")]
    new = _file(tmp_path / "ffntsm_kernel_law_terms_bbbb.py", 29, now)
    new_nb = _file(tmp_path / "__pycache__" / "ffntsm_kernel_law_terms_bbbb.drive.nbi", 40, now)
    old_expr = _file(tmp_path / "expressions" / "0123.json", 45, now)
    new_expr = _file(tmp_path / "expressions" / "4567.json", 1, now)
    foreign = _file(tmp_path / "notes.py", 400, now)  # not a kernel: never touched
    removed = cache.prune(tmp_path, now=now)
    assert sorted(removed) == sorted([old, *old_nb, old_expr])
    assert all(p.exists() for p in (new, new_nb, new_expr, foreign))
    assert not any(p.exists() for p in (old, *old_nb, old_expr))


def test_touch_keeps_an_entry_alive(tmp_path):
    now = time.time()
    k = _file(tmp_path / "ffntsm_kernel_x_y_cccc.py", 60, now)
    cache.touch(k)
    assert cache.prune(tmp_path, now=now) == [] and k.exists()
    assert cache.prune(tmp_path, now=now + 31 * 86400.0) == [k]


def test_prune_of_an_empty_or_missing_cache_is_a_no_op(tmp_path):
    assert cache.prune(tmp_path / "nothing-here") == []
    cache.touch(tmp_path / "missing.py")  # no error
