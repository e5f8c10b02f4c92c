"""Support polygon, convex hull and signed margin."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from steadystep.core.errors import InvalidParameter
from steadystep.kinematics import convex_hull, foot_corners_world, polygon_margin, support_polygon

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_hull_of_a_square_with_inner_and_edge_points():
    pts = np.vstack([SQUARE, [[0.5, 0.5], [0.2, 0.7], [0.5, 0.0], [1.0, 0.5]]])
    hull = convex_hull(pts[::-1])
    np.testing.assert_array_equal(hull, SQUARE)
    assert signed_area(hull) == pytest.approx(1.0)


def test_degenerate_hulls():
    assert convex_hull(np.array([[1.0, 2.0], [1.0, 2.0]])).shape == (1, 2)
    np.testing.assert_array_equal(convex_hull(np.array([[0, 0], [2, 2], [1, 1]])), [[0, 0], [2, 2]])
    with pytest.raises(InvalidParameter):
        convex_hull(np.zeros((0, 2)))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=3, max_size=40))
def test_hull_contains_every_point_and_is_counter_clockwise(points):
    pts = np.array(points)
    hull = convex_hull(pts)
    if len(hull) < 3:
        return
    assert signed_area(hull) > 0
    assert {tuple(v) for v in hull.tolist()} <= {tuple(p) for p in pts.tolist()}
    for p in pts:
        assert polygon_margin(p, hull) >= -1e-12


def test_margin_inside_outside_and_on_the_boundary():
    assert polygon_margin((0.5, 0.5), SQUARE) == pytest.approx(0.5)
    assert polygon_margin((0.9, 0.5), SQUARE) == pytest.approx(0.1)
    assert polygon_margin((1.5, 0.5), SQUARE) == pytest.approx(-0.5)
    assert polygon_margin((2.0, 2.0), SQUARE) == pytest.approx(-np.sqrt(2))
    assert polygon_margin((1.0, 0.3), SQUARE) == pytest.approx(0.0)
    assert polygon_margin((0.5, 0.5), SQUARE[::-1]) == pytest.approx(0.5)  # clockwise input
    assert polygon_margin((0.0, 0.0), np.array([[1.0, 0.0]])) == pytest.approx(-1.0)
    assert polygon_margin((0.5, 1.0), np.array([[0.0, 0.0], [1.0, 0.0]])) == pytest.approx(-1.0)


def test_standing_support_polygon(biped):
    q = biped.standing_q()
    length, width = biped.foot_size
    half_span = abs(biped.hip_offset_y) + width / 2
    poly = support_polygon(biped, q)
    assert signed_area(poly) == pytest.approx(length * 2 * half_span)
    np.testing.assert_allclose(poly.min(axis=0), [-length / 2, -half_span], atol=1e-9)
    np.testing.assert_allclose(poly.max(axis=0), [length / 2, half_span], atol=1e-9)
    com = biped.com(q)
    assert polygon_margin(com[:2], poly) == pytest.approx(length / 2 - abs(com[0]), abs=1e-9)


def test_single_support_is_one_sole(biped):
    q = biped.standing_q()
    left = support_polygon(biped, q, sides=("left",))
    corners = foot_corners_world(biped, q, "left")
    assert signed_area(left) == pytest.approx(biped.foot_size[0] * biped.foot_size[1])
    assert signed_area(corners) == pytest.approx(signed_area(left))
    assert polygon_margin(biped.com(q)[:2], left) < 0  # the CoM is between the feet
    with pytest.raises(InvalidParameter):
        support_polygon(biped, q, sides=())


def test_foot_corners_follow_a_yawed_foot(biped):
    q = biped.standing_q()
    q[biped.leg_q_indices("left")[0]] = 0.5  # hip yaw turns the left foot
    corners = foot_corners_world(biped, q, "left")
    edge = corners[1] - corners[0]  # rear-right to front-right: along the foot's x axis
    assert np.arctan2(edge[1], edge[0]) == pytest.approx(0.5, abs=1e-9)
