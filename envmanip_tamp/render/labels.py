"""Placing text labels on a map where they cover the least of what is drawn.

Each label goes to one of a few candidate boxes around its anchor (right, left, above,
below, the diagonals; then two farther rings), chosen by a score that penalises, most
first: leaving the view, covering labels already placed, covering objects, covering
paths, and distance from the anchor. Far placements get a thin leader line to the
anchor. Greedy, in the order the labels are given.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from matplotlib.axes import Axes

Box2 = tuple[float, float, float, float]
"""An axis-aligned box ``(xmin, ymin, xmax, ymax)`` in data units (m)."""

RING_GAPS = (0.04, 0.25, 0.55)
"""Distances (m) between an anchor and the candidate label boxes of each ring."""
WEIGHTS = MappingProxyType({"outside": 1000.0, "labels": 60.0, "objects": 10.0, "paths": 4.0, "ring": 0.02})
"""Score per m^2 covered (per ring for ``ring``); the lowest score wins."""
PAD = 0.25
"""Padding of the label's white box, in font sizes."""
LABEL_ZORDER = 9
"""Drawing order of labels: above objects and paths."""


@dataclass(frozen=True, slots=True)
class Label:
    """A label to place: its text, the box (m) it labels and its colours (edge, text)."""

    text: str
    anchor: Box2
    edge: str | tuple[float, float, float]
    text_colour: str | tuple[float, float, float] = "#202020"


@dataclass(slots=True)
class LabelLayout:
    """What is drawn (boxes in m) that labels should not cover, and the labels to place."""

    objects: list[Box2] = field(default_factory=list)
    paths: list[Box2] = field(default_factory=list)
    labels: list[Label] = field(default_factory=list)


def overlap(a: Box2, b: Box2) -> float:
    """Area (m^2) two boxes share."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return w * h if w > 0 and h > 0 else 0.0


def _covered(box: Box2, boxes: np.ndarray) -> float:
    """Total area of ``box`` covered by each of (N, 4) ``boxes``, summed."""
    if not len(boxes):
        return 0.0
    w = np.minimum(box[2], boxes[:, 2]) - np.maximum(box[0], boxes[:, 0])
    h = np.minimum(box[3], boxes[:, 3]) - np.maximum(box[1], boxes[:, 1])
    return float(np.sum(np.clip(w, 0.0, None) * np.clip(h, 0.0, None)))


def _text_size(ax: Axes, text: str, fontsize: float) -> tuple[float, float]:
    """Width and height (m) a label takes on the axes, its padded box included."""
    fig = ax.get_figure()
    ax.apply_aspect()
    artist = ax.text(0.0, 0.0, text, fontsize=fontsize, linespacing=1.1)
    renderer = fig.canvas.get_renderer() if hasattr(fig.canvas, "get_renderer") else None
    extent = artist.get_window_extent(renderer=renderer)
    artist.remove()
    pad_px = 2.0 * PAD * fontsize / 72.0 * fig.dpi
    inv = ax.transData.inverted()
    (x0, y0), (x1, y1) = inv.transform([[0.0, 0.0], [extent.width + pad_px, extent.height + pad_px]])
    return abs(x1 - x0), abs(y1 - y0)


def _candidates(anchor: Box2, w: float, h: float) -> list[tuple[Box2, int]]:
    """Label boxes around ``anchor``, nearest ring first, each with its ring number."""
    xmin, ymin, xmax, ymax = anchor
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    out = []
    for ring, gap in enumerate(RING_GAPS):
        d = gap * 0.7
        corners = [
            (xmax + gap, cy - h / 2),  # right
            (xmin - gap - w, cy - h / 2),  # left
            (cx - w / 2, ymax + gap),  # above
            (cx - w / 2, ymin - gap - h),  # below
            (xmax + d, ymax + d),
            (xmin - d - w, ymax + d),
            (xmax + d, ymin - d - h),
            (xmin - d - w, ymin - d - h),
        ]
        out.extend(((x, y, x + w, y + h), ring) for x, y in corners)
    return out


def place_labels(ax: Axes, layout: LabelLayout, view: Box2, *, fontsize: float) -> None:
    """Draw each label of ``layout`` where it covers the least (see the module docstring).

    Args:
        ax: the axes, with their final limits and size.
        layout: the labels and what they should avoid.
        view: the visible region (m); labels stay inside it where they can.
        fontsize: points.
    """
    objects = np.array(layout.objects, dtype=float).reshape(-1, 4)
    paths = np.array(layout.paths, dtype=float).reshape(-1, 4)
    placed: list[Box2] = []
    for label in layout.labels:
        w, h = _text_size(ax, label.text, fontsize)
        taken = np.array(placed, dtype=float).reshape(-1, 4)
        best: tuple[float, Box2, int] | None = None
        for rank, (box, ring) in enumerate(_candidates(label.anchor, w, h)):
            score = (
                WEIGHTS["outside"] * (w * h - overlap(box, view))
                + WEIGHTS["labels"] * _covered(box, taken)
                + WEIGHTS["objects"] * _covered(box, objects)
                + WEIGHTS["paths"] * _covered(box, paths)
                + WEIGHTS["ring"] * ring
                + 1e-4 * rank
            )
            if best is None or score < best[0]:
                best = (score, box, ring)
        assert best is not None  # there is always a candidate
        _, box, ring = best
        placed.append(box)
        cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
        if ring > 0:
            ax_, ay_ = (label.anchor[0] + label.anchor[2]) / 2, (label.anchor[1] + label.anchor[3]) / 2
            tx, ty = min(max(ax_, box[0]), box[2]), min(max(ay_, box[1]), box[3])
            ax.plot([tx, ax_], [ty, ay_], color=label.edge, lw=0.5, alpha=0.7, zorder=LABEL_ZORDER - 1)
        ax.text(
            cx,
            cy,
            label.text,
            fontsize=fontsize,
            ha="center",
            va="center",
            multialignment="center",
            linespacing=1.1,
            color=label.text_colour,
            zorder=LABEL_ZORDER,
            bbox={"boxstyle": f"round,pad={PAD}", "fc": "white", "ec": label.edge, "lw": 0.5, "alpha": 0.88},
        )
