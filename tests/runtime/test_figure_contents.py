"""What the rendered figures show (runtime/results/figures.py), checked on the drawn Figure: the
legend names every controller drawn, the second-half panels of the controls figure draw a
moving RMS (no 1 kHz band), the zoomed formation-state axes draw the error with no offset
notation, every figure names the model, and the report's captions name the controllers
and styles the figures draw (runtime/report/reproduction.py)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from runtime.control.sliding_mode import VARIANTS
from runtime.report.reproduction import _FIGURES
from runtime.results import figures

NOTE = "model paper (sha256 0123456789ab)"


@pytest.fixture(scope="module")
def logs(paper_run):
    return {v: paper_run("line-circle", v, 1.0).log for v in VARIANTS}


@pytest.fixture
def drawn(monkeypatch):
    """The Figure objects the figure functions save, by file stem."""
    out = {}
    save = figures._save

    def keep(fig, path, note=None):
        out[path.stem.split("_", 1)[1] if "_" in path.stem else path.stem] = fig
        return save(fig, path, note)

    monkeypatch.setattr(figures, "_save", keep)
    return out


def _labels(ax):
    return [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")]


@pytest.mark.timeout(300)
def test_every_figure_names_the_model_and_the_legends_every_controller(logs, drawn, tmp_path):
    figures.render_all(logs, tmp_path, prefix="lc", note=NOTE)
    assert set(drawn) == {
        "trajectory", "formation_shape", "formation_states", "controls", "sliding_surfaces",
        "compensator",
    }  # fmt: skip
    for name, fig in drawn.items():
        assert NOTE in [t.get_text() for t in fig.texts], name
    want = [figures.CONTROLLER_LABELS[v] for v in VARIANTS]
    for name in ("formation_states", "controls"):
        ax = drawn[name].axes[0]
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert [x for x in legend if x != "desired"] == want, name


@pytest.mark.timeout(300)
def test_the_controls_zoom_draws_a_moving_rms_per_controller(logs, drawn, tmp_path):
    figures.controls_figure(logs, tmp_path / "lc_controls.png")
    fig = drawn["controls"]
    zoom = fig.axes[1]  # follower 2, alpha, second half
    assert "moving RMS" in zoom.get_ylabel() and "RMS over 100 ms" in zoom.get_title()
    lines = {line.get_label(): line for line in zoom.get_lines()}
    log = logs["smc"]
    m = figures._second_half(log.t)
    u = log.u[:, 0, 0]
    n = int(round(figures.RMS_WINDOW / (log.t[1] - log.t[0])))
    k = int(np.flatnonzero(m)[10])  # an independent RMS over the n samples up to k
    want = np.sqrt(np.mean(u[k - n + 1 : k + 1] ** 2))
    y = lines["SMC"].get_ydata()
    assert y[10] == pytest.approx(want, rel=1e-9)
    # a moving RMS varies slowly: far less total variation than the raw input
    assert np.sum(np.abs(np.diff(y))) < 0.2 * np.sum(np.abs(np.diff(u[m])))


@pytest.mark.timeout(300)
def test_the_state_zoom_draws_the_error_without_offset_notation(logs, drawn, tmp_path):
    figures.formation_states_figure(logs, tmp_path / "lc_formation_states.png")
    fig = drawn["formation_states"]
    FigureCanvasAgg(fig).draw()
    zoom = fig.axes[1]  # follower 2, l, second half
    assert zoom.get_ylabel() == "$l_{12} - l_{12}^d$ [m]"
    assert zoom.yaxis.get_offset_text().get_text() == ""
    log = logs["ra-smc"]
    m = figures._second_half(log.t)
    line = next(x for x in zoom.get_lines() if x.get_label() == "R-A SMC")
    np.testing.assert_array_equal(line.get_ydata(), log.l[m, 0] - log.desired[0, 0])


def test_the_captions_name_what_is_drawn():
    styles = figures.describe_styles(list(VARIANTS))
    for v in VARIANTS:
        assert figures.CONTROLLER_LABELS[v] in styles
    assert styles == (
        "R-A SMC wide solid blue, SMC thin solid red, R-A SMC (sat) dashed green, "
        "R-A SMC + feed-forward dotted purple"
    )
    for v in VARIANTS:  # the words describe the style the figures draw
        style = figures._style(v, 0)
        assert figures.COLOUR_NAMES[style["color"]] in styles
    captions = dict(_FIGURES)
    assert "circles are the robots" in captions["formation_shape"]
    assert "crosses where each follower's castor point should be" in captions["formation_shape"]
    assert "{styles}" in captions["controls"] and "moving RMS" in captions["controls"]
