"""`write_sweep_report(folder)`: the page of a design study, ``report.html`` in the sweep's folder.

The sweep's table (one row per design, linked to the design's own page), the figures of
each quantity against the swept parameters (embedded), and the failed designs with their
reasons. A finished design whose page is missing (a sweep run with ``report=False``) gets
one, from its saved analysis.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..model.errors import AnalyserError, InputError
from ..numerics.cache import atomic_write_text
from ..study.table import SweepTable
from .html import esc, figure_html, page_html, table_html
from .report import load_for_report, write_report
from .sweep_figures import sweep_figures

__all__ = ["write_sweep_report"]

DESIGN_PAGE = "report.html"


def _design_pages(folder: Path, table: SweepTable) -> dict[str, str]:
    """{design id: relative link} of the designs that have a page, writing the missing ones."""
    links = {}
    for row in table.rows:
        if row["status"] != "done":
            continue
        design = folder / "designs" / row["design"]
        page = design / DESIGN_PAGE
        if not page.exists():
            try:
                write_report(load_for_report(design), page, design, links=[("the sweep", "../../report.html")])
            except (AnalyserError, OSError):
                continue  # its analysis files are gone: the row stays, without a link
        links[row["design"]] = f"designs/{row['design']}/{DESIGN_PAGE}"
    return links


def write_sweep_report(folder: str | Path) -> Path:
    """Write ``folder``/report.html (and figures/) for the sweep in ``folder``; returns its path.

    Raises
    ------
    InputError
        If the folder holds no sweep table.
    """
    folder = Path(folder)
    try:
        table = SweepTable.from_json(json.loads((folder / "table.json").read_text()))
        meta = json.loads((folder / "sweep.json").read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"report: {folder} holds no sweep (table.json, sweep.json): {exc}") from None
    links = _design_pages(folder, table)
    figures = sweep_figures(table, folder / "figures")
    cols = table.columns
    rows = []
    for r in table.records():
        cells = [r[c] for c in cols]
        d = cells[0]
        cells[0] = f'<a href="{esc(links[d])}">{esc(d)}</a>' if d in links else esc(d)
        rows.append(cells)
    failed = table.failed
    statuses = [r["status"] for r in table.rows]
    body = table_html(cols, rows, table_id="sweep-table", raw={0},
                      row_class=lambda i: "failed" if statuses[i] != "done" else "")
    sections = [("Table", "table", '<div style="overflow-x:auto">' + body + "</div>" + '<p class="note">Also as table.csv and table.json beside this page. '
                 'domains[k]: joint-space domains where the DKM counts k solutions; Q_share[k]: the share of the '
                 'joint box with k solutions; time_s: the analysis of the design, in its worker.</p>')]
    if failed:
        sections.append(("Failed designs", "failed", table_html(["design", "reason"],
                                                                [[r["design"], r["reason"]] for r in failed])))
    sections.append(("Figures", "figures", '<div class="grid">'
                     + "".join(figure_html(path, caption) for caption, path in figures) + "</div>"))
    o = meta.get("options", {})
    grid = "; ".join(f"{esc(k)} ∈ {{{', '.join(esc(v) for v in vals)}}}" for k, vals in meta.get("params", {}).items())
    lead = (f"{len(table)} designs of {esc(meta.get('robot', '?'))} over {grid}: "
            f"{len(table) - len(failed)} done, {len(failed)} failed; depth {o.get('depth')}, seed {o.get('seed')}")
    path = folder / "report.html"
    atomic_write_text(path, page_html(f"analyser design study: {meta.get('robot', '')}", lead, sections))
    return path
