"""The report pages (analyser.io.report, report_sweep, view3d): their content from the summary,
self-contained (no network), and as headless Chromium shows them: no console error, the
3-D view drawn, tables and figures on the screenshot."""

import json
from html.parser import HTMLParser

import matplotlib.image as mpimg
import numpy as np
import pytest

from analyser import Options
from analyser.io.cli import main
from analyser.io.report import report_tables
from analyser.io.view3d import voxel_faces
from analyser.study import sweep
from browser import find_chromium, render


class Page(HTMLParser):
    """The elements a test looks at: tables (headers, rows), images, links, canvas, body, errors."""

    def __init__(self, text: str):
        super().__init__()
        self.tables, self.imgs, self.links, self.scripts = [], [], [], []
        self.attrs: dict[str, dict] = {}
        self._cell = None
        self._in_errors = False
        self.errors = ""
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append({"id": a.get("id"), "headers": [], "rows": []})
        elif tag == "tr" and self.tables:
            self.tables[-1]["rows"].append([])
        elif tag in ("th", "td"):
            self._cell = (tag, [])
        elif tag == "img":
            self.imgs.append(a)
        elif tag == "a":
            self.links.append(a.get("href", ""))
        elif tag == "script":
            self.scripts.append(a)
        if tag in ("body", "canvas", "select") or a.get("id"):
            self.attrs[a.get("id") or tag] = a
        self._in_errors = a.get("id") == "js-errors"

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1].append(data)
        if self._in_errors:
            self.errors += data

    def handle_endtag(self, tag):
        if tag in ("th", "td") and self._cell is not None:
            kind, text = self._cell
            t = self.tables[-1]
            (t["headers"] if kind == "th" else t["rows"][-1]).append("".join(text).strip())
            self._cell = None
        if tag == "pre":
            self._in_errors = False


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """analyser analyse rpr3 --depth 5 --report: the folder with figures/ and report.html (about 10 s)."""
    out = tmp_path_factory.mktemp("report") / "rpr3"
    assert main(["analyse", "rpr3", "--depth", "5", "--out", str(out), "--report", "--no-cache"]) == 0
    return out


@pytest.fixture(scope="module")
def chromium():
    path, why = find_chromium()
    if path is None:
        pytest.skip(f"headless Chromium unavailable: {why}")
    return path


def test_voxel_faces_of_known_shapes():
    g = -np.ones((4, 4, 4), int)
    g[1, 1, 1] = 0
    cells, kind, label = voxel_faces(g)
    assert len(cells) == 6 and set(kind) == set(range(6)) and (cells == [1, 1, 1]).all()
    g[2, 1, 1] = 1                       # two labelled cubes side by side: 6 + 6 faces, two of them shared
    cells, kind, label = voxel_faces(g)
    assert len(cells) == 12 and sorted(np.bincount(label)) == [6, 6]
    g[2, 1, 1] = 0                       # one label: the shared faces vanish
    assert len(voxel_faces(g)[0]) == 10


def test_tables_come_from_the_summary(analysed):
    summary = json.loads((analysed / "summary.json").read_text())
    tables = {title: (cols, rows) for title, cols, rows in report_tables(summary)}
    assert len(tables["Aspects"][1]) == len(summary["aspects"])
    assert len(tables["Uniqueness domains"][1]) == len(summary["uniqueness_domains"])
    assert [r[0] for r in tables["Joint-space domains"][1]] == [f"D{d['id']}" for d in summary["joint_space_domains"]]
    shares = sum(r[3] for r in tables["Joint space by number of DKM solutions"][1])
    assert 0 < shares <= 100.0 + 1e-9


def test_page_is_self_contained(analysed):
    text = (analysed / "report.html").read_text()
    page = Page(text)
    assert "http://" not in text and "https://" not in text          # no network
    assert all(i["src"].startswith("data:image/png;base64,") for i in page.imgs)
    assert all(not s.get("src") for s in page.scripts)                # every script inline
    figures = len(list((analysed / "figures").glob("*.png")))
    # the analysis figures, 3 rows of small-multiple sections, 2 graphs
    assert len(page.imgs) == figures + 3 + 2
    headers = [t["headers"] for t in page.tables]
    assert ["aspect", "det A", "volume", "% of W", "leaves"] in headers
    assert ["domain", "aspect", "basic regions", "volume", "% of W"] in headers
    data = json.loads(next(s for s in text.split('<script type="application/json" id="view3d-data">')[1:]).split(
        "</script>")[0])
    assert set(data["layers"]) == {"aspects", "uniqueness"}
    summary = json.loads((analysed / "summary.json").read_text())
    assert len(data["layers"]["aspects"]["legend"]) == len(summary["aspects"])
    assert len(data["layers"]["uniqueness"]["legend"]) == len(summary["uniqueness_domains"])


