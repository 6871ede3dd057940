"""Figures: formats from the file name, dpi, legends outside the data and the zoom insets of
Figures 3 and 6 (the decimation of their long lines: tests/test_decimate.py)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.config.loader import load_experiment
from ffntsm_cli.model.errors import ConfigError
from ffntsm_cli.report import figures as F


@pytest.fixture(scope="module")
def figure_run(tmp_path_factory):
    """A short four-controller run, figures in three formats."""
    from tests.conftest import CONFIGS

    out = tmp_path_factory.mktemp("fig") / "r"
    res = run_experiment(CONFIGS / "sip_compare.yaml", [
        "simulation.t_final=2", "metrics.window=[0, 2]", "output.figures.control=fig6.pdf",
        "output.figures.phase=fig5.svg", "output.format=pdf", "output.dpi=120",
    ], out=out)
    return res


def test_formats_follow_the_file_names_and_output_format(figure_run):
    d = figure_run.run_dir / "figures"
    names = sorted(p.name for p in d.iterdir())
    assert names == ["fig3_tracking_error.pdf", "fig3_tracking_error.png", "fig4_states.pdf",
                     "fig4_states.png", "fig5.pdf", "fig5.svg", "fig6.pdf"]
    assert (d / "fig6.pdf").read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in (d / "fig5.svg").read_bytes()[:1000]
    from matplotlib.image import imread

    png = imread(d / "fig4_states.png")
    # 120 dpi: the figure's size in inches times the dpi (pixels are whole).
    fig = F.build("states", list(figure_run.trajectories.values()), _plant(figure_run), {}, dpi=120)
    w, h = fig.get_size_inches() * 120
    assert png.shape[:2] == (round(h), round(w))


def _plant(result):
    from ffntsm_cli.app.cases import build

    return build(result.experiment).plant


def test_the_same_figure_gives_the_same_bytes(tmp_path, figure_run):
    trajs = list(figure_run.trajectories.values())
    for ext in ("pdf", "svg", "png"):
        for i in (1, 2):
            F.save(F.build("tracking_error", trajs, _plant(figure_run), {}),
                   tmp_path / f"{i}.{ext}", dpi=100)
        assert (tmp_path / f"1.{ext}").read_bytes() == (tmp_path / f"2.{ext}").read_bytes()


@pytest.mark.parametrize("override, words", [
    ("output.figures.control=fig6.jpg", ["output.figures.control", ".png, .pdf, .svg"]),
    ("output.dpi=20", ["output.dpi", "from 50 to 1200"]),
    ("output.dpi=high", ["output.dpi", "from 50 to 1200"]),
    ("output.format=tiff", ["output.format", "'png', 'pdf' or 'svg'"]),
])
def test_bad_figure_settings_are_one_line_config_errors(override, words):
    from tests.conftest import CONFIGS

    with pytest.raises(ConfigError) as info:
        load_experiment(CONFIGS / "sip_compare.yaml", [override])
    text = str(info.value)
    assert len(text.strip().splitlines()) == 1 and all(w in text for w in words), text


def _boxes(fig):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    main = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "inset_axes"]
    return r, main


@pytest.mark.parametrize("kind", ["tracking_error", "states", "phase"])
def test_legends_sit_outside_every_axes(figure_run, kind):
    fig = F.build(kind, list(figure_run.trajectories.values()), _plant(figure_run),
                  {k: k for k in figure_run.trajectories})
    r, axes = _boxes(fig)
    legends = fig.legends + [ax.get_legend() for ax in axes if ax.get_legend()]
    assert legends
    for leg in legends:
        box = leg.get_window_extent(r)
        for ax in axes:
            assert not box.overlaps(ax.get_window_extent(r)), (kind, ax.get_title())


def test_zoom_insets_of_figures_3_and_6(figure_run):
    trajs, plant = list(figure_run.trajectories.values()), _plant(figure_run)
    fig3 = F.build("tracking_error", trajs, plant, {})
    (inset,) = fig3.axes[0].child_axes
    lo, hi = F.steady_window(trajs)
    assert inset.get_xlim() == (lo, hi) and hi == trajs[0].t[-1]
    # After lo every |e1| stays within 5% of its peak: the inset's y range is that small.
    assert np.ptp(inset.get_ylim()) < 0.2 * np.ptp(fig3.axes[0].get_ylim())
    fig6 = F.build("control", trajs, plant, {})
    panels = [ax for ax in fig6.axes if ax.child_axes]
    assert len(panels) == len(trajs)
    for ax, tr in zip(panels, trajs, strict=True):
        (zoom,) = ax.child_axes
        a, b = zoom.get_xlim()
        assert b - a == pytest.approx(F.ZOOM_SECONDS, abs=1e-9)
        u = tr.column("u")[(tr.t >= a) & (tr.t <= b)]
        zlo, zhi = zoom.get_ylim()
        assert zlo < u.min() and u.max() < zhi  # every zoomed sample inside the inset


def test_bench_times_the_png_figures_and_the_import_floor(short_config):
    from ffntsm_cli.app.figure_timing import time_figures

    res = time_figures(short_config, repeat=1)
    assert res["files"] == 4  # the PNGs only: sip_compare's extra PDFs are not timed
    for key in ("decimated", "full", "imports"):
        wall, cpu = res[key]
        assert 0 < wall < 600 and 0 < cpu < 600


def test_the_control_figure_shows_the_input_the_plant_received():
    """With an actuator the controller's command exceeds the limit; Figure 6's panels show the
    applied input, which never does."""
    import yaml

    from ffntsm_cli.app.ablation import condition_doc

    from .conftest import ROOT

    doc = yaml.safe_load((ROOT / "configs" / "sip_robustness.yaml").read_text())
    doc = condition_doc(doc, ["actuator"])
    doc["controllers"] = [c for c in doc["controllers"] if c["label"] == "li"]
    doc["simulation"]["t_final"] = 1.0
    doc["metrics"]["window"] = [0, 1]
    result = run_experiment(doc, write=False)
    tr = result.trajectories["li"]
    assert np.max(np.abs(tr.u)) > 30.0 >= np.max(np.abs(tr.u_applied))
    fig = F.control_figure([tr], type("P", (), {"units": ("rad", "rad/s", "N")})(),
                           lambda i, t: "li", decimate=False)
    main = fig.axes[0]
    y = np.concatenate([line.get_ydata() for line in main.get_lines()])
    assert np.max(np.abs(y)) <= 30.0 and "applied" in main.get_ylabel()
