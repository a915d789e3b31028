"""report.html in a real browser: headless Chromium (Debian's ``chromium``; ``make
toolchains`` installs it) loads a reproduction report and a probe script reports, at a
1280 px wide window, whether every image decoded, whether every animation canvas started,
advanced and drew, and whether anything overflows horizontally; a screenshot of the page
must not be blank. Skipped, with the reason, where Chromium is missing."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from runtime.report.reproduce import run_scenario
from runtime.report.reproduction import build_report

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (make toolchains)"),
]
WIDTH = 1280
#: What the probe reports, after the page's load event and two seconds of its timers.
PROBE = """
window.addEventListener("load", function () {
  setTimeout(function () {
    var imgs = Array.prototype.map.call(document.images, function (i) {
      return {ok: i.complete && i.naturalWidth > 0, alt: i.alt};
    });
    var cs = document.querySelectorAll("canvas.formation-animation");
    var canvases = Array.prototype.map.call(cs, function (c) {
      var d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data, ink = 0;
      for (var k = 0; k < d.length; k += 4) {
        if (d[k] < 200 || d[k + 1] < 200 || d[k + 2] < 200) ink++;
      }
      return {state: c.getAttribute("data-state"), frame: Number(c.getAttribute("data-frame")),
              ink: ink, pixels: c.width * c.height};
    });
    var wide = Array.prototype.filter.call(document.body.querySelectorAll("*"), function (e) {
      return e.getBoundingClientRect().right > window.innerWidth + 0.5;
    }).map(function (e) { return e.tagName; });
    var pre = document.createElement("pre");
    pre.id = "probe";
    pre.textContent = JSON.stringify({images: imgs, canvases: canvases, wide: wide,
      scrollWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth});
    document.body.appendChild(pre);
  }, 2000);
});
"""


def chromium(*args: str, profile: Path) -> subprocess.CompletedProcess:
    """Headless Chromium, offline-quiet, with a fresh profile."""
    assert CHROMIUM is not None
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        "--hide-scrollbars",
    ]
    return subprocess.run(
        [CHROMIUM, *flags, *args], capture_output=True, text=True, timeout=120, check=False
    )


@pytest.fixture(scope="module")
def report(tmp_path_factory, derivations) -> Path:
    """A reproduction report of the paper's model and two short scenarios."""
    out = tmp_path_factory.mktemp("report")
    audit = json.loads(json.dumps(derivations.check("paper").to_json(), sort_keys=True))
    results = [
        run_scenario(name, figs, out, duration=1.0, seed=None, progress=False)
        for name, figs in (("line-circle", "Fig. 5-9"), ("pentagon-line", "Fig. 12"))
    ]
    build_report(audit, results, out)
    return out / "report.html"


def test_every_image_and_animation_loads_and_nothing_overflows(report, tmp_path):
    probed = tmp_path / "probed.html"
    page = report.read_text(encoding="utf-8")
    probed.write_text(page.replace("</body>", f"<script>{PROBE}</script></body>"), "utf-8")
    proc = chromium(
        f"--window-size={WIDTH},900",
        "--virtual-time-budget=6000",
        "--dump-dom",
        probed.as_uri(),
        profile=tmp_path / "profile",
    )
    found = re.search(r'<pre id="probe">(.*?)</pre>', proc.stdout, re.S)
    assert found, f"no probe result; chromium said: {proc.stderr[-800:]}"
    probe = json.loads(found.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    n_images = page.count("<img ")
    assert n_images == 12 and len(probe["images"]) == n_images
    assert [i["alt"] for i in probe["images"] if not i["ok"]] == []
    assert len(probe["canvases"]) == 2
    for c in probe["canvases"]:
        assert c["state"] == "playing" and c["frame"] >= 1  # started and advanced
        assert 0.002 * c["pixels"] < c["ink"] < 0.5 * c["pixels"]  # drew robots, not a blot
    assert probe["innerWidth"] == WIDTH
    assert probe["scrollWidth"] <= WIDTH and probe["wide"] == []


def test_the_screenshot_is_not_blank(report, tmp_path):
    from PIL import Image

    shot = tmp_path / "shot.png"
    proc = chromium(
        f"--window-size={WIDTH},1400",
        "--virtual-time-budget=3000",
        f"--screenshot={shot}",
        report.as_uri(),
        profile=tmp_path / "profile",
    )
    assert shot.is_file(), proc.stderr[-800:]
    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert pixels.shape == (1400, WIDTH)
    dark = float(np.mean(pixels < 128))
    assert 0.005 < dark < 0.5  # text and figures on a white page
    assert pixels.std() > 20
