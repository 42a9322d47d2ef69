"""Self-contained HTML pages: tables, embedded PNG images, one stylesheet, no network.

Every page records the script errors it meets in ``<pre id="js-errors">`` (window.onerror),
so that a headless browser's DOM shows whether its scripts ran.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

__all__ = ["esc", "fmt", "table_html", "img_html", "figure_html", "page_html", "section_html"]

STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0 auto;max-width:1280px;padding:0 18px 40px;
color:#1d2330;background:#fcfcfd;line-height:1.4}
h1{font-size:1.6em;margin:18px 0 4px}h2{font-size:1.25em;margin:28px 0 8px;border-bottom:1px solid #dde;padding-bottom:3px}
h3{font-size:1.02em;margin:16px 0 6px}p.lead{color:#556;margin-top:0}
table{border-collapse:collapse;font-size:0.86em;margin:6px 0 12px}th,td{padding:3px 9px;border-bottom:1px solid #e6e8ee;
text-align:right;white-space:nowrap}th{background:#f0f2f7;position:sticky;top:0}td.t,th.t{text-align:left}
tr.failed td{background:#fff1f0}tr:hover td{background:#f5f8ff}
.grid{display:flex;flex-wrap:wrap;gap:14px}.grid figure{margin:0;max-width:100%}figure img{max-width:100%;
border:1px solid #e6e8ee;background:#fff}figcaption{font-size:0.82em;color:#556;max-width:640px}
nav a{margin-right:14px}details summary{cursor:pointer;color:#345}.note{color:#667;font-size:0.88em}
#js-errors:empty{display:none}#js-errors{color:#b00;background:#fff1f0;padding:8px}
"""

ERRORS_JS = """window.__errors=[];window.addEventListener('error',function(e){window.__errors.push(String(e.message));
var p=document.getElementById('js-errors');if(p){p.textContent+=String(e.message)+'\\n';}});"""


def esc(text) -> str:
    return html.escape(str(text), quote=True)


def fmt(value) -> str:
    """A cell's text: integers as they are, other numbers to 5 significant digits, NaN/None blank."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        return f"{value:.5g}"
    return str(value)


def table_html(columns: list[str], rows: list[list], table_id: str = "", row_class=None, raw: set[int] = frozenset(),
               headers: list[str] | None = None) -> str:
    """A table; cells are escaped and formatted (`fmt`) except in the column indices ``raw``
    (already HTML); text columns are left-aligned."""
    out = [f'<table{f" id={esc(table_id)!r}" if table_id else ""}><thead><tr>']
    numeric = [all(isinstance(r[k], (int, float)) or r[k] is None for r in rows) for k in range(len(columns))]
    for k, c in enumerate(headers or columns):
        out.append(f'<th class="{"" if numeric[k] else "t"}">{esc(c)}</th>')
    out.append("</tr></thead><tbody>")
    for i, r in enumerate(rows):
        cls = row_class(i) if row_class else ""
        out.append(f'<tr{f" class={cls!r}" if cls else ""}>')
        for k, v in enumerate(r):
            text = v if k in raw else esc(fmt(v))
            out.append(f'<td class="{"" if numeric[k] else "t"}">{text}</td>')
        out.append("</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def img_html(png: bytes | Path, alt: str, width: int | None = None) -> str:
    """An <img> with the PNG embedded as a data URI."""
    data = Path(png).read_bytes() if isinstance(png, Path) else png
    w = f' width="{width}"' if width else ""
    return f'<img alt="{esc(alt)}"{w} src="data:image/png;base64,{base64.b64encode(data).decode()}">'


def figure_html(png: bytes | Path, caption: str, width: int | None = None) -> str:
    return f"<figure>{img_html(png, caption, width)}<figcaption>{esc(caption)}</figcaption></figure>"


def section_html(title: str, body: str, anchor: str) -> str:
    return f'<section id="{esc(anchor)}"><h2>{esc(title)}</h2>{body}</section>'


def page_html(title: str, lead: str, sections: list[tuple[str, str, str]], script: str = "") -> str:
    """A whole page: a title, a lead line, a navigation bar and the (title, anchor, html) sections."""
    nav = "".join(f'<a href="#{esc(a)}">{esc(t)}</a>' for t, a, _ in sections)
    body = "".join(section_html(t, h, a) for t, a, h in sections)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{esc(title)}</title>"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<style>{STYLE}</style><script>{ERRORS_JS}</script></head><body>"
            f"<h1>{esc(title)}</h1><p class=\"lead\">{lead}</p><nav>{nav}</nav><pre id=\"js-errors\"></pre>"
            f"{body}<script>{script}</script></body></html>\n")
