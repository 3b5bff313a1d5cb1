"""The HTML parts every report shares: the style sheet, escaping, number
formats, tables and inline images (shared helper: imports no other module of
the package)."""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from typing import Any, Iterable

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:1.5em auto;max-width:1200px;
color:#222;padding:0 1em}
h1{margin-bottom:.1em} h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:1.6em}
.sub{color:#666;margin-top:0}
table{border-collapse:collapse;margin:.5em 0 1em 0;font-size:.92em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right;vertical-align:top}
th{background:#f3f3f3} td.l,th.l{text-align:left}
.ok{background:#e8f6e8;border-left:6px solid #2e8b57;padding:.5em 1em}
.bad{background:#fdecea;border-left:6px solid #c0392b;padding:.5em 1em}
.cards{display:flex;flex-wrap:wrap;gap:1em}
.card{border:1px solid #ddd;border-radius:6px;padding:.6em 1em;min-width:11em}
.card .v{font-size:1.6em;font-weight:600} .card .k{color:#666;font-size:.85em}
img{max-width:100%;border:1px solid #eee;margin:.4em 0}
pre{background:#f7f7f7;padding:.6em;overflow:auto;max-height:30em;font-size:.8em}
details{margin:.2em 0} summary{cursor:pointer}
.na{color:#888;font-style:italic}
.hm{display:flex;flex-wrap:wrap;gap:.6em} .hm figure{margin:0;flex:1 1 30%;min-width:18em}
.hm figcaption{font-size:.85em;color:#555}
"""


def finite(x: Any) -> float | None:
    """x as a finite float; None for a missing value, a bool, text or NaN."""
    try:
        v = None if isinstance(x, bool) or x is None else float(x)
    except (TypeError, ValueError):
        return None
    return v if v is not None and math.isfinite(v) else None


def esc(x: Any) -> str:
    return html.escape(str(x), quote=True)


def fmt_num(x: Any, digits: int = 1) -> str:
    v = finite(x)
    if v is None:
        return '<span class="na">n/a</span>'
    if float(v).is_integer() and abs(v) < 1e15:
        return f"{int(v):,}"
    if abs(v) >= 1e5:
        return f"{v:,.0f}"
    return f"{v:,.{digits}f}"


def fmt_pct(x: Any) -> str:
    v = finite(x)
    return '<span class="na">n/a</span>' if v is None else f"{100 * v:.1f}%"


def fmt_ratio(x: Any) -> str:
    v = finite(x)
    return '<span class="na">n/a</span>' if v is None else f"{v:.2f}×"


def table(headers: list[str], rows: Iterable[list[str]], left: int = 1) -> str:
    """An HTML table; cells are HTML already (escape text with esc). The
    first `left` columns are left-aligned."""
    h = "".join(f'<th class="{"l" if i < left else ""}">{c}</th>' for i, c in enumerate(headers))
    body = []
    for r in rows:
        body.append("<tr>" + "".join(f'<td class="{"l" if i < left else ""}">{c}</td>' for i, c in enumerate(r))
                    + "</tr>")
    if not body:
        body.append(f'<tr><td class="l na" colspan="{len(headers)}">not available</td></tr>')
    return f"<table><tr>{h}</tr>{''.join(body)}</table>"


def img_tag(path: Path, alt: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img alt="{esc(alt)}" src="data:image/png;base64,{data}">'
