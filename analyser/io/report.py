"""`write_report(analysis, path)`: one self-contained HTML page for an analysis.

The page holds the summary tables, the figures found in the analysis folder's figures/
(embedded as PNG), the region and bijection graphs drawn, 2-D sections as small multiples
and an interactive 3-D view of the aspects and uniqueness domains. Everything is inline:
it opens from the file system, with no server and no network.

Every number of the tables comes from `Analysis.summary()` through one function,
`report_tables`, so that only it changes when the summary does.
"""

from __future__ import annotations

from pathlib import Path

from ..model.errors import InputError
from ..numerics.cache import atomic_write_text
from ..result import ROBOT_FILE, Analysis
from .html import esc, figure_html, fmt, page_html, table_html
from .plot import ASPECT_COLOURS, _palette
from .report_figures import bijection_graph_figure, region_graph_figure, section_multiples
from .view3d import VIEW3D_JS, view3d_html

__all__ = ["write_report", "report_html", "report_tables", "load_for_report", "ROBOT_FILE"]


# the figures `analyser analyse` writes, in the paper's order, with their captions
FIGURE_CAPTIONS = {
    "joint_space.png": "Figure 2: the joint space Q = g(W) by number of DKM solutions",
    "workspace.png": "Figure 3: the workspace W, leaves by class",
    "singular.png": "Figure 5: the type-2 singular surface",
    "aspects.png": "Figure 6: the aspects",
    "characteristic.png": "Figure 9: S and the characteristic surface of WA1",
    "basic_regions.png": "Figure 10: the basic regions",
    "basic_components.png": "Figure 11: the joint-space domains",
    "uniqueness_domains.png": "Figure 12: the uniqueness domains",
    "top_domain_regions.png": "Figure 13: the regions over the domain with the most solutions",
    "workspace_section.png": "a W section: aspects",
    "joint_section.png": "a Q section: number of DKM solutions",
    "uniqueness_section.png": "a W section: uniqueness domains",
    "regions_section.png": "a W section: basic regions",
    "domains_section.png": "a Q section: joint-space domains",
}


def _kv(pairs: list[tuple[str, object]]) -> tuple[list[str], list[list]]:
    return ["quantity", "value"], [[k, v] for k, v in pairs]


def report_tables(summary: dict) -> list[tuple[str, list[str], list[list]]]:
    """The report's tables from an analysis summary: [(title, columns, rows)]."""
    w, q, o = summary["workspace"], summary["joint_space"], summary["options"]
    total_w = w["volume"] or 1.0
    tables = [("Analysis", *_kv([
        ("robot", summary["robot"]), ("pose", ", ".join(summary["pose"])), ("joints", ", ".join(summary["joints"])),
        ("depth (cells per axis)", f"{o['depth']} ({1 << o['depth']})"), ("seed, DKM seed", f"{o['seed']}, {o['dkm_seed']}"),
        ("volume of W", w["volume"]), ("certified bounds of vol W", f"{fmt(w['volume_bounds'][0])} .. {fmt(w['volume_bounds'][1])}"),
        ("W leaves", w["leaves"]), ("volume of Q (of the joint box)", f"{fmt(q['volume'])} ({fmt(q['box_volume'])})"),
        ("aspects", len(summary["aspects"])), ("basic regions", len(summary["basic_regions"])),
        ("joint-space domains", len(summary["joint_space_domains"])),
        ("uniqueness domains", len(summary["uniqueness_domains"])),
        ("time (s)", round(sum(summary.get("timings", {}).values()), 2))]))]
    tables.append(("Aspects", ["aspect", "det A", "volume", "% of W", "leaves"],
                   [[f"WA{a['id'] + 1}", ">0" if a["sign"] > 0 else "<0", a["volume"], 100 * a["volume"] / total_w,
                     a["leaves"]] for a in summary["aspects"]]))
    by_count: dict[int, list[float]] = {}
    for d in summary["joint_space_domains"]:
        by_count.setdefault(d["solutions"], []).append(d["volume"])
    tables.append(("Joint space by number of DKM solutions", ["solutions (measured)", "domains",
                                                              "volume (with its share of the band)",
                                                                         "% of the joint box"],
                   [[k, len(v), sum(v), 100 * sum(v) / q["box_volume"]] for k, v in sorted(by_count.items())]))
    tables.append(("Joint-space domains", ["domain", "DKM solutions", "by aspect", "regions by aspect", "volume",
                                           "regions"],
                   [[f"D{d['id']}", d["solutions"], " + ".join(map(str, d["solutions_per_aspect"])),
                     " + ".join(map(str, d["regions_per_aspect"])), d["volume"], len(d["regions"])]
                    for d in summary["joint_space_domains"]]))
    tables.append(("Uniqueness domains", ["domain", "aspect", "basic regions", "volume", "% of W"],
                   [[f"U{u['id']}", f"WA{u['aspect'] + 1}", len(u["regions"]), u["volume"], 100 * u["volume"] / total_w]
                    for u in summary["uniqueness_domains"]]))
    tables.append(("Basic regions", ["region", "aspect", "joint-space domain", "volume", "leaves"],
                   [[f"R{r['id']}", f"WA{r['aspect'] + 1}", f"D{r['domain']}", r["volume"], r["leaves"]]
                    for r in summary["basic_regions"]]))
    c = summary["checks"]
    tables.append(("Checks (Proposition 1, Theorems 1 and 2, sampled)", *_kv(
        [("joint vectors sampled (uniform in the joint box)", c.get("samples")), ("in the band", c.get("in_band"))]
        + [(k.replace("_", " "), c[k]) for k in ("count_mismatch", "wrong_domain", "two_in_one_region",
                                                 "two_in_one_uniqueness_domain", "w_q_disagreement", "unresolved")
           if k in c]
        + [("problems", "; ".join(summary.get("problems", [])) or "none")])))
    tables.append(("Timings (s)", *_kv(list(summary.get("timings", {}).items()))))
    return tables


