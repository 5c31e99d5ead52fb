"""The skeleton every HTML page of the report shares: its style sheet, the head of the document, the figures
section (PNG embedded as data: URIs, nothing fetched), a table in a scrolling box, and the figures themselves,
made :data:`PAGE_PX` wide for the page (:class:`Figures`, :func:`grid`)."""

from __future__ import annotations

import base64
import html
import math

from .figures import mpl, png_bytes

__all__ = ["CSS", "GENERATOR", "PAGE_PX", "Figures", "figures_html", "grid", "page_head", "table"]

PAGE_PX = 1200  # the report's width: figures are made for it (12 in at 100 dpi)
GENERATOR = "pdm-sim report"

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #444}h2{font-size:1.25em;margin-top:2em;border-bottom:1px solid #bbb}
table{border-collapse:collapse;font-size:0.85em;margin:0.6em 0;max-width:100%}td,th{border:1px solid #ccc;
padding:2px 6px;text-align:right}th{background:#eee}figure{margin:1em 0}figcaption{font-size:0.9em;color:#444}
img{max-width:100%;height:auto}.note{color:#555;font-size:0.9em}.key{background:#f4f7ff;border-left:4px solid #36c;
padding:0.5em 1em}.warn{background:#fff6e5;border-left:4px solid #e90;padding:0.5em 1em}
.scroll{overflow-x:auto;max-width:100%}
table.summary{font-size:0.75em}table.summary td{white-space:nowrap}table.summary th{vertical-align:bottom}
"""


class Figures:
    """Figures of one report: ``items``, a list of (PNG file name, caption, PNG bytes), the names ``STEM_NAME.png``."""

    def __init__(self, stem: str):
        self.stem, self.items = stem, []

    def add(self, fig, name: str, caption: str):
        # No tight bounding box: every figure is exactly PAGE_PX wide (12 in at 100 dpi), the page's width.
        self.items.append((f"{self.stem}_{name}.png", caption, png_bytes(fig, dpi=PAGE_PX // 12, tight=False)))


def grid(n: int, ncol: int = 3, w: float = 12.0, h: float = 3.4):
    """A wrapped grid of n panels, ``ncol`` per row, sized for the 1200 px page; surplus axes removed."""
    plt = mpl()
    ncol = max(1, min(ncol, n))
    nrow = math.ceil(n / ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=(w, h * nrow), squeeze=False)
    flat = list(axs.ravel())
    for a in flat[n:]:
        a.remove()
    return fig, flat[:n]


def page_head(title: str) -> list[str]:
    """The page's first lines up to its ``<h1>``: doctype, charset, generator, viewport, title and style sheet
    (``title`` is plain text, escaped here)."""
    t = html.escape(title)
    return [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<meta name='generator' content='{GENERATOR}'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>{t}</title><style>{CSS}</style></head><body>",
        f"<h1>{t}</h1>",
    ]


def figures_html(items) -> list[str]:
    """One ``<figure>`` per (file name, caption, PNG bytes) of :attr:`Figures.items`, the PNG embedded."""
    e = html.escape
    parts = []
    for fname, caption, data in items:
        b64 = base64.b64encode(data).decode()
        parts.append(
            f"<figure><img alt='{e(caption)}' src='data:image/png;base64,{b64}'>"
            f"<figcaption>{e(caption)} (<code>{e(fname)}</code>)</figcaption></figure>"
        )
    return parts


def table(rows, header, raw_header: bool = False, cls: str = "") -> str:
    """An HTML table in a horizontally scrolling box; cells are HTML already, headers are escaped unless
    ``raw_header`` (for line breaks between a name and its unit); ``cls`` a CSS class of the table."""
    e = html.escape if not raw_header else (lambda t: t)
    head = "".join(f"<th>{e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    attr = f" class='{cls}'" if cls else ""
    return f"<div class='scroll'><table{attr}><tr style='background:#eee'>{head}</tr>{body}</table></div>"
