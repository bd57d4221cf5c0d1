"""Where each 3D label sits beside its point so that no two labels cover each other (issue 10).

viser draws a 3D label as a billboard of constant size on screen: 12 CSS px per em at
``font_screen_scale`` 1 whatever the camera (viser 1.1, ``client/src/label/LabelRenderer.tsx``),
in a padded box (0.2 of a line) whose ``anchor`` corner or edge sits at the label's point
(``labelLayout.ts``).  A fixed anchor cannot keep labels apart: frames {3} and {4} of the UR5 are
10 cm apart and meet on screen from most directions.  So the server lays them out for each tab's
own camera: it projects every label's point, estimates its box from the text, and gives each label
in turn the first of the nine anchors whose box overlaps no box placed before it (the one it has
first, so a label moves only when it must), else the anchor with the least overlap.

Pure functions of (labels, camera); ``Session.layout_labels`` calls :func:`place_labels` once the
arm and the camera have been still for a moment (``app.server.App.labels_due``) and sends the
anchors that changed.

>>> cam = ScreenCamera(rotation=np.eye(3), position=(0.0, 0.0, -2.0), fov=1.0, width=800, height=600)
>>> spots = [LabelSpot("{3}", (0.0, 0.0, 0.0)), LabelSpot("{4}", (0.0, 0.0, 0.0))]
>>> place_labels(spots, cam)          # the same point: the second label goes to another side
['bottom-left', 'bottom-right']
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["ANCHORS", "EM_PX", "LabelSpot", "ScreenCamera", "anchor_box", "overlap", "place_labels", "text_size"]

EM_PX = 12.0
"""CSS pixels per em of a screen-sized viser label at ``font_screen_scale`` 1."""

LINE_EM = 1.17
"""Line height in em (ascent + descent of the sans-serif fonts Chromium uses: 1.15 to 1.17)."""

PADDING = 0.2
"""viser's background padding, as a fraction of the line height (``BACKGROUND_PADDING_FRACTION``)."""

GAP_PX = 4.0
"""Room kept between two labels' boxes (CSS px), so that touching boxes count as overlapping."""

ANCHORS = ("bottom-left", "bottom-right", "top-left", "top-right", "center-left", "center-right",
           "bottom-center", "top-center", "center-center")
"""viser's anchors, in the order they are tried after the label's own."""

_NARROW = set(" .,:;'|!ilIjft()[]{}·")
_WIDE = set("mwMW%@")
_SUBSCRIPTS = set("₀₁₂₃₄₅₆₇₈₉ₐₑₒₓₔₕₖₗₘₙₚₛₜ")


@dataclass(frozen=True)
class LabelSpot:
    """One label: its text, its point in world coordinates (3,), its current anchor, its font scale."""

    text: str
    point: tuple[float, float, float]
    anchor: str = "bottom-left"
    font_scale: float = 1.0