def _layers(analysis) -> list:
    asp, d = analysis.aspects, analysis.domains
    aspect_names = {a.id: f"WA{a.id + 1} (det A {'>' if a.sign > 0 else '<'} 0)" for a in asp.aspects}
    aspect_colours = {a.id: ASPECT_COLOURS[a.id % len(ASPECT_COLOURS)] for a in asp.aspects}
    pal = _palette(max(len(d.uniqueness_domains), 1))
    ud_names = {u.id: f"U{u.id} in WA{u.aspect + 1}" for u in d.uniqueness_domains}
    ud_colours = {u.id: str(pal[u.id % len(pal)]) for u in d.uniqueness_domains}
    return [("aspects", "aspects", asp.label, aspect_names, aspect_colours),
            ("uniqueness", "uniqueness domains", d.uniqueness_domain, ud_names, ud_colours)]


def report_html(analysis: Analysis, folder: Path | None = None, links: list[tuple[str, str]] = ()) -> str:
    """The page of one analysis; ``folder`` is where its figures/ are (if any), ``links``
    (text, href) go under the title (e.g. back to a sweep)."""
    summary = analysis.summary()
    robot = analysis.robot
    sections = []
    tables = report_tables(summary)
    body = "".join(f"<h3>{esc(t)}</h3>" + (table_html(cols, rows) if len(rows) <= 40 else
                                          f"<details><summary>{len(rows)} rows</summary>{table_html(cols, rows)}</details>")
                   for t, cols, rows in tables[1:])
    sections.append(("Summary", "summary", table_html(*tables[0][1:]) + body))
    sections.append(("Sections", "sections", '<div class="grid">' + "".join(
        figure_html(p, caption) for caption, p in section_multiples(analysis)) + "</div>"))
    script = ""
    if robot.n == 3:
        sections.append(("3-D view", "view3d", view3d_html(analysis.workspace.tree, _layers(analysis),
                                                            [s.name for s in robot.pose])))
        script = VIEW3D_JS
    else:
        sections.append(("3-D view", "view3d", f'<p class="note">The 3-D view draws 3-DOF robots; this one has '
                                               f'{robot.n} pose axes: see its sections.</p>'))
    sections.append(("Graphs", "graphs", '<div class="grid">'
                     + figure_html(region_graph_figure(analysis), "basic regions and their adjacency across S_c")
                     + figure_html(bijection_graph_figure(analysis), "each basic region and the joint-space domain "
                                                                     "its image covers") + "</div>"))
    figs = sorted(Path(folder, "figures").glob("*.png"), key=lambda p: (list(FIGURE_CAPTIONS).index(p.name)
                                                                          if p.name in FIGURE_CAPTIONS else 99, p.name)) \
        if folder is not None else []
    if figs:
        sections.append(("Figures", "figures", '<div class="grid">' + "".join(
            figure_html(p, FIGURE_CAPTIONS.get(p.name, p.stem.replace("_", " ")), width=560) for p in figs)
            + "</div>"))
    nav = "".join(f' · <a href="{esc(h)}">{esc(t)}</a>' for t, h in links)
    lead = (f"{esc(robot.description or robot.name)}: {robot.n} DOF, pose ({esc(', '.join(summary['pose']))}), "
            f"joints ({esc(', '.join(summary['joints']))}); depth {analysis.options.depth}, seed "
            f"{analysis.options.seed}; robot fingerprint {esc(summary['robot_fingerprint'])}{nav}")
    return page_html(f"analyser: {robot.name}", lead, sections, script)


def write_report(analysis: Analysis, path: str | Path, folder: str | Path | None = None,
                 links: list[tuple[str, str]] = ()) -> Path:
    """Write the page of ``analysis`` to ``path`` (atomically); figures from ``folder``/figures."""
    path = Path(path)
    atomic_write_text(path, report_html(analysis, Path(folder) if folder is not None else None, links))
    return path


def load_for_report(folder: str | Path) -> Analysis:
    """The analysis saved in ``folder``, with the robot it was made for (`Analysis.load`: the file
    and geometry in robot.json, else the shipped robot of its name).

    Raises
    ------
    InputError
        If the folder holds no saved analysis.
    """
    folder = Path(folder)
    if not (folder / "analysis.json").exists():
        modes = sorted(p.parent.name for p in folder.glob("mode_*/analysis.json"))
        if modes:   # `analyse` of every working mode writes one folder a mode
            raise InputError(f"report: {folder} holds one analysis a working mode: give one of its folders "
                             f"({', '.join(str(folder / m) for m in modes)})")
        raise InputError(f"report: {folder} holds no saved analysis (analysis.json) nor sweep (sweep.json)")
    return Analysis.load(folder)

