"""Compiled kernels of the closed loop (numba), one per (controller law, plant, disturbance).

A kernel runs :func:`ffntsm_cli.engine.drive.drive`: for each trajectory of its share of the
batch, the fixed-step loop :func:`ffntsm_cli.engine.loop.run` on floats (the one the numpy
engine runs on arrays), writing either the full record or a running summary
(:func:`ffntsm_cli.engine.steps.summary_update`), so that a batch in summary mode needs memory
for neither ``N x steps`` samples nor Python objects. Faults do not raise: each trajectory
stops at its own fault and reports the code, time and state
(:func:`ffntsm_cli.engine.drive.kernel_check`); :mod:`ffntsm_cli.engine.simulate` turns that
into a :class:`~ffntsm_cli.model.errors.SimulationError` or a per-trajectory status.

Compilation and caching. numba caches a function that calls other compiled functions by
their global names, not one that receives them as arguments. So the engine functions that take
the plugin's callables (:data:`SPECIALIZED`; written once, generic, in
:mod:`ffntsm_cli.engine.steps`, :mod:`ffntsm_cli.engine.loop` and
:mod:`ffntsm_cli.engine.drive`) are rewritten through their syntax tree into a small generated
module where the law, the plant terms, the valid region and the disturbance (its printed
expression) are globals (:func:`specialized_source`). The module is written once into
:func:`cache_dir` (default ``~/.cache/ffntsm/kernels``, ``$FFNTSM_KERNEL_CACHE`` to move it)
and imported from there, so ``cache=True`` stores the machine code next to it. Its name
carries a hash of every source file the kernel is compiled from (this package's math and
engine, the plugin modules: :func:`source_modules`) and of the generated source, so a change
to any of them compiles a new kernel instead of loading a stale one. Parameters (gains, plant
constants) are values read from the parameter block per trajectory, not constants: changing a
gain never recompiles (their number does: it is part of the module). A cold compile takes a
few seconds per combination; a cached one loads in tens of milliseconds (plus about 0.5 s,
once per process, for numba itself).

Processes that need the same kernel at once (a sweep's workers, two runs started together)
compile it once: :func:`load_source` holds the kernel's lock
(:func:`ffntsm_cli.model.cache.building`) while it builds or loads it, so the others wait and
then load it from the cache.

Threads: :func:`execute` splits the batch into chunks and runs them on a thread pool (the
kernel releases the GIL); the calling thread polls for progress and Ctrl-C (a flag the kernel
reads before each trajectory and every 4096 steps), so a long run stays interruptible. A
single short trajectory (:data:`INLINE_STEPS`) runs in the calling thread.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import linecache
import os
import sys
import threading
import types
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ffntsm_cli.engine import drive as drive_module
from ffntsm_cli.engine import loop as loop_module
from ffntsm_cli.engine import realistic as realistic_module
from ffntsm_cli.engine import steps as steps_module
from ffntsm_cli.engine.kernel_hash import called_modules, qualified, source_hash
from ffntsm_cli.engine.kernel_run import INLINE_STEPS, execute  # noqa: F401 - this module's API
from ffntsm_cli.engine.loop import OUT_FIELDS
from ffntsm_cli.engine.workers import THREADS_ENV, threads  # noqa: F401 - this module's API
from ffntsm_cli.model import actuator, cache, differentiator, elementary, jit, noise
from ffntsm_cli.model.cache import CACHE_ENV, cache_dir  # noqa: F401 - part of this module's API
from ffntsm_cli.model.estimators import base as estimator_base
from ffntsm_cli.model.estimators import high_gain, levant

__all__ = ["OUT_FIELDS", "Need", "execute", "load", "module_source", "plan", "specialized_source",
           "threads"]

#: The functions that take the plugin's callables (``law, terms, valid, dist``) or the
#: engine's (``point_at, check, tick``) as arguments, and those the engine's callables are;
#: :func:`specialized_source` rewrites them with the callables as module globals.
SPECIALIZED = ("point", "derivative", "accel", "advance_held", "advance_continuous",
               "kernel_point", "kernel_check", "kernel_tick", "run", "drive", "zaxpy", "zrk4",
               "estimate_start", "estimate")
CALLABLES = ("law", "terms", "mterms", "valid", "dist", "point_at", "check", "tick",
             "est_start", "est_update")
#: The modules :data:`SPECIALIZED` and the names they use come from.
SOURCES = (drive_module, loop_module, steps_module, realistic_module)
#: The modules of this package whose source a kernel is compiled from (or calls into): a
#: change to any of them makes a new kernel (:func:`module_source`). The jitable blocks of the
#: realistic loop (noise, actuator, differentiator, the built-in estimators) are hashed too:
#: every module of the package that holds compiled code is, so that none can be added to a
#: kernel and missed by its name (a plugin estimator's module: :func:`source_modules`).
OWN_MODULES = (jit, elementary, noise, actuator, differentiator, estimator_base, levant,
               high_gain, steps_module, loop_module, realistic_module, drive_module,
               sys.modules[__name__])
#: Arguments that become module constants as well (numba then prunes the other branches):
#: ``stateful`` is ``NZ > 0`` (a controller state, whose tuple arithmetic ``zaxpy``, ``zrk4``
#: uses numba's ``tuple_setitem`` in place of :func:`ffntsm_cli.engine.steps.tuple_setitem`);
#: ``discrete`` is ``ND > 0`` (discrete states, updated at each control sample:
#: :mod:`ffntsm_cli.engine.loop`); ``mismatch`` says that the law sees a nominal model
#: ``mterms`` other than the plant
#: (:func:`ffntsm_cli.engine.steps.point`): without one, ``mterms`` is ``terms``, ``NM = 0``
#: and the branch that calls it is pruned; ``realistic``: sampling, delay and actuator
#: (:mod:`ffntsm_cli.engine.realistic`), pruned when off.
CONSTANTS = ("first_order", "stateful", "discrete", "mismatch", "realistic")

_HEADER = '''\
"""Generated by ffntsm_cli.engine.kernels ({law} / {terms} / d = {dist!r}); delete freely.

