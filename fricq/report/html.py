"""A self-contained HTML page for a batch (figures embedded as data URIs; renders only)."""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fricq.report.batch import with_unit

__all__ = ["batch_html"]

_STYLE = """
body{font-family:system-ui,sans-serif;margin:2em;color:#222}
table{border-collapse:collapse;font-size:0.85em}
td,th{border:1px solid #ccc;padding:3px 6px;text-align:right}
th{background:#eee} td.l{text-align:left} .failed{background:#fdd} .ok{background:#efe}
img{max-width:100%;border:1px solid #ddd;margin:4px 0}
"""
# sets data-figures on <body> once every image has decoded, so a headless browser (and a
# person) can tell the page rendered; a broken image sets "broken"
_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });
  document.body.setAttribute('data-figures', bad.length ? 'broken' : 'ok');
  document.body.setAttribute('data-n-figures', String(imgs.length));
});
"""


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}">'


def batch_html(report: dict[str, Any], *, fields: Sequence[str],
               trend_figures: Sequence[Path] = ()) -> str:
    """The page: counts, the summary table, each log's figures, the trend figures."""
    rows = report["rows"]
    units = report.get("units", {})
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>fricq batch</title>"
             f"<style>{_STYLE}</style><script>{_SCRIPT}</script></head><body>",
             "<h1>fricq batch report</h1>",
             f"<p>{report['n_logs']} logs, {report['n_failed_logs']} not processed, "
             f"{report['n_failed_gates']} gate failures, exit code {report['exit_code']}.</p>",
             "<table><tr><th>log</th><th>status</th>"
             + "".join(f"<th>{html.escape(with_unit(f, units.get(f, '')))}</th>"
                       for f in fields) + "</tr>"]
    for r in rows:
        cells = []
        for f in fields:
            v = r.get(f)
            lo, hi = r.get(f"{f}.lo"), r.get(f"{f}.hi")
            text = "" if v is None else f"{v:.4g}" + (f" [{lo:.4g}, {hi:.4g}]" if lo is not None
                                                      else "")
            cells.append(f"<td>{text}</td>")
        status = html.escape(r["status"] + (f": {r['error']}" if r.get("error") else ""))
        parts.append(f"<tr class='{'ok' if r['status'] == 'ok' else 'failed'}'><td class='l'>"
                     f"{html.escape(Path(r['log']).name)}</td><td class='l'>{status}</td>"
                     + "".join(cells) + "</tr>")
    parts.append("</table>")
    for r in rows:
        figs = [Path(p) for p in r.get("figures", []) if Path(p).exists()]
        if figs:
            parts.append(f"<h2>{html.escape(Path(r['log']).name)}</h2>")
            parts.extend(_img(p) for p in figs)
    if trend_figures:
        parts.append("<h2>Trends</h2>")
        parts.extend(_img(p) for p in trend_figures if p.exists())
    parts.append("</body></html>")
    return "\n".join(parts)
