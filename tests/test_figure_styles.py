"""The figures outside Figures 3-6 (Figure 2, the evidence, sweeps, ``bound --plot``): the
publication style (mathtext labels with units, legends outside every axes, the dpi they are
saved at), ``bound --plot``'s formats, and the same bytes for the same figure."""

from __future__ import annotations

import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image
from typer.testing import CliRunner

from ffntsm_cli.cli.main import app
from ffntsm_cli.model.bounds import Bound
from ffntsm_cli.report import evidence as ev
from ffntsm_cli.report import figures as F
from ffntsm_cli.report.bound_plots import convergence_figure, settling_time_figure
from ffntsm_cli.report.style import LINE_STYLES
from ffntsm_cli.report.sweep_plots import sweep_figure

MAGIC = {"png": b"\x89PNG\r\n\x1a\n", "pdf": b"%PDF-", "svg": b"<?xml"}


def _convergence():
    t = np.linspace(0.0, 4.0, 4001)
    return convergence_figure([(t, np.exp(-k * t), f"case{k}: $\\alpha_1 = {k}$")
                               for k in (1, 2, 3)])


def _settling():
    return settling_time_figure(1.0, 1.0, 1.8, 5 / 9, marks=[3.0])


def _controller_run(label, status, bounds):
    """What :func:`ffntsm_cli.report.evidence.settling_figure` reads of a controller's run."""
    n = len(status)
    t = np.where(np.asarray(status) == "settled",
                 np.random.default_rng(len(label)).uniform(0.1, 3.0, n), np.nan)
    return SimpleNamespace(
        result=SimpleNamespace(t_settle=t, status=np.asarray(status, dtype=object)),
        bounds=bounds,
        controller=SimpleNamespace(label=label, params=SimpleNamespace(type=label)))


def _evidence():
    b = [Bound(4.889, {}, "Theorem 2, eq. (20) as printed", "(20)", {}),
         Bound(4.852, {}, "Theorem 2, eq. (20) read consistently: eq. (7) applied", "", {})]
    r = np.logspace(-2, 6, 60)
    mixed = ["settled"] * 40 + ["horizon"] * 10 + ["underflow"] * 10
    return ev.settling_figure(r, [_controller_run("proposed", ["settled"] * 60, b),
                                  _controller_run("zuo", mixed, b[:1])], 10.0)


def _sweep():
    rows = [{"a": a, "label": lab, "convergence_time": a * (2 if lab == "q" else 1)}
            for a in (1.0, 2.0, 3.0) for lab in ("p", "q")]
    return sweep_figure(rows, ["a"], "convergence_time", ["p", "q"])


def _sweep_map():
    rows = [{"a": a, "b": b, "label": lab, "convergence_time": a * b if a < 3 else np.nan}
            for a in (1, 2, 3) for b in (0.01, 1, 100) for lab in ("p", "q")]
    return sweep_figure(rows, ["a", "b"], "convergence_time", ["p", "q"])


class _Record:
    """What :func:`ffntsm_cli.report.figures.spectrum_figure` reads of a Trajectory."""

    def __init__(self, label, u, dt=1e-3):
        self.label, self.dt, self.u_applied = label, dt, None
        self.t, self._u = np.arange(u.size) * dt, u

    def column(self, name):
        return {"u": self._u}[name]


def _spectrum():
    t = np.arange(8000) * 1e-3
    rng = np.random.default_rng(1)
    trajs = [_Record(f"c{i}", np.sin(2 * np.pi * 0.5 * t) + 10.0 ** -i * rng.normal(size=t.size))
             for i in range(5)]
    return F.spectrum_figure(trajs, SimpleNamespace(units=("rad", "rad/s", "N")),
                             {tr.label: tr.label for tr in trajs})


BUILDERS = {"figure 2": _convergence, "bound --plot": _settling, "evidence": _evidence,
            "sweep line": _sweep, "sweep map": _sweep_map, "spectrum": _spectrum}


@pytest.mark.parametrize("name", list(BUILDERS))
def test_legends_and_titles_sit_outside_every_axes(name):
    fig = BUILDERS[name]()
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    axes = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]
    legends = fig.legends + [ax.get_legend() for ax in axes if ax.get_legend()]
    texts = [ax.title for ax in axes if ax.get_title()] + legends
    for item in texts:
        box = item.get_window_extent(r)
        for ax in axes:
            assert not box.overlaps(ax.get_window_extent(r)), (name, item)
    for a, b in ((x, y) for i, x in enumerate(texts) for y in texts[i + 1:]):
        assert not a.get_window_extent(r).overlaps(b.get_window_extent(r)), (name, a, b)
    if name != "sweep map":
        assert legends, name


