"""Pictures and pages: the eigenvalue plot shows the designed eigenvalues and the unit circle
at a legible scale with the legend off the data; every HTML page parses and is
self-contained (images embedded, no external URL)."""

from __future__ import annotations

import json
from html.parser import HTMLParser

import numpy as np
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.config.loader import config_path
from bipedctl.report.plots import design_progress_plot, eigenvalue_plot

runner = CliRunner()


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_eigenvalue_plot_is_legible(tmp_path):
    rng = np.random.default_rng(1)
    initial = np.concatenate([[91.0, -40 + 3j, -40 - 3j], rng.normal(size=6) * 5])
    designed = 0.67 * np.exp(1j * rng.uniform(-3, 3, size=9)) * rng.uniform(0.2, 1, size=9)
    fig = eigenvalue_plot(tmp_path / "e.png", {"initial": initial, "designed": designed}, target=0.7)
    ax, ax2 = fig.axes
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 <= -1 and x1 >= 1 and y0 <= -1 and y1 >= 1 and x1 < 2  # the circle, not the 91
    assert np.all((designed.real > x0) & (designed.real < x1) & (designed.imag > y0) & (designed.imag < y1))
    lo, hi = ax2.get_ylim()
    assert lo <= np.abs(designed).min() and hi >= 91  # the log-modulus panel reads both spectra
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()  # the closed figure, laid out as it was saved
    legend = fig.legends[0].get_window_extent(renderer)
    assert not any(_overlap(legend, a.get_window_extent(renderer)) for a in fig.axes)
    assert (tmp_path / "e.png").stat().st_size > 10_000


def test_progress_plot_uses_log_axes_where_the_range_needs_them(tmp_path):
    recs = [{"spectral_radius": r, "h2_norm": h, "step_norm": 0.3, "w": 5.0, "solver_status": s}
            for r, h, s in ((20.0, None, "Solve_Succeeded"), (2.0, 40.0, "Maximum_Iterations_Exceeded"),
                            (0.6, 7.0, "Solve_Succeeded"))]
    fig = design_progress_plot(tmp_path / "p.png", recs, target=0.7, initial={"spectral_radius": 91.0})
    assert fig.axes[0].get_yscale() == "log" and fig.axes[3].get_yscale() == "linear"
    open_marks = fig.axes[0].lines[2]  # the step that stopped short of optimality, drawn open
    assert list(open_marks.get_xdata()) == [2]


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.urls, self.tags = [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for k, v in attrs:
            if k == "src" and tag == "img":
                self.imgs.append(v)
            if k in ("src", "href") and v and ("://" in v or v.startswith("//")):
                self.urls.append(v)


def check_page(path) -> _Page:
    page = _Page()
    page.feed(path.read_text())
    page.close()
    assert "html" in page.tags and "script" not in page.tags and not page.urls
    assert page.imgs and all(src.startswith("data:image/png;base64,") for src in page.imgs)
    return page


def test_design_folder_has_a_self_contained_page_and_report_rebuilds_it(tmp_path, cache):
    out = tmp_path / "exp"
    res = runner.invoke(app, ["design", "exp", str(config_path("studies", "biped2d-exp")), "--out", str(out),
                              "--max-iter", "3", "--target-rho", "2.0"])
    assert res.exit_code == 0, res.output
    for name in ("eigenvalues.png", "progress.png", "gains.png", "report.html"):
        assert (out / name).is_file(), name
    page = check_page(out / "report.html")
    assert len(page.imgs) == 3
    text = (out / "report.html").read_text()
    assert "biped2d-exp" in text and json.loads((out / "report.json").read_text())["status"] in text
    (out / "report.html").unlink()
    assert runner.invoke(app, ["report", str(out)]).exit_code == 0
    check_page(out / "report.html")
    bad = runner.invoke(app, ["report", str(tmp_path)])
    assert bad.exit_code == 2 and "not an output folder" in bad.output
