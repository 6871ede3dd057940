"""Helpers of a kernel's name (:mod:`ffntsm_cli.engine.kernels`): the qualified name of a
plugin function, the modules it calls into, and the hash of a set of source modules."""

from __future__ import annotations

import functools
import hashlib
import os
import sys
import types
from pathlib import Path


def qualified(fn) -> tuple[str, str] | None:
    """``(module, name)`` by which ``fn`` can be imported, or None (a lambda, a local
    function)."""
    mod, name = getattr(fn, "__module__", None), getattr(fn, "__qualname__", "")
    if not mod or not name.isidentifier() or getattr(sys.modules.get(mod), name, None) is not fn:
        return None
    return mod, name


@functools.cache
def source_hash(modules: tuple[str, ...]) -> str:
    """sha256 of numba's and Python's versions and the files of the ``modules``."""
    h = hashlib.sha256()
    import numba

    h.update(f"numba {numba.__version__} python {sys.version}".encode())
    for name in sorted(set(modules)):
        path = getattr(sys.modules.get(name), "__file__", None)
        h.update(name.encode())
        if path and os.path.exists(path):
            h.update(Path(path).read_bytes())
    return h.hexdigest()


def called_modules(functions) -> set[str]:
    """The modules of ``functions`` and of every Python function they call (or name) through
    their globals, transitively: a law whose helper lives in another module (a discrete law
    built on a continuous one, say) has that module hashed too, so a change there makes a new
    kernel. Compiled dispatchers, ufuncs and modules are not followed (numpy's ``np.sign`` is
    not a plugin's code)."""
    out, seen, todo = set(), set(), list(functions)
    while todo:
        fn = todo.pop()
        if not isinstance(fn, types.FunctionType) or id(fn) in seen:
            continue
        seen.add(id(fn))
        out.add(fn.__module__ or "")
        codes = [fn.__code__]
        while codes:
            code = codes.pop()
            codes.extend(c for c in code.co_consts if isinstance(c, types.CodeType))
            todo.extend(fn.__globals__.get(name) for name in code.co_names)
    return out - {""}
