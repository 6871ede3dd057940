"""How many worker threads a compiled batch runs on (:func:`threads`) and the pool that runs
its chunks (:func:`run_chunks`), out of :mod:`ffntsm_cli.engine.kernels` (which re-exports
them) and shared with :mod:`ffntsm_cli.engine.joint_kernels`."""

from __future__ import annotations

import os

#: Environment variable capping the worker threads (default: the usable cores).
THREADS_ENV = "FFNTSM_THREADS"


def threads() -> int:
    """Worker threads for a batch: ``$FFNTSM_THREADS`` or the cores this process may use."""
    env = os.environ.get(THREADS_ENV, "").strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def run_chunks(chunk, n_chunks: int, workers: int, inline: bool, progress, done, steps_total,
               abort) -> None:
    """Run ``chunk(c)`` for ``c < n_chunks`` on a pool of ``workers`` threads (a compiled
    kernel's share of a batch each; the kernel releases the GIL), or ``chunk(0)`` in the
    calling thread when ``inline``.

    The calling thread polls every 0.05 s: ``progress(fraction)`` (when given) from the steps
    the kernels count in ``done`` out of ``steps_total``; on any exception (a Ctrl-C) it sets
    ``abort[0] = 1``, which every kernel reads, waits for the chunks to stop and re-raises.
    """
    from concurrent.futures import ThreadPoolExecutor, wait

    if inline:
        chunk(0)  # short enough to run here: no thread, and Ctrl-C waits at most ~0.1 s
        return
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="ffntsm-kernel")
    futures = []
    try:
        futures = [pool.submit(chunk, c) for c in range(n_chunks)]
        pending = set(futures)
        while pending:
            _, pending = wait(pending, timeout=0.05)
            if progress is not None:
                progress(min(1.0, float(done.sum()) / steps_total))
        for f in futures:
            f.result()
    except BaseException:
        abort[0] = 1
        wait(futures)
        raise
    finally:
        pool.shutdown(wait=True)
