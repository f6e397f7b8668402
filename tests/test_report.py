"""`usooc report`: one HTML page of a results folder, opened in a real browser (headless Chromium).

The browser test skips, saying why, where no Chromium can start (.ci/run installs Debian's)."""

import json
import re
import shutil
import subprocess
from html import unescape
from html.parser import HTMLParser

import numpy as np
import pytest

from usooc_mj.cli import main

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "chrome")
# Put into a copy of the page: records every error (scripts, resources that fail to load) and, once
# the page has loaded, each <img> whose picture did not decode (naturalWidth 0), in a <pre> that
# --dump-dom shows.
PROBE = """<script>
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(e.message || ("failed to load " + (e.target.src || e.target.href || e.target.tagName)).slice(0, 200)), true);
window.addEventListener("load", () => {
  const imgs = Array.from(document.images);
  const bad = imgs.filter(i => !i.complete || i.naturalWidth === 0).map(i => i.alt);
  const out = document.createElement("pre");
  out.id = "probe";
  out.textContent = JSON.stringify({images: imgs.length, unresolved: bad, errors: window.__errors});
  document.body.appendChild(out);
});
</script>"""


def _browser():
    return next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)


@pytest.fixture(scope="module")
def wrist_folder(tmp_path_factory):
    """A real (small) wrist study, α = 0 and 0.5, 24 trials each, with its figure."""
    out = tmp_path_factory.mktemp("wrist") / "results"
    assert main(["study", "wrist", "--alpha", "0,0.5", "--rollouts", "24", "--out", str(out), "--quiet"]) == 0
    return out


class _Cells(HTMLParser):
    """The text of every <td class="cost"> and the rows of the per-α table."""

    def __init__(self):
        super().__init__()
        self.costs, self.rows, self._in = [], [], None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "tr" and attrs.get("class") in ("converged", "failed"):
            self.rows.append([attrs["class"]])
        if tag == "td":
            self._in = attrs.get("class") or "td"

    def handle_endtag(self, tag):
        if tag == "td":
            self._in = None

    def handle_data(self, data):
        if self._in == "cost":
            self.costs.append(data.strip())
        if self._in and self.rows:
            self.rows[-1].append(data.strip())


def test_the_page_shows_every_alphas_cost_and_the_inputs(wrist_folder, tmp_path, capsys):
    page = tmp_path / "page.html"
    assert main(["report", str(wrist_folder), "--out", str(page), "--no-stills"]) == 0
    assert f"report: {page}" in capsys.readouterr().out
    text = page.read_text()
    summary = json.loads((wrist_folder / "summary.json").read_text())
    cells = _Cells()
    cells.feed(text)
    assert cells.costs == [format(r["cost"], ".6g") for r in summary["records"]]
    for needle in (summary["inputs"]["model_sha256"], "mujoco", "usooc", "N = 50 intervals over T = 0.5 s",
                   "act_additive = 0.0002", "Bernoulli", "JointTorque(joint='wrist'", "effort R: flexor: 1, extensor: 1",
                   "terminal Qf: wrist: 1, wrist_dot: 0.1", "casadi 3.8.2", "Hessian taylor"):
        assert needle in unescape(text), needle
    assert text.count('<img src="data:image/png;base64,') == 1  # figure.png, embedded


def test_a_failed_alpha_is_listed_with_its_status(tmp_path, capsys):
    """Three Ipopt iterations converge nothing: both α are on the page, marked, with their status."""
    out = tmp_path / "failed"
    assert main(["study", "wrist", "--alpha", "0,0.5", "--rollouts", "2", "--max-iter", "3", "--out", str(out),
                 "--quiet"]) == 1
    text = capsys.readouterr().out
    assert "no figure: no α converged" in text and "figure.png" not in text and not (out / "figure.png").exists()
    page = tmp_path / "failed.html"
    assert main(["report", str(out), "--out", str(page), "--no-stills"]) == 0
    cells = _Cells()
    cells.feed(page.read_text())
    assert [row[0] for row in cells.rows] == ["failed", "failed"]
    assert all("Maximum_Iterations_Exceeded" in row for row in cells.rows)
    assert "2 of 2 values did not converge" in page.read_text()


def test_report_bad_input_exits_2_and_writes_nothing(wrist_folder, tmp_path, capsys):
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    assert "no summary.json" in capsys.readouterr().err
    assert main(["report", str(wrist_folder), "--out", str(tmp_path / "page.txt"), "--no-stills"]) == 2
    assert "must end in .html" in capsys.readouterr().err
    assert not (tmp_path / "page.txt").exists()


def test_the_page_loads_in_a_browser_with_every_image(wrist_folder, tmp_path):
    """Headless Chromium opens the page from disk: no error, every image decoded (the figure and a
    still per α where OpenGL draws them), and a screenshot that is not one colour."""
    browser = _browser()
    if browser is None:
        pytest.skip(f"no browser to open the page ({', '.join(BROWSERS)} not on PATH); .ci/run installs chromium")
    page = tmp_path / "report.html"
    assert main(["report", str(wrist_folder), "--out", str(page)]) == 0
    html = page.read_text()
    expected = html.count("<img ")
    probed = tmp_path / "probed.html"
    probed.write_text(html.replace("</head>", PROBE + "</head>", 1))
    flags = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
             f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000"]
    try:
        dom = subprocess.run(flags + ["--dump-dom", probed.as_uri()], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as err:
        pytest.skip(f"{browser} did not start: {err}")
    found = re.search(r'<pre id="probe">(.*?)</pre>', dom.stdout, re.S)
    if dom.returncode != 0 and found is None:
        pytest.skip(f"{browser} could not start headless (exit {dom.returncode}): {dom.stderr[-500:]}")
    assert found, f"the page did not finish loading: {dom.stderr[-500:]}"
    probe = json.loads(found.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert probe["errors"] == [] and probe["unresolved"] == []
    assert probe["images"] == expected and expected >= 1
    shot = tmp_path / "shot.png"
    subprocess.run(flags + [f"--screenshot={shot}", "--window-size=1200,1600", page.as_uri()], capture_output=True,
                   timeout=120)
    import mediapy

    image = np.asarray(mediapy.read_image(str(shot)))[..., :3].astype(float)
    assert image.std(axis=(0, 1)).max() > 10, "the screenshot is one colour"