@pytest.mark.parametrize("name, xlabel, ylabel", [
    ("figure 2", "$t$ (s)", "$x_1$"),
    ("bound --plot", "initial value $|z_0|$", "settling time $T(z_0)$ (s)"),
    ("evidence", "$|x_0|$", "settling time (s)"),
    ("sweep line", "a", "convergence_time (s)"),
    ("spectrum", "$f$ (Hz)", "PSD of $u$ (N$^2$/Hz)"),
])
def test_axis_labels_are_mathtext_with_units(name, xlabel, ylabel):
    ax = BUILDERS[name]().axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == (xlabel, ylabel)


def test_the_spectrum_is_log_log_with_the_cut_off_marked():
    """Both axes logarithmic, one curve per controller and the 10 Hz cut-off a vertical line
    in the legend (5 curves and the cut-off: two legend rows of 4 above the axes)."""
    fig = _spectrum()
    ax = fig.axes[0]
    assert (ax.get_xscale(), ax.get_yscale()) == ("log", "log")
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert sorted(labels) == [f"c{i}" for i in range(5)] + ["cut-off 10 Hz"]
    cut = [ln for ln in ax.get_lines() if ln.get_label() == "cut-off 10 Hz"]
    assert len(cut) == 1 and list(cut[0].get_xdata()) == [10.0, 10.0]


def test_curves_differ_in_dashes_as_well_as_colour():
    """Greyscale printing keeps the curves apart: the curves take the style table's entries
    in order, whose dash patterns all differ."""
    assert len({str(s["ls"]) for s in LINE_STYLES}) == len(LINE_STYLES)
    for fig in (_convergence(), _settling(), _sweep()):
        curves = [ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata()) > 2]
        assert [ln.get_color() for ln in curves] == [
            s["color"] for s in LINE_STYLES[:len(curves)]]


@pytest.mark.parametrize("name", list(BUILDERS))
def test_pngs_are_written_at_200_dpi(tmp_path, name):
    fig = BUILDERS[name]()
    F.save(fig, tmp_path / "f.png")
    w, h = Image.open(tmp_path / "f.png").size
    assert (w, h) == tuple(round(v) for v in fig.get_size_inches() * 200)


def bound(*args):
    return CliRunner().invoke(app, ["bound", *map(str, args)])


@pytest.mark.parametrize("fmt", ["png", "pdf", "svg"])
def test_bound_plot_writes_the_format_of_its_name_reproducibly(tmp_path, fmt):
    """The same figure written twice by the same code gives the same bytes (no date, no
    version, fixed SVG ids): exact equality is the claim."""
    paths = [tmp_path / f"{i}.{fmt.upper() if i else fmt}" for i in (0, 1)]
    for p in paths:
        res = bound("--plot", p, "--settle", 3)
        assert res.exit_code == 0, res.output
    first, second = (p.read_bytes() for p in paths)
    assert first[:len(MAGIC[fmt])] == MAGIC[fmt]
    assert first == second


@pytest.mark.parametrize("name", ["t.jpg", "t.png.bak", "t"])
def test_bound_plot_refuses_other_names_in_one_line(tmp_path, name):
    res = bound("--plot", tmp_path / name)
    assert res.exit_code == 1 and "Traceback" not in res.output
    text = res.stderr.strip()
    assert len(text.splitlines()) == 1, text
    assert text.startswith(f"error: --plot {tmp_path / name}:")
    assert "must end in .png, .pdf, .svg" in text


WRITE_BOTH = """
import sys
from ffntsm_cli.report.bound_plots import settling_time_figure
from ffntsm_cli.report.figures import save
fig = settling_time_figure(1.0, 1.0, 1.8, 5 / 9, marks=[3.0])
for fmt in ("svg", "pdf"):
    save(fig, f"{sys.argv[1]}.{fmt}")
"""


def test_svg_and_pdf_bytes_do_not_depend_on_the_process(tmp_path):
    """Two processes with different string hashing write the same bytes."""
    for seed in ("1", "2"):
        subprocess.run([sys.executable, "-c", WRITE_BOTH, str(tmp_path / seed)], check=True,
                       env={**os.environ, "PYTHONHASHSEED": seed})
    for fmt in ("svg", "pdf"):
        assert (tmp_path / f"1.{fmt}").read_bytes() == (tmp_path / f"2.{fmt}").read_bytes()


@pytest.mark.parametrize("fmt", ["png", "pdf", "svg"])
def test_figure_2_and_evidence_bytes_are_reproducible(tmp_path, fmt):
    for name in ("figure 2", "evidence"):
        for i in (1, 2):
            F.save(BUILDERS[name](), tmp_path / f"{i}.{fmt}")
        assert (tmp_path / f"1.{fmt}").read_bytes() == (tmp_path / f"2.{fmt}").read_bytes()
