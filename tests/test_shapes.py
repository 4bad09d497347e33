"""Shapes: core polygons, exact area, outline, continuity in P (shared/MODEL.md, Shapes)."""

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon

from microdomains import shapes

P_VALUES = [0.0, 0.1, 0.5, 0.9, 1.0, 1.1, 1.5, 1.9, 2.0]


def exact_shape(P, length, width, quad_segs=512):
    v, r = shapes.core(P, length, width)
    g = Point(v[0]) if len(v) == 1 else LineString(v) if len(v) == 2 else Polygon(v)
    return g.buffer(r, quad_segs=quad_segs) if r > 0 else g


def test_core_hand_values():
    v, r = shapes.core(0.0, 3.0, 1.0)
    assert r == 0.0
    np.testing.assert_array_equal(v, [[1.5, -0.5], [1.5, 0.5], [-1.5, 0.5], [-1.5, -0.5]])
    v, r = shapes.core(1.0, 3.0, 1.0)
    assert r == 0.5 and np.allclose(v, [[1.0, 0.0], [-1.0, 0.0]])
    v, r = shapes.core(2.0, 3.0, 1.0)
    assert r == 0.0
    np.testing.assert_allclose(v, [[1.5, 0], [1.0, 0.5], [-1.0, 0.5], [-1.5, 0],
                                   [-1.0, -0.5], [1.0, -0.5]])


def test_core_degenerate_newborn_aspect_one():
    v, r = shapes.core(1.0, 1.0, 1.0)  # zero-length segment: a disk
    assert v.shape == (1, 2) and r == 0.5
    v, r = shapes.core(1.5, 1.0, 1.0)  # hexagon whose flats vanish: a rhombus
    assert v.shape == (4, 2)
    assert len(np.unique(v, axis=0)) == 4


@pytest.mark.parametrize("P", P_VALUES)
def test_area_and_bounding_box_match_shapely(P):
    rng = np.random.default_rng(3)
    w = 0.9
    for length in np.concatenate([[w], rng.uniform(w, 4 * w, 5)]):
        g = exact_shape(P, length, w)
        # 512 segments per quarter circle: area error ~ r^2 * 1e-5
        assert shapes.area(P, length, w) == pytest.approx(g.area, rel=1e-5)
        x0, y0, x1, y1 = g.bounds
        assert (x1 - x0, y1 - y0) == pytest.approx((length, w), abs=1e-12)
        o = shapes.outline(P, length, w, n_arc=64)
        assert np.allclose(o[0], o[-1])
        assert Polygon(o).is_valid
        assert Polygon(o).area == pytest.approx(shapes.area(P, length, w), rel=1e-3)
        assert np.ptp(o[:, 0]) == pytest.approx(length) and np.ptp(o[:, 1]) == pytest.approx(w)


def test_area_hand_values():
    assert shapes.area(0.0, 3.0, 1.0) == pytest.approx(3.0)
    assert shapes.area(1.0, 3.0, 1.0) == pytest.approx(2.0 + math.pi / 4)
    assert shapes.area(2.0, 3.0, 1.0) == pytest.approx(3.0 - 0.5)  # two corner pairs cut
    assert shapes.area(1.0, 1.0, 1.0) == pytest.approx(math.pi / 4)


@pytest.mark.parametrize("eps", [1e-9, -1e-9])
def test_shape_continuous_at_P1(eps):
    w, length = 0.8, 2.5
    rod = exact_shape(1.0, length, w)
    near = exact_shape(1.0 + eps, length, w)
    assert shapely.hausdorff_distance(rod, near) < 1e-8 * w
    assert shapes.area(1.0 + eps, length, w) == pytest.approx(shapes.area(1.0, length, w),
                                                             rel=1e-8)


@pytest.mark.parametrize(
    ("args", "match"),
    [((-0.1, 2.0, 1.0), "outside"), ((2.1, 2.0, 1.0), "outside"), ((1.0, 2.0, 0.0), "width"),
     ((1.0, -1.0, 1.0), "length"), ((1.0, 0.5, 1.0), "length"), ((math.nan, 2.0, 1.0), "finite"),
     ((1.0, math.inf, 1.0), "finite")],
)
def test_bad_input_raises(args, match):
    for f in (shapes.core, shapes.area, shapes.outline):
        with pytest.raises(ValueError, match=match):
            f(*args)
