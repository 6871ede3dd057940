"""``ffntsm bench --study``: ``ffntsm run configs/sip_robustness.yaml`` against the engine.

The study of issue 12 (the nominal run, 500 Monte Carlo samples of five controllers and the
ablation) is timed warm, as a new process whose kernel cache (the user's,
:func:`~ffntsm_cli.model.cache.cache_dir`) a first run has filled. Its
yardstick is the bare compiled batch loop of the bench (:func:`ffntsm_cli.app.bench.
compiled_batch_loop`, the ideal closed loop of the proposed controller, ``prange`` over the
trajectories) measured in the same run: the study's trajectory-steps (every controller, every
sample of every condition, read from the run's manifest) at the bare loop's rate give the
*ideal seconds*, and the target is the warm wall time over them, at most
:data:`STUDY_TARGET`. Issue 12 asked for "at most 60 s warm on 2 cores"; on the 2-core AMD
EPYC where the bare loop runs 3.4 M trajectory-steps/s, 60 s is 2.7 times the ideal seconds
of the study's 75 M trajectory-steps, which is the ratio kept here.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

from ffntsm_cli.app.bench_process import time_command
from ffntsm_cli.app.bench_table import Row, information, ratio, target

#: Most the warm study may take, as a multiple of its trajectory-steps at the bare batch rate.
STUDY_TARGET = 2.7


def trajectory_steps(manifest: dict, controllers: int, steps: int) -> int:
    """The trajectory-steps a run with a study and an ablation integrated: the nominal run,
    the file's study, and every condition of the ablation that was not the study itself
    (the condition keeping every section, with the study's number of samples)."""
    runs = 1
    study = manifest.get("robustness") or {}
    runs += int(study.get("samples", 0))
    conditions = (manifest.get("ablation") or {}).get("conditions", {})
    widest = max((len(c["sections"]) for c in conditions.values()), default=0)
    reused = False
    for cond in conditions.values():
        if (not reused and study and len(cond["sections"]) == widest
                and cond["samples"] == study.get("samples")):
            reused = True
            continue
        runs += int(cond["samples"])
    return runs * controllers * steps


def study_part(config: Path, bare_rate: float, log=print, machine: str = ""):
    """Time the warm study and compare it with the bare batch loop (module docstring).

    Parameters
    ----------
    config : Path
        ``configs/sip_robustness.yaml``.
    bare_rate : float
        Trajectory-steps per second of the bare compiled batch loop, measured in this run.
    log : callable
        Progress lines.
    machine : str
        The CPU's name, beside the absolute numbers.

    Returns
    -------
    (list of Row, list of Target)
    """
    from ffntsm_cli.model.cache import cache_dir

    with tempfile.TemporaryDirectory() as tmp:
        cache, out = cache_dir(), Path(tmp) / "run"  # the user's cache: warm is what is timed
        args = ["run", str(config), "--out", str(out), "--force"]
        log("timing `ffntsm run configs/sip_robustness.yaml`: a first run fills the kernel "
            "cache where it lacks a kernel")
        time_command(args, cache, ok_codes=(0, 1))
        warm = time_command(args, cache, ok_codes=(0, 1))
        manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
        resolved = (out / "config.resolved.yaml").read_text(encoding="utf-8")
    import yaml

    doc = yaml.safe_load(resolved)
    sim = doc["simulation"]
    steps = int(round(float(sim["t_final"]) / float(sim["dt"])))
    total = trajectory_steps(manifest, len(doc["controllers"]), steps)
    ideal = total / bare_rate if bare_rate > 0 else math.nan
    rows = [Row("ffntsm run configs/sip_robustness.yaml, warm", float(sim["t_final"]),
                warm.wall, math.nan,
                note=f"a new process, kernels cached; {total / 1e6:.1f} M trajectory-steps, "
                     f"{ideal:.1f} s at the bare batch loop's rate; CPU {warm.cpu:.1f} s")]
    targets = [information("run sip_robustness.yaml warm (s)", warm.wall, machine),
               target("run sip_robustness.yaml warm / its steps at the bare batch rate",
                      ratio(warm.wall, ideal), "<=", STUDY_TARGET)]
    return rows, targets
