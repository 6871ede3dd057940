"""docs/api.md is real: each of its Python blocks is a piece of an example under
examples/api/, every example is named there, and each example runs and prints what is true."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys

import pytest
from scipy import integrate

import ffntsm_cli as ff
from ffntsm_cli.report.tables import read_csv

from .conftest import ROOT

DOC = (ROOT / "docs" / "api.md").read_text()
EXAMPLES = ROOT / "examples" / "api"
COMMITTED = {r["label"]: r for r in read_csv(ROOT / "results" / "sip_compare" / "metrics.csv")}


def _blocks(lang: str) -> list[str]:
    return [m.group(1) for m in re.finditer(rf"^```{lang}\n(.*?)^```", DOC, re.S | re.M)]


def _printed(text: str, value: float) -> bool:
    """``text`` is ``value`` to the decimals printed (within half a unit of the last)."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return abs(float(text) - value) <= 0.5 * 10.0 ** -decimals * (1 + 1e-9)


def _example(name: str, *args) -> str:
    """Run ``examples/api/<name>.py`` from the repository root; its stdout (the process
    group is killed whatever happens)."""
    proc = subprocess.Popen([sys.executable, str(EXAMPLES / f"{name}.py"), *map(str, args)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"})
    try:
        out, err = proc.communicate(timeout=900)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert proc.returncode == 0, err
    return out


def test_every_python_block_is_an_examples_code():
    sources = "".join(p.read_text() for p in sorted(EXAMPLES.glob("*.py")))
    blocks = _blocks("python")
    assert len(blocks) >= 7
    for text in blocks:
        assert text in sources, text


def test_every_example_is_named_in_the_doc():
    for path in EXAMPLES.glob("*.py"):
        assert f"examples/api/{path.name}" in DOC, path.name


def test_every_public_name_is_documented():
    for name in ff.__all__:
        assert f"`{name}" in DOC or f"{name}`" in DOC, name


def test_table2_example_prints_the_committed_table():
    """Its rows: label, then ours and the paper's convergence time and bound, to pandas'
    decimals, as the committed table2.csv has them."""
    table2 = {r["label"]: r for r in read_csv(ROOT / "results" / "sip_compare" / "table2.csv")}
    lines = _example("table2").splitlines()
    assert lines[0].split() == ["convergence_time", "paper_convergence_time", "t_max",
                                "paper_bound"]
    rows = [line.split() for line in lines[2:]]
    assert [r[0] for r in rows] == list(COMMITTED)
    for label, *cells in rows:
        old = table2[label]
        for text, col in zip(cells, ("convergence_time", "paper_convergence_time", "t_max",
                                     "paper_bound"), strict=True):
            assert _printed(text, float(old[col])), (label, col, text)


def test_load_example_prints_what_the_doc_says():
    printed = re.search(r"^prints\n\n```\n(.*?)^```", DOC, re.S | re.M).group(1)
    assert _example("load") == printed


def test_simulate_example_bound_and_exact_settling_time():
    out = _example("simulate")
    m = re.search(r"convergence ([\d.]+) s, bound ([\d.]+) s", out)
    conv, bound = float(m.group(1)), float(m.group(2))
    assert 0 < conv <= bound
    gains = {"type": "proposed", "alpha1": 2, "beta1": 2}
    assert _printed(m.group(2), ff.bound(gains).t_max)
    # Lemma 1: T(y0) = integral_0^y0 dy / (l1 y^m1 + l2 y^m2), here by quadrature
    quad, _ = integrate.quad(lambda y: 1.0 / (y ** 1.8 + y ** (5 / 9)), 0.0, 1.0,
                             epsabs=1e-13, epsrel=1e-13)
    assert _printed(re.search(r"T\(1\) = ([\d.]+) s", out).group(1), quad)


def test_sweep_example_runs_three_points(tmp_path):
    out = _example("sweep", tmp_path / "s").splitlines()
    assert out[0] == "3 points in 3 task(s)"
    values = dict(line.split() for line in out[1:])
    assert list(values) == ["0.5", "1", "2"]
    # alpha1 = 1 is the paper's gains: Table 2's first entry (before t_final = 3)
    assert _printed(values["1"], float(COMMITTED["proposed"]["convergence_time"]))
    assert (tmp_path / "s" / "sweep.csv").is_file()


def test_interop_example_agrees_with_ffntsm():
    pytest.importorskip("control")
    out = _example("interop")
    diff = float(re.search(r"max \|x1 difference\| ([\de.+-]+) rad", out).group(1))
    assert diff < 5e-8


def test_notebook_example_table_and_figure(tmp_path):
    pytest.importorskip("pandas")
    fig = tmp_path / "compare.png"
    out = _example("notebook_compare", fig)
    assert fig.stat().st_size > 10_000
    from ffntsm_cli.model import paper_values as paper

    for label, old in COMMITTED.items():
        m = re.search(rf"^{label}\s+{label}\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+(-?[\d.]+)$",
                      out, re.M)
        conv, tmax, stated, diff = m.groups()
        assert _printed(conv, float(old["convergence_time"]))
        assert _printed(tmax, float(old["t_max"]))
        assert _printed(stated, paper.CONVERGENCE_TIME[label])
        assert _printed(diff, float(old["convergence_time"]) - paper.CONVERGENCE_TIME[label])


def test_robustness_example_spreads_around_the_nominal_run():
    """The true pole mass drawn within +-20% of Table 1 (the model held there): 40 samples,
    each held in the band, whose convergence times spread around the nominal run's committed
    Table 2 entry (m at Table 1 lies inside the drawn range)."""
    pytest.importorskip("pandas")
    out = _example("robustness")
    assert re.search(r"^proposed\s+40\s+1\.0\s", out, re.M), out
    lo, hi = (float(v) for v in re.search(r"40 samples: ([\d.]+) \.\. ([\d.]+) s", out).groups())
    nominal = float(COMMITTED["proposed"]["convergence_time"])
    assert lo < nominal < hi and hi - lo > 0.01


def test_arm_example_prints_the_committed_arm_tables():
    """The n-joint API: the per-joint convergence times of results/arm_compare/table2.csv
    and the largest torques of its metrics.csv (max_abs_u over the whole run)."""
    pytest.importorskip("pandas")
    out = _example("arm").splitlines()
    assert out[0] == "joints: q1, q2"
    assert out[1].split() == ["joint", "q1", "q2", "all"]
    committed = ROOT / "results" / "arm_compare"
    t2 = {(r["label"], r["joint"]): r for r in read_csv(committed / "table2.csv")}
    labels = [r["label"] for r in read_csv(committed / "metrics.csv")]
    rows = [line.split() for line in out[3:3 + len(labels)]]
    assert [r[0] for r in rows] == labels
    for label, *cells in rows:
        for text, joint in zip(cells, ("q1", "q2", "all"), strict=True):
            assert _printed(text, float(t2[label, joint]["convergence_time"])), (label, joint)
    proposed = next(r for r in read_csv(committed / "metrics.csv") if r["label"] == "proposed")
    for name in ("u1", "u2"):
        m = re.search(rf"^proposed: max \|{name}\| ([\d.]+) N m at t = ([\d.]+) s$",
                      "\n".join(out), re.M)
        assert _printed(m.group(1), float(proposed[f"max_abs_u_{name}"])), name
        assert 0.0 <= float(m.group(2)) <= 10.0