@dataclass(frozen=True)
class ScreenCamera:
    """A tab's camera as viser reports it (``client.camera``): ``rotation`` (3, 3) camera-to-world
    (of its ``wxyz``: ``app.scene.quat_matrix``) and ``position`` in world coordinates, with OpenCV
    axes (x right, y down, z forward), vertical ``fov`` in radians, canvas ``width`` x ``height`` in
    CSS pixels."""

    rotation: np.ndarray
    position: tuple[float, float, float]
    fov: float
    width: float
    height: float

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (n, 2) (x right, y down, from the canvas' top-left) and depth (n,) of
        world points (n, 3); a point behind the camera has depth <= 0.

        >>> cam = ScreenCamera(np.eye(3), (0.0, 0.0, -1.0), math.pi / 2, 200, 100)
        >>> uv, depth = cam.project([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0]])
        >>> uv.round(1).tolist(), depth.tolist()
        ([[100.0, 50.0], [125.0, 75.0]], [1.0, 1.0])
        """
        R = np.asarray(self.rotation, dtype=float)
        p = (np.asarray(points, dtype=float).reshape(-1, 3) - np.asarray(self.position, dtype=float)) @ R
        depth = p[:, 2]
        f = 0.5 * self.height / math.tan(0.5 * self.fov)
        z = np.where(depth > 1e-9, depth, 1e-9)
        uv = np.stack([0.5 * self.width + f * p[:, 0] / z, 0.5 * self.height + f * p[:, 1] / z], axis=1)
        return uv, depth


def text_size(text: str, font_scale: float = 1.0) -> tuple[float, float]:
    """(width, height) in CSS px of a label's padded box, estimated from its characters (a little
    generous: a label is measured by the browser's own font, which the server cannot see).

    >>> w, h = text_size("{1}")
    >>> 15 < w < 25 and 16 < h < 18
    True
    """
    em = EM_PX * font_scale
    lines = text.split("\n")
    width = max(sum(_char_em(c) for c in line) for line in lines) * em
    line = LINE_EM * em
    pad = PADDING * line
    return width + pad, line * len(lines) + pad


def anchor_box(anchor: str, point: tuple[float, float], size: tuple[float, float]) -> tuple[float, float, float, float]:
    """The box (x0, y0, x1, y1), y down, of a label of ``size`` whose ``anchor`` sits at ``point``
    (viser's ``layoutLabel``: "bottom-left" puts the box's bottom-left corner at the point).

    >>> anchor_box("bottom-left", (100.0, 50.0), (20.0, 10.0))
    (100.0, 40.0, 120.0, 50.0)
    >>> anchor_box("center-center", (100.0, 50.0), (20.0, 10.0))
    (90.0, 45.0, 110.0, 55.0)
    """
    vertical, _, horizontal = anchor.partition("-")
    (x, y), (w, h) = point, size
    x0 = x if horizontal == "left" else x - w if horizontal == "right" else x - w / 2
    y0 = y - h if vertical == "bottom" else y if vertical == "top" else y - h / 2
    return (x0, y0, x0 + w, y0 + h)


def overlap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> float:
    """The area two boxes share (0 when apart).

    >>> overlap((0, 0, 10, 10), (5, 5, 20, 20)), overlap((0, 0, 10, 10), (10, 0, 20, 10))
    (25, 0)
    """
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return w * h if w > 0 and h > 0 else 0


def place_labels(spots: Sequence[LabelSpot], camera: ScreenCamera, *, passes: int = 4) -> list[str]:
    """An anchor for each label (the order given is the order of precedence: an earlier label keeps
    its place when two contend); a label behind the camera keeps its anchor.

    First each label in turn takes the first anchor (its own, then :data:`ANCHORS`) whose box, grown
    by :data:`GAP_PX`, overlaps none of the boxes placed before it, failing that the anchor with the
    least overlap.  Then, while some boxes still overlap (at most ``passes`` rounds), each label
    that overlaps another moves to the anchor with the least overlap with all the others.  Labels
    still overlapping in a group of two or three try every combination of their anchors.  The
    centred anchor is tried last: it covers the label's own point.
    """
    if not spots:
        return []
    uv, depth = camera.project([s.point for s in spots])
    active = [k for k in range(len(spots)) if depth[k] > 0.0]
    sizes = {k: _grown(text_size(spots[k].text, spots[k].font_scale)) for k in active}
    points = {k: (float(uv[k][0]), float(uv[k][1])) for k in active}
    order = {k: (spots[k].anchor, *[a for a in ANCHORS if a != spots[k].anchor]) for k in active}
    anchors = [s.anchor for s in spots]
    boxes: dict[int, tuple[float, float, float, float]] = {}

    def best(k: int, others) -> str:
        choice, least = anchors[k], math.inf
        for anchor in order[k]:
            box = anchor_box(anchor, points[k], sizes[k])
            cost = sum(overlap(box, boxes[j]) for j in others)
            if cost < least:
                choice, least = anchor, cost
                if cost == 0:
                    break
        return choice

    for k in active:
        anchors[k] = best(k, list(boxes))
        boxes[k] = anchor_box(anchors[k], points[k], sizes[k])
    for _ in range(passes):
        moved = False
        for k in active:
            others = [j for j in active if j != k]
            if not any(overlap(boxes[k], boxes[j]) for j in others):
                continue
            anchor = best(k, others)
            if anchor != anchors[k]:
                anchors[k], boxes[k], moved = anchor, anchor_box(anchor, points[k], sizes[k]), True
        if not moved:
            break
    for group in _overlapping_groups(active, boxes):
        if len(group) > 3:
            continue  # 9^4 tries and more: left as the rounds above put them
        fixed = [j for j in active if j not in group]
        tries = itertools.product(*[order[k] for k in group])
        least, choice = math.inf, None
        for combo in tries:
            bs = [anchor_box(a, points[k], sizes[k]) for k, a in zip(group, combo)]
            cost = sum(overlap(a, b) for a, b in itertools.combinations(bs, 2)) \
                + sum(overlap(b, boxes[j]) for b in bs for j in fixed)
            if cost < least:
                least, choice = cost, combo
                if cost == 0:
                    break
        for k, a in zip(group, choice):
            anchors[k], boxes[k] = a, anchor_box(a, points[k], sizes[k])
    return anchors


def _overlapping_groups(active, boxes) -> list[list[int]]:
    """The labels whose boxes overlap, in groups that overlap among themselves (connected)."""
    neighbours = {k: [j for j in active if j != k and overlap(boxes[k], boxes[j]) > 0] for k in active}
    seen, groups = set(), []
    for k in active:
        if k in seen or not neighbours[k]:
            continue
        group, todo = [], [k]
        seen.add(k)
        while todo:
            i = todo.pop()
            group.append(i)
            for j in neighbours[i]:
                if j not in seen:
                    seen.add(j)
                    todo.append(j)
        groups.append(sorted(group))
    return groups


def _grown(size: tuple[float, float]) -> tuple[float, float]:
    return size[0] + GAP_PX, size[1] + GAP_PX


def _char_em(c: str) -> float:
    """A character's advance in em, a little above Liberation Sans' and DejaVu Sans' (digits 0.56 / 0.64)."""
    if c in _SUBSCRIPTS:
        return 0.42
    if c in _NARROW:
        return 0.3
    if c in _WIDE:
        return 0.86
    return 0.62

