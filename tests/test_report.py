"""``ridecalc report``: one self-contained HTML page, parsed and rendered in a headless browser."""

from __future__ import annotations

import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.cli import app

runner = CliRunner()


class Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.h2, self.attrs, self._in_h2 = [], [], [], False

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.attrs += [(tag, k, v or "") for k, v in attrs]
        self._in_h2 = tag == "h2"

    def handle_endtag(self, tag):
        self._in_h2 = False if tag == "h2" else self._in_h2

    def handle_data(self, data):
        if self._in_h2:
            self.h2.append(data)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "debrief.html"
    res = runner.invoke(app, ["report", str(CONFIGS / "setup2_porpoising.yaml"), "-o", str(out)])
    assert res.exit_code == 0, res.output
    return out


def test_the_page_holds_every_section_and_nothing_outside_itself(page):
    text = page.read_text()
    p = Page()
    p.feed(text)
    assert p.h2[:2] == ["The answer", "Inputs"]
    for want in ("Quasi-static", "Stability", "Time domain", "Static ride-height sweep", "Lap", "Resolved configuration"):
        assert any(h.startswith(want) for h in p.h2), want
    assert p.tags.count("svg") >= 5 and p.tags.count("table") >= 6
    assert "script" not in p.tags and "iframe" not in p.tags and "link" not in p.tags
    # no reference leaves the file: SVG's namespaces are names, not fetches
    fetched = [(t, k, v) for t, k, v in p.attrs if k in ("src", "href", "xlink:href") and not v.startswith(("#", "data:"))]
    assert fetched == []
    assert "recommended: point 59: static FRH 22 mm, RRH 47 mm" in text   # the sweep's answer, first
    assert "configs/gp2_car.yaml" in text                                 # the car chain among the inputs


def test_names_from_files_are_text_not_markup(tmp_path):
    setup = tmp_path / "evil.yaml"
    setup.write_text(f"car: {CONFIGS / 'setup1_baseline.yaml'}\nname: '<script>alert(1)</script>'\n")
    out = tmp_path / "r.html"
    res = runner.invoke(app, ["report", str(setup), "-o", str(out), "--no-time-domain"])
    assert res.exit_code == 0, res.output
    text = out.read_text()
    assert "<script>" not in text and "&lt;script&gt;alert(1)&lt;/script&gt;" in text


def test_the_report_refuses_to_overwrite_an_input_and_needs_html(tmp_path):
    res = runner.invoke(app, ["report", str(CONFIGS / "setup2_porpoising.yaml"), "-o",
                              str(CONFIGS / "gp2_car.yaml")])
    assert res.exit_code == 2
    res = runner.invoke(app, ["report", str(CONFIGS / "setup2_porpoising.yaml"), "-o", str(tmp_path / "r.pdf")])
    assert res.exit_code == 2 and ".html" in res.output


def test_the_page_renders_in_a_headless_browser(page, tmp_path):
    browser = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if browser is None:
        pytest.skip("no headless browser here (.ci/run installs Debian's chromium where it can)")
    shot = tmp_path / "shot.png"
    run = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                          "--window-size=1200,3000", f"--screenshot={shot}", page.as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert shot.is_file(), run.stderr[-2000:]
    import matplotlib.image

    img = matplotlib.image.imread(shot)
    assert img.shape[:2] == (3000, 1200)
    grey = img[..., :3].mean(axis=2)
    # not blank: text and pictures put dark pixels on most bands of the page
    bands = grey.reshape(30, 100, 1200).min(axis=(1, 2))
    assert (bands < 0.5).mean() > 0.8 and np.std(grey) > 0.05