The engine functions below are ffntsm_cli.engine.steps / ffntsm_cli.engine.kernels with the plugin's
functions bound as globals instead of passed as arguments (see specialized_source).
"""
import numpy as np
from numba import njit
from numba.cpython.unsafe.tuple import tuple_setitem
from numba.np.unsafe.ndarray import to_fixed_tuple
from numpy import (absolute as abs, arccos, arcsin, arctan, cos, cosh, e, exp, log, pi, sign,
                   sin, sinh, sqrt, tan, tanh)

{imports}
from {law_module} import {law_name} as _law
from {terms_module} import {terms_name} as _terms
from {valid_module} import {valid_name} as _valid
{model_import}
from {start_module} import {start_name} as _est_start
from {update_module} import {update_name} as _est_update
law = njit(error_model="numpy", no_cpython_wrapper=True)(_law)
terms = njit(error_model="numpy", no_cpython_wrapper=True)(_terms)
valid = njit(error_model="numpy", no_cpython_wrapper=True)(_valid)
{model_terms}
est_start = njit(error_model="numpy", no_cpython_wrapper=True)(_est_start)
est_update = njit(error_model="numpy", no_cpython_wrapper=True)(_est_update)
first_order = {first_order}
NP, NQ, NZ = {sizes}
NM = {nm}
NE = {ne}
ND = {nd}
stateful = NZ > 0
discrete = ND > 0
mismatch = {mismatch}
realistic = {realistic}


@njit(error_model="numpy", no_cpython_wrapper=True)
def dist(t, x1, x2, _w):
{unpack}    return float({dist})
'''


@functools.cache
def specialized_source() -> tuple[str, list[tuple[str, str]]]:
    """The source of the :data:`SPECIALIZED` functions with their callable parameters (and
    :data:`CONSTANTS`) removed from the definitions and from the calls between them, each
    decorated with ``@njit`` (``drive``: ``cache=True, nogil=True``; all with numpy's error
    model), and the ``(module, name)`` globals they need.

    numba can cache a function that calls other compiled functions by their global names,
    but not one that receives them as arguments; this rewrite (of the real code, through its
    syntax tree) is what lets the one engine be both generic and cached.
    """
    import ast
    import inspect
    import textwrap

    blocks, free = [], set()
    for name in SPECIALIZED:
        fn = next(getattr(m, name) for m in SOURCES if hasattr(m, name))
        tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
        fdef = tree.body[0]
        _drop_arguments(fdef.args, CALLABLES + CONSTANTS)
        deco = ('njit(cache=True, nogil=True, error_model="numpy")' if name == "drive"
                else 'njit(error_model="numpy", no_cpython_wrapper=True)')
        fdef.decorator_list = [ast.parse(deco, mode="eval").body]
        for node in ast.walk(fdef):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and (
                    node.func.id in SPECIALIZED or node.func.id in CALLABLES):
                node.args = [a for a in node.args
                             if not (isinstance(a, ast.Name) and a.id in CALLABLES + CONSTANTS)]
        names = [n for n in ast.walk(fdef) if isinstance(n, ast.Name)]
        bound = {a.arg for a in fdef.args.args} | {
            n.id for n in names if isinstance(n.ctx, ast.Store)}
        free |= {n.id for n in names if isinstance(n.ctx, ast.Load)} - bound
        blocks.append(ast.unparse(fdef))
    local = set(SPECIALIZED) | set(CALLABLES) | set(CONSTANTS) | {
        "np", "range", "len", "to_fixed_tuple", "tuple_setitem", "NP", "NQ", "NZ", "NM", "ND"}
    needed = []
    for name in sorted(free - local):
        for mod in SOURCES:
            if hasattr(mod, name):
                needed.append((mod.__name__, name))
                break
    engine = "point_at = kernel_point\ncheck = kernel_check\ntick = kernel_tick\n"
    return "\n\n\n".join(blocks) + "\n\n\n" + engine, needed


def _drop_arguments(arguments, names) -> None:
    """Remove the parameters ``names`` from the ``ast.arguments`` of a definition, with their
    defaults (which belong to the last parameters)."""
    plain = len(arguments.args) - len(arguments.defaults)
    kept = [(a, None if k < plain else arguments.defaults[k - plain])
            for k, a in enumerate(arguments.args) if a.arg not in names]
    arguments.args = [a for a, _ in kept]
    arguments.defaults = [d for _, d in kept if d is not None]


_LOCK = threading.Lock()
_LOADED: dict[tuple, object] = {}
_FAILED: dict[tuple, str] = {}
_NOTES: dict[tuple, str] = {}
#: Kernels a child process is building (:mod:`ffntsm_cli.engine.compile_ahead`): name -> an
#: event set once the child is done with it; :func:`load_source` waits for it, then loads.
PENDING: dict[str, threading.Event] = {}


_qualified, _source_hash = qualified, source_hash  # shared with joint_kernels


@functools.lru_cache(maxsize=256)
def module_source(law, terms, valid, first_order: bool, dist: str, sizes: tuple[int, int, int],
                  model=None, realistic: bool = False, constants: tuple[str, ...] = (),
                  estimator=None, discrete: int = 0) -> tuple[str, str] | None:
    """The generated module's ``(name, source)`` for one combination, or None when a function
    is not importable by its qualified name (a lambda, a local function). ``sizes``: the
    lengths of ``p``, ``q`` and ``z`` (:func:`ffntsm_cli.engine.drive.drive`); ``model``:
    ``(mterms, nm)``, the nominal model's terms and the length of its vector when the law
    sees a model other than the plant (``mismatch``), else None; ``realistic``: as named;
    ``constants``: the names of the experiment's named constants that ``dist`` may use, bound
    in ``dist`` to the values of its argument ``_w`` (one row of the block's
    :attr:`~ffntsm_cli.engine.parameters.ParameterBlock.expression`); ``estimator``: the
    estimator's ``(start, update)`` (:mod:`ffntsm_cli.model.estimators.base`; default
    :data:`~ffntsm_cli.engine.realistic.DEFAULT_ESTIMATOR`), bound as globals too and their
    module hashed into the name; ``discrete``: the number of the controller's discrete states
    (0: none, the law's usual forms)."""
    import keyword

    if any(not c.isidentifier() or keyword.iskeyword(c) or c.startswith("_") for c in constants):
        raise ValueError(f"constants: identifiers not starting with '_' expected, got {constants}")
    est = realistic_module.DEFAULT_ESTIMATOR if estimator is None else tuple(estimator)
    names = [_qualified(f) for f in (law, terms, valid, *est)]
    if model is not None:
        names.append(_qualified(model[0]))
    if any(q is None for q in names):
        return None
    (lm, ln), (tm, tn), (vm, vn), (sm, sn), (um, un) = names[:5]
    model_import, model_terms, nm = "", "mterms = terms", 0
    if model is not None:
        (mm, mn), nm = names[5], int(model[1])
        model_import = f"from {mm} import {mn} as _mterms\n"
        model_terms = 'mterms = njit(error_model="numpy", no_cpython_wrapper=True)(_mterms)'
    body, needed = specialized_source()
    imports = "\n".join(f"from {m} import {n}" for m, n in needed)
    src = _HEADER.format(law=f"{lm}.{ln}", terms=f"{tm}.{tn}", dist=dist, law_module=lm,
                         law_name=ln, terms_module=tm, terms_name=tn, valid_module=vm,
                         valid_name=vn, first_order=bool(first_order), imports=imports,
                         sizes=tuple(int(v) for v in sizes), model_import=model_import,
                         model_terms=model_terms, nm=nm, mismatch=model is not None,
                         realistic=bool(realistic), ne=len(constants), start_module=sm,
                         start_name=sn, update_module=um, update_name=un, nd=int(discrete),
                         unpack="".join(f"    {c} = _w[{j}]\n" for j, c in enumerate(constants)))
    src += "\n\n" + body
    key = _source_hash(source_modules(law, terms, valid, *est,
                                      *(() if model is None else model[:1])))
    key = hashlib.sha256((key + src).encode()).hexdigest()[:20]
    return f"ffntsm_kernel_{ln}_{tn}_{key}", src


def source_modules(law, terms, valid, *more) -> tuple[str, ...]:
    """The modules whose files the name of a kernel hashes: this package's
    (:data:`OWN_MODULES`), those the generated module imports from, and the plugin's (where
    ``law``, ``terms`` and ``valid`` live, and ``more``: the estimator's functions, a nominal
    model's terms, with those of every function they call by a global name, transitively:
    :func:`called_modules`); sorted."""
    _, needed = specialized_source()
    plugin = called_modules((law, terms, valid, *more))
    return tuple(sorted({*(m.__name__ for m in OWN_MODULES), *(m for m, _ in needed),
                         *plugin} - {""}))


def load(law, terms, valid, first_order: bool, dist: str, sizes: tuple[int, int, int],
         model=None, realistic: bool = False, constants: tuple[str, ...] = (), estimator=None,
         discrete: int = 0):
    """The compiled kernel module of a combination (built, or loaded from the cache).

    ``sizes``, the lengths of the law's and the plant's parameter vectors and of the
    controller state, are part of the module (:func:`ffntsm_cli.engine.drive.drive`), as is
    ``model`` (``(mterms, nm)``: the nominal model's terms and the length of its vector, or
    None when the law sees the plant itself; :func:`module_source`), as is the estimator's
    ``(start, update)`` (``estimator``, default Levant's), as are the names of the
    named constants ``constants`` (their values are data: one row per trajectory) and the
    number ``discrete`` of discrete states (their initial values are data too). A cache
    entry that fails to load (a truncated ``.nbc``, a garbage ``.nbi``) is removed and the
    kernel compiled again into fresh files; when the cache cannot be written (a full disk) the
    kernel is compiled in memory for this process (:func:`_build`). Either way the engine is
    the compiled one, and the note says what happened.

    Returns
    -------
    (module or None, str)
        The module and how it was obtained (loaded from the cache, compiled, repaired...), or
        None and the reason it could not be built (numba missing, a function that numba
        cannot compile...), which the engine reports before running the numpy path instead.

    Raises
    ------
    ffntsm_cli.model.cache.CacheError
        The cache directory or one of this kernel's entries is unsafe
        (:func:`ffntsm_cli.model.cache.checked`): nothing is loaded from it.
    """
    need, why = plan(law, terms, valid, first_order, dist, sizes, model, realistic, constants,
                     estimator, discrete)
    if need is None:
        return None, why
    jit.register_all()
    return load_source(*need)


class Need(NamedTuple):
    """A kernel a run needs: the arguments of :func:`load_source` (a child process can build
    it from them alone: :mod:`ffntsm_cli.engine.compile_ahead`)."""

    name: str
    src: str
    warm: object
    key: object = None


def plan(law, terms, valid, first_order: bool, dist: str, sizes: tuple[int, int, int],
         model=None, realistic: bool = False, constants: tuple[str, ...] = (), estimator=None,
         discrete: int = 0) -> tuple[Need | None, str]:
    """``(Need, "")`` of the kernel :func:`load` of the same arguments loads, without building
    or loading it, or ``(None, why)`` when there is none (the reasons of :func:`load`)."""
    if not jit.numba_available():
        return None, "numba is not installed (or FFNTSM_ENGINE=numpy)"
    sizes = tuple(int(v) for v in sizes)
    model = None if model is None else (model[0], int(model[1]))
    constants = tuple(constants)
    estimator = None if estimator is None else tuple(estimator)
    named = module_source(law, terms, valid, first_order, dist, sizes, model, realistic,
                          constants, estimator, int(discrete))
    if named is None:
        return None, "the law, plant terms or estimator are not module-level functions"
    name, src = named
    sizes = (*sizes, 0 if model is None else model[1], len(constants), int(discrete))
    return Need(name, src, functools.partial(_warm, sizes=sizes), (name, sizes)), ""


def load_source(name: str, src: str, warm, key=None):
    """The generated module ``name`` of source ``src``, imported from :func:`cache_dir` (written
    there first) and warmed by ``warm(module)``, which compiles (or loads) its cached function
    ``drive``; once per process and ``key`` (default ``name``). The repairs and the notes are
    those of :func:`load`, which calls it; so does :mod:`ffntsm_cli.engine.joint_kernels`.
    Returns ``(module or None, note)``; raises :class:`~ffntsm_cli.model.cache.CacheError`."""
    key = name if key is None else key
    child = PENDING.get(name)
    while child is not None and not child.wait(0.25):  # a child process is building it
        pass
    with _LOCK:
        if key in _LOADED:
            return _LOADED[key], _NOTES[key]
        if key in _FAILED:
            return None, _FAILED[key]
        base = cache_dir()  # checked on every use; an unsafe cache stops the run here
        try:
            with cache.building(base, name):  # another process building it: wait, then load
                module, note = _build(base, name, src, warm)
        except cache.CacheError:
            raise
        except Exception as exc:  # numba's typing and lowering errors have no common base
            _FAILED[key] = f"kernel compilation failed ({_why(exc)})"
            return None, _FAILED[key]
        _LOADED[key], _NOTES[key] = module, note
        return module, note


def _build(base: Path, name: str, src: str, warm):
    """Import the kernel ``name`` and ``warm(module)``; ``(module, note)``.

    A failure to write or read the cache (``OSError``: a full disk, a file size limit)
    compiles the kernel in memory instead, with numba's cache off (and this kernel's numba
    files removed, so that the next run writes them anew). Any other failure with numba files
    of this kernel in the cache is blamed on them: they are removed and the kernel compiled
    again, into fresh files. Any other failure is the kernel's own and propagates.
    """
    try:
        module = _import(base, name, src)
        warm(module)
    except cache.CacheError:
        raise
    except OSError as exc:  # the cache cannot be written (or read): no file of it is used
        return _in_memory(base, name, src, warm, exc)
    except Exception as exc:
        damaged = _numba_files(base, name)
        if not damaged:
            raise
        for f in damaged:
            f.unlink(missing_ok=True)
        note = (f"compiled again: the cached entry failed to load ({_why(exc)}); "
                f"{len(damaged)} damaged file(s) removed")
        try:
            module = _import(base, name, src)
            warm(module)
        except OSError as exc2:
            module, why = _in_memory(base, name, src, warm, exc2)
            return module, f"{why}; {note}"
        return module, note
    stats = module.drive.stats
    return module, ("loaded from the kernel cache" if sum(stats.cache_hits.values())
                    else "compiled into the kernel cache")


def _in_memory(base: Path, name: str, src: str, warm, exc: OSError):
    """``(module, note)``: the kernel compiled from ``src`` without touching the disk (numba's
    cache off), after ``exc`` showed that the cache cannot be written."""
    for f in (*_numba_files(base, name), base / "__pycache__" / f"{name}.lock"):
        f.unlink(missing_ok=True)
    src = src.replace("njit(cache=True,", "njit(cache=False,")
    filename = f"<ffntsm kernel {name}>"
    linecache.cache[filename] = (len(src), None, src.splitlines(True), filename)
    module = types.ModuleType(name)
    module.__file__ = filename
    sys.modules[name] = module
    exec(compile(src, filename, "exec"), module.__dict__)  # generated above, not user text
    warm(module)
    return module, f"compiled in memory: the kernel cache {base} could not be written ({_why(exc)})"


def _numba_files(base: Path, name: str) -> list[Path]:
    """numba's index and data files of the kernel module ``name``."""
    return sorted(f for f in (base / "__pycache__").glob(f"{name}.*")
                  if f.suffix in (".nbi", ".nbc"))


def _why(exc: BaseException) -> str:
    text = str(exc).strip()
    detail = text.splitlines()[-1] if text else ""
    return f"{type(exc).__name__}: {detail[:200]}" if detail else type(exc).__name__


def _import(base: Path, name: str, src: str):
    path = base / f"{name}.py"
    for entry in (path, *(base / "__pycache__").glob(f"{name}.*")):
        cache.check_entry(entry)  # nothing another user wrote is executed or unpickled
    if not path.exists() or path.read_text(encoding="utf-8") != src:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        try:
            tmp.write_text(src, encoding="utf-8")
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
        cache.prune(base)  # a new kernel: the time to drop the ones unused for a month
    else:
        cache.touch(path)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module


def _warm(module, sizes) -> None:
    """Compile (or load from the cache) the kernel's only signature, on an empty range."""
    z = np.zeros(2)
    (np_, nq, nz, nm, ne, nd) = sizes
    execute(module, np.zeros((1, np_)), np.zeros((1, nq)), np.zeros(1, np.int64),
            np.zeros((1, nz)), np.zeros((1, 2)), (z, z, z), (z, z, z), 1.0, 0, 1, 1, True,
            np.zeros((1, 6 + nz + nd, 1)), 0.0, (0, 0, 1), n_threads=1, i_range=(0, 0),
            model_rows=np.zeros((1, nm)), expression_rows=np.zeros((1, ne)),
            control=(1, 0, np.zeros(4)), sensor=None, discrete_state=np.zeros((1, nd)))
