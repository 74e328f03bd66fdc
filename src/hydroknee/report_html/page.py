"""The HTML of a report page: the inlined plotting library, Markdown tables, figures as
plain JSON.

A figure is a dict ``{"name", "title", "data": [trace, ...], "layout": {...}}`` in
plotly.js's own format, built as plain dicts and lists (no validation layer: the page
is cheap to build). Numeric arrays are stored as plotly.js typed arrays (base64 of
little-endian float32, ``{"dtype": "f4", "bdata": ...}``), about 5.3 bytes per number.
"""

from __future__ import annotations

import base64
import html
import importlib.util
import json
import math
import re
from functools import lru_cache
from pathlib import Path

import numpy as np

#: Colours of the controllers (matplotlib's tab10, as in the static figures).
TAB = {"tab:blue": "#1f77b4", "tab:orange": "#ff7f0e", "tab:green": "#2ca02c",
       "tab:red": "#d62728", "tab:purple": "#9467bd", "tab:brown": "#8c564b",
       "tab:pink": "#e377c2", "tab:gray": "#7f7f7f", "tab:olive": "#bcbd22",
       "tab:cyan": "#17becf", "black": "#000000", "k": "#000000"}


def plotly_js_path() -> Path:
    """The minified plotly.js bundle shipped by the ``plotly`` package (found without
    importing the package)."""
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError("the HTML report needs the plotly package "
                                  "(pip install 'plotly>=7,<8')")
    return Path(spec.submodule_search_locations[0]) / "package_data" / "plotly.min.js"


@lru_cache(maxsize=1)
def plotly_js() -> str:
    """The plotly.js bundle's text, read once per process."""
    return plotly_js_path().read_text(encoding="utf-8")


def arr(values) -> dict | list:
    """A numeric array for a trace: a float32 typed array; a list with ``None`` gaps
    when it holds non-finite values or ``None``."""
    a = np.asarray([np.nan if v is None else v for v in values], dtype=float) \
        if isinstance(values, (list, tuple)) else np.asarray(values, dtype=float)
    if not np.all(np.isfinite(a)):
        return [float(v) if math.isfinite(v) else None for v in a.tolist()]
    return {"dtype": "f4", "bdata": base64.b64encode(a.astype("<f4").tobytes()).decode()}


def colour(name: str) -> str:
    """The hex colour of a matplotlib colour name (:data:`TAB`); other names as given."""
    return TAB.get(name, name)


_IMAGE_LINE = re.compile(r"^\s*!\[[^\]]*\]\([^)]*\)\s*$")


@lru_cache(maxsize=1)
def _markdown():
    """The Markdown renderer (CommonMark and tables, raw HTML off)."""
    from markdown_it import MarkdownIt

    return MarkdownIt("commonmark", {"html": False}).enable("table")


def markdown_html(text: str) -> str:
    """``report.md`` as HTML: its headings, tables, lists and code; the lines that embed
    a PNG figure are left out (the page draws each figure interactively)."""
    lines = [ln for ln in text.splitlines() if not _IMAGE_LINE.match(ln)]
    return _markdown().render("\n".join(lines) + "\n")


def _script_json(obj) -> str:
    """JSON safe inside a <script> element."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0 auto;max-width:1200px;
padding:0 1.2em 3em;color:#222;line-height:1.45}
h1{font-size:1.6em;margin-top:1em}h2{font-size:1.25em;margin-top:1.6em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:.6em 0;font-size:.86em;display:block;overflow-x:auto}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:left;vertical-align:top}
th{background:#f3f3f3}tr:nth-child(even) td{background:#fafafa}
code{background:#f3f3f3;padding:0 .2em;border-radius:3px;font-size:.92em}
pre{background:#f6f6f6;padding:.7em;overflow:auto;font-size:.82em;max-height:40em}
details{margin:.6em 0}summary{cursor:pointer;font-weight:600}
.hk-plot{width:100%;margin:.4em 0 1.2em}.hk-figure h3{font-size:1.02em;margin:.9em 0 .1em}
.hk-note{color:#555;font-size:.9em}
"""


def render(title: str, intro: str, sections: list[tuple[str, str]], figures: list[dict],
           appendices: list[tuple[str, str]]) -> str:
    """The page's HTML.

    Parameters
    ----------
    title : str
        The page's heading.
    intro : str
        HTML under the heading.
    sections : list of (heading, html)
        The report's text and tables (``report.md`` rendered), before the figures.
    figures : list of dict
        ``{"name", "title", "note", "data", "layout", "height"}``; each is drawn in a
        ``<div class="hk-plot" data-name=NAME data-traces=N>``.
    appendices : list of (summary, text)
        Collapsed ``<details>`` with preformatted text (the scenario, the provenance).
    """
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{html.escape(title)}</title><style>{_CSS}</style>",
             f"<script>{plotly_js()}</script>", "</head><body>",
             f"<h1>{html.escape(title)}</h1>", intro]
    for heading, body in sections:
        if heading:
            parts.append(f"<h2>{html.escape(heading)}</h2>")
        parts.append(body)
    if figures:
        parts.append('<h2 id="figures">Interactive figures</h2><p class="hk-note">Drag to '
                     "zoom, double-click to reset, click a legend entry to hide or show "
                     "its trace. Long series are drawn through their envelope (each "
                     "bucket's smallest and largest sample), so no peak is lost.</p>")
    specs = []
    for i, fig in enumerate(figures):
        pid = f"plot-{i}"
        note = f'<p class="hk-note">{fig["note"]}</p>' if fig.get("note") else ""
        parts.append(f'<div class="hk-figure"><h3>{html.escape(fig["title"])}</h3>{note}'
                     f'<div class="hk-plot" id="{pid}" data-name="{html.escape(fig["name"])}" '
                     f'data-traces="{len(fig["data"])}" '
                     f'style="height:{int(fig.get("height", 420))}px"></div></div>')
        layout = {"margin": {"l": 70, "r": 20, "t": 30, "b": 50}, "hovermode": "closest",
                  "legend": {"orientation": "h", "y": -0.18}, **fig["layout"]}
        specs.append({"id": pid, "data": fig["data"], "layout": layout})
    for heading, text in appendices:
        parts.append(f"<details><summary>{html.escape(heading)}</summary>"
                     f"<pre>{html.escape(text)}</pre></details>")
    parts.append("<script>const HK_FIGURES=" + _script_json(specs) + ";\n"
                 "for(const f of HK_FIGURES){Plotly.newPlot(f.id,f.data,f.layout,"
                 "{responsive:true,displaylogo:false});}</script>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


__all__ = ["plotly_js", "plotly_js_path", "arr", "colour", "markdown_html", "render", "TAB"]
