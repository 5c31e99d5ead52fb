"""The rig's targets at true scale on A4 pages, with a 100 mm scale bar to check the print (``pdm-sim rig sheet``).

Markers come from ``cv2.aruco.generateImageMarker`` (:func:`pdm.vision.detect.marker_image`), drawn by matplotlib
into a figure of A4's exact size (210 x 297 mm) with axes in millimetres, so that 1 mm on the page is 1 mm of the
rig (print at 100 %, "actual size"). Each marker is labelled with its ID and where it goes.
"""

from __future__ import annotations

import io
import textwrap

import numpy as np

from ..core.errors import UsageError
from ..vision.detect import marker_image
from ..vision.rig import Rig

__all__ = ["rig_sheet"]

A4 = (210.0, 297.0)  # mm
EDGE = 12.0  # mm of page border
GAP = 5.0  # mm between items in a row (rows leave room for the label)


def _items(rig: Rig):
    for m in rig.markers:
        x, y = (v * 1e3 for v in m.center)
        yield m.id, m.size * 1e3, 0.25, f"platform {m.id}: centre ({x:.0f}, {y:.0f}) mm, top edge down the slope"
    for t in rig.targets:
        if t.rider:
            label = f"target {t.id}: {t.wheel} wheel, {t.face} rider card; right edge towards the big wheel"
        else:
            label = f"target {t.id}: {t.wheel} wheel, {t.face} face, centred on the axle"
        yield t.id, t.size * 1e3, t.margin, label


def _layout(rig: Rig):
    """Pages of (x, y, side, id, margin, label) in mm, rows filled left to right, top to bottom."""
    pages, page, x, y, row_h = [], [], EDGE, A4[1] - EDGE, 0.0
    for mid, size, margin, label in _items(rig):
        side = size * (1 + 2 * margin)
        if side > A4[0] - 2 * EDGE or side > A4[1] - 2 * EDGE - 30:
            raise UsageError(f"rig sheet: marker {mid}: {size:.0f} mm does not fit on A4; print it separately")
        if x + side > A4[0] - EDGE:
            x, y, row_h = EDGE, y - row_h - 9.0, 0.0
        if y - side < EDGE + 25:  # leave the bottom for the scale bar
            pages.append(page)
            page, x, y, row_h = [], EDGE, A4[1] - EDGE, 0.0
        page.append((x, y - side, side, mid, margin, label))
        x += side + GAP
        row_h = max(row_h, side)
    pages.append(page)
    return pages


def rig_sheet(rig: Rig, fmt: str) -> bytes:
    """PDF (every page) or PNG (one page at 300 dpi; more pages -> UsageError) of the rig's targets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    pages = _layout(rig)
    if fmt == "png" and len(pages) > 1:
        raise UsageError(f"rig sheet: the targets need {len(pages)} A4 pages: write a .pdf")
    figs = []
    for k, page in enumerate(pages):
        fig = plt.figure(figsize=(A4[0] / 25.4, A4[1] / 25.4))
        ax = fig.add_axes((0, 0, 1, 1))
        ax.set_xlim(0, A4[0])
        ax.set_ylim(0, A4[1])
        ax.set_aspect("equal")
        ax.axis("off")
        for x, y, side, mid, margin, label in page:
            img = marker_image(rig.dictionary, mid, 600, margin)
            ax.imshow(img, cmap="gray", vmin=0, vmax=255, extent=(x, x + side, y, y + side), interpolation="nearest")
            ax.add_patch(plt.Rectangle((x, y), side, side, fill=False, lw=0.3, ls=":", color="0.6"))
            # wrapped to the item's width (5.5 pt: about 1 mm a character), at most two lines in the row gap
            ax.text(x, y - 2.5, textwrap.fill(label, max(20, int(side / 1.05))), fontsize=5.5, va="top")
        # scale bar: 100 mm, ticks every 10 mm
        ax.plot([EDGE, EDGE + 100], [EDGE + 8, EDGE + 8], color="k", lw=1.2)
        for t in np.arange(0, 101, 10):
            ax.plot([EDGE + t, EDGE + t], [EDGE + 8, EDGE + (11 if t % 50 == 0 else 9.5)], color="k", lw=0.8)
        ax.text(
            EDGE,
            EDGE + 3,
            f"100 mm: check with a ruler (print at 100 %). {rig.dictionary}. Page {k + 1} of {len(pages)}. "
            f"Source: {rig.source}",
            fontsize=6,
        )
        figs.append(fig)
    buf = io.BytesIO()
    if fmt == "pdf":
        with PdfPages(buf) as pdf:
            for f in figs:
                pdf.savefig(f)
    else:
        figs[0].savefig(buf, format="png", dpi=300)
    for f in figs:
        plt.close(f)
    return buf.getvalue()