def test_report_command_rebuilds_the_page(analysed, capsys):
    (analysed / "report.html").unlink()
    assert main(["report", str(analysed)]) == 0
    assert (analysed / "report.html").exists()


def test_report_of_a_folder_without_analysis(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "holds no saved analysis" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "missing")]) == 2


def _ink(img: np.ndarray) -> float:
    """The share of pixels that are not (nearly) the page's background."""
    return float((np.abs(img[..., :3] - img[0, 0, :3]).sum(axis=-1) > 0.15).mean())


def test_analysis_page_in_chromium(analysed, chromium, tmp_path):
    dom, console, shot = render(chromium, analysed / "report.html", tmp_path)
    assert console == [], console
    page = Page(dom)
    assert page.errors.strip() == ""
    assert page.attrs["body"].get("data-view3d") == "ready"              # the 3-D view's script ran to its end
    assert int(page.attrs["view3d-canvas"]["data-drawn"]) > 1000           # and drew faces
    assert page.tables and page.tables[0]["headers"] == ["quantity", "value"]
    aspects = next(t for t in page.tables if t["headers"][:2] == ["aspect", "det A"])
    summary = json.loads((analysed / "summary.json").read_text())
    assert len(aspects["rows"]) - 1 == len(summary["aspects"])              # the header row, then one per aspect
    img = mpimg.imread(shot)
    assert img.shape[0] == 5200 and img.shape[1] == 1400
    top = img[:600]
    assert _ink(top) > 0.01              # the title and the first table
    windows = [_ink(img[y:y + 1200]) for y in range(600, img.shape[0] - 1200, 600)]
    assert max(windows) > 0.05           # figures somewhere below the tables, not a blank page


# appended to a copy of the page: drag on the canvas, then colour by uniqueness domains
INTERACT = """<script>
window.addEventListener('load', function () {
  var c = document.getElementById('view3d-canvas'), before = c.toDataURL();
  c.dispatchEvent(new PointerEvent('pointerdown', {clientX: 300, clientY: 300, pointerId: 7, bubbles: true}));
  c.dispatchEvent(new PointerEvent('pointermove', {clientX: 420, clientY: 260, pointerId: 7, bubbles: true}));
  c.dispatchEvent(new PointerEvent('pointerup', {clientX: 420, clientY: 260, pointerId: 7, bubbles: true}));
  var s = document.getElementById('view3d-layer');
  s.value = 'uniqueness';
  s.dispatchEvent(new Event('change'));
  requestAnimationFrame(function () { requestAnimationFrame(function () {
    document.body.dataset.rotated = String(c.toDataURL() !== before);
    document.body.dataset.legend = String(document.querySelectorAll('#view3d-legend label').length);
  }); });
});
</script></body>"""


def test_the_3d_view_rotates_and_switches_layers(analysed, chromium, tmp_path):
    page = tmp_path / "interact.html"
    page.write_text((analysed / "report.html").read_text().replace("</body>", INTERACT))
    dom, console, _ = render(chromium, page, tmp_path)
    assert console == [], console
    body = Page(dom).attrs["body"]
    summary = json.loads((analysed / "summary.json").read_text())
    assert body.get("data-rotated") == "true"
    assert body.get("data-legend") == str(len(summary["uniqueness_domains"]))


def test_sweep_page_in_chromium(chromium, tmp_path):
    out = tmp_path / "study"
    table = sweep("rpr2", {"d": [9.0, 10.0], "rho_min": [4.0, 13.0]}, out, Options(depth=5, check_samples=100),
                  workers=2, progress=False)
    assert len(table) == 4 and len(table.failed) == 2            # rho_min above rho_max: no robot
    dom, console, shot = render(chromium, out / "report.html", tmp_path, size=(1400, 2400))
    assert console == [], console
    page = Page(dom)
    assert page.errors.strip() == ""
    t = next(t for t in page.tables if t["id"] == "sweep-table")
    assert t["headers"][:3] == ["design", "d", "rho_min"] and len(t["rows"]) == 1 + 4
    design_links = [h for h in page.links if h.startswith("designs/")]
    assert len(design_links) == 2 and all((out / h).exists() for h in design_links)
    failed = next(t for t in page.tables if t["headers"] == ["design", "reason"])
    assert all("rho_min" in r[1] or "limit" in r[1] for r in failed["rows"][1:])
    assert len(page.imgs) >= 6 and all(i["src"].startswith("data:image/png") for i in page.imgs)
    design = Page((out / design_links[0]).read_text())
    assert "../../report.html" in design.links                      # back to the sweep
    assert _ink(mpimg.imread(shot)[:800]) > 0.01
