"""The 3D labels kept apart on screen (issue 10): app.label_layout on its own, then a tab's labels
as a client receives them, projected with an independent pinhole camera (scipy's rotations)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from app.label_layout import ANCHORS, LabelSpot, ScreenCamera, anchor_box, overlap, place_labels, text_size


def look_at(position, target):
    """(rotation camera-to-world with OpenCV axes: x right, y down, z forward), from scipy."""
    forward = np.subtract(target, position) / np.linalg.norm(np.subtract(target, position))
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return Rotation.from_matrix(np.stack([right, down, forward], axis=1))


def boxes(spots, anchors, camera):
    uv, _ = camera.project([s.point for s in spots])
    return [anchor_box(a, tuple(p), text_size(s.text, s.font_scale)) for s, a, p in zip(spots, anchors, uv)]


def overlapping_pairs(bs):
    return [(i, j) for i, j in itertools.combinations(range(len(bs)), 2) if overlap(bs[i], bs[j]) > 0]


# ------------------------------------------------------------------ the pieces
def test_projection_is_a_pinhole_camera():
    """A point on the optical axis lands in the centre; one at 45 deg off the axis (half a vertical
    fov of 90 deg) on the top edge; an independent look-at from scipy agrees."""
    R = look_at([2.0, 0.0, 1.0], [0.0, 0.0, 1.0])
    cam = ScreenCamera(R.as_matrix(), (2.0, 0.0, 1.0), math.pi / 2, 800, 600)
    uv, depth = cam.project([[0.0, 0.0, 1.0], [0.0, 0.0, 3.0], [0.0, 2.0, 1.0], [4.0, 0.0, 1.0]])
    assert uv[0] == pytest.approx([400, 300]) and depth[0] == pytest.approx(2.0)
    assert uv[1] == pytest.approx([400, 0])                  # 2 up at distance 2: 45 deg, the top edge
    assert uv[2][0] == pytest.approx(400 + 300) and uv[2][1] == pytest.approx(300)  # facing -x, z up: +y is right
    assert depth[3] < 0                                       # behind the camera


def test_anchor_boxes_sit_where_viser_puts_them():
    """viser's layoutLabel: "bottom-left" = the box's bottom-left corner at the point (y down on screen)."""
    for anchor in ANCHORS:
        x0, y0, x1, y1 = anchor_box(anchor, (0.0, 0.0), (10.0, 4.0))
        vertical, _, horizontal = anchor.partition("-")
        assert (x1 - x0, y1 - y0) == (10.0, 4.0)
        assert {"left": x0, "right": x1, "center": (x0 + x1) / 2}[horizontal] == 0.0
        assert {"bottom": y1, "top": y0, "center": (y0 + y1) / 2}[vertical] == 0.0


def test_text_size_grows_with_the_text_and_the_font():
    short, long_ = text_size("{1}"), text_size("d₁ = 0.08916 m · a₁ = 0")
    assert long_[0] > 5 * short[0] and long_[1] == pytest.approx(short[1])
    assert text_size("{1}", 2.0)[1] == pytest.approx(2 * short[1])
    assert text_size("a\nb")[1] > 1.8 * text_size("a")[1]


# ------------------------------------------------------------------ the layout
CAMERA = ScreenCamera(np.eye(3), (0.0, 0.0, -1.0), math.pi / 2, 1000, 800)   # 400 px per metre at z = 0


def test_labels_that_are_apart_keep_their_anchors():
    spots = [LabelSpot("{0}", (0.0, 0.0, 0.0), "bottom-left"), LabelSpot("{1}", (0.5, 0.5, 0.0), "top-right")]
    assert place_labels(spots, CAMERA) == ["bottom-left", "top-right"]


@pytest.mark.parametrize("count", [2, 3, 4])
def test_up_to_four_labels_on_one_point_take_four_corners(count):
    spots = [LabelSpot("{%d}" % i, (0.0, 0.0, 0.0)) for i in range(count)]
    anchors = place_labels(spots, CAMERA)
    assert overlapping_pairs(boxes(spots, anchors, CAMERA)) == []
    assert len(set(anchors)) == count


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(-6, 6), st.integers(-8, 8)), min_size=2, max_size=9, unique=True),
       st.lists(st.sampled_from(ANCHORS[:4]), min_size=9, max_size=9))
def test_labels_on_points_with_room_around_them_never_overlap(cells, first_anchors):
    """Points on a grid of cells a label and a half wide and two lines tall: whatever anchors the
    labels had, every one finds a place that covers no other."""
    w, h = text_size("{12}")
    spots = [LabelSpot("{%d}" % k, (1.5 * w * i / 400, 2 * h * j / 400, 0.0), first_anchors[k])
             for k, (i, j) in enumerate(cells)]
    anchors = place_labels(spots, CAMERA)
    assert overlapping_pairs(boxes(spots, anchors, CAMERA)) == []


def test_a_label_behind_the_camera_keeps_its_anchor():
    spots = [LabelSpot("{0}", (0.0, 0.0, -2.0), "top-left"), LabelSpot("{1}", (0.0, 0.0, -2.0), "top-left")]
    assert place_labels(spots, CAMERA) == ["top-left", "top-left"]


def test_laying_out_the_ur5s_labels_is_cheap(monkeypatch):
    """Guard against an accidental blow-up (every combination of anchors for many labels at once):
    20 labels in a tight cluster take a number of box comparisons quadratic in their count, counted,
    not timed (the benchmarks decide the real cost)."""
    import app.label_layout as layout

    calls = [0]

    def counted(a, b):
        calls[0] += 1
        return overlap(a, b)

    monkeypatch.setattr(layout, "overlap", counted)
    rng = np.random.default_rng(1)
    n = 20
    spots = [LabelSpot(f"d{i} = 0.0{i} m", tuple(rng.normal(0, 0.05, 3) * [1, 1, 0]), "bottom-left") for i in range(n)]
    place_labels(spots, CAMERA)
    assert 0 < calls[0] <= 100 * n * n, calls[0]
