"""The fence core (autopilot/guidance/fence.py): zones, inclusion/exclusion, distances, in NED metres."""

import math

import pytest

from autopilot.guidance.fence import (Fence, Zone, point_in_polygon, polygon_signed_distance, segment_distance,
                                      self_intersection)

SQUARE = ((0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0))       # 100 m square, NE of home
L_SHAPE = ((0.0, 0.0), (60.0, 0.0), (60.0, 20.0), (20.0, 20.0), (20.0, 60.0), (0.0, 60.0))   # concave


def test_segment_distance():
    assert segment_distance((5.0, 3.0), (0.0, 0.0), (10.0, 0.0)) == 3.0       # beside the segment
    assert segment_distance((13.0, 4.0), (0.0, 0.0), (10.0, 0.0)) == 5.0      # beyond an end: to the end
    assert segment_distance((1.0, 1.0), (2.0, 2.0), (2.0, 2.0)) == pytest.approx(math.sqrt(2.0))   # degenerate


@pytest.mark.parametrize("p, inside", [((50.0, 50.0), True), ((0.5, 99.5), True), ((-0.5, 50.0), False),
                                       ((100.5, 50.0), False), ((50.0, 150.0), False)])
def test_point_in_square(p, inside):
    assert point_in_polygon(p, SQUARE) is inside


def test_signed_distance_around_the_boundary():
    assert polygon_signed_distance((50.0, 50.0), SQUARE) == 50.0
    assert polygon_signed_distance((10.0, 50.0), SQUARE) == 10.0
    assert polygon_signed_distance((-3.0, 50.0), SQUARE) == -3.0
    assert polygon_signed_distance((-3.0, -4.0), SQUARE) == -5.0             # outside a corner: to the corner
    assert polygon_signed_distance((0.0, 50.0), SQUARE) == 0.0                # on an edge: 0 (inside)
    assert polygon_signed_distance((100.0, 100.0), SQUARE) == 0.0             # on a vertex


def test_concave_polygon():
    assert point_in_polygon((10.0, 10.0), L_SHAPE) and point_in_polygon((50.0, 10.0), L_SHAPE)
    assert not point_in_polygon((40.0, 40.0), L_SHAPE)                        # in the notch
    assert polygon_signed_distance((40.0, 40.0), L_SHAPE) == -20.0            # to the inner edges
    assert polygon_signed_distance((30.0, 10.0), L_SHAPE) == 10.0


def test_self_intersection():
    assert self_intersection(SQUARE) is None and self_intersection(L_SHAPE) is None
    bowtie = ((0.0, 0.0), (10.0, 10.0), (10.0, 0.0), (0.0, 10.0))
    assert self_intersection(bowtie) == (0, 2)                                # edges 0-1 and 2-3 cross
    touching = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (5.0, 0.0), (0.0, 10.0))  # vertex 3 on edge 0
    assert self_intersection(touching) is not None
    assert self_intersection(((0.0, 0.0), (10.0, 0.0), (0.0, 10.0))) is None  # a triangle


def test_inclusion_and_exclusion_zones_as_ardupilot():
    """Inside every inclusion zone and outside every exclusion zone."""
    fence = Fence((Zone(True, SQUARE, first_seq=0), Zone(False, centre=(50.0, 50.0), radius_m=10.0, first_seq=4),
                   Zone(True, centre=(0.0, 0.0), radius_m=120.0, first_seq=5)))
    assert fence.contains(20.0, 20.0) and fence.clearance_m(20.0, 20.0) == 20.0
    assert not fence.contains(50.0, 55.0)                                     # inside the exclusion circle
    assert fence.clearance_m(50.0, 55.0) == -5.0
    assert fence.breach(50.0, 55.0) == "fence breach: 5.0 m inside the exclusion circle of fence item 4"
    assert fence.clearance_m(50.0, 62.0) == pytest.approx(2.0)                 # 2 m outside the exclusion circle
    assert fence.breach(-2.0, 50.0) == "fence breach: 2.0 m outside the inclusion polygon of fence item 0"
    # inside the square, but beyond the 120 m circle: every inclusion zone must hold
    assert fence.clearance_m(99.0, 99.0) == pytest.approx(120.0 - math.hypot(99.0, 99.0))
    assert fence.breach(99.0, 99.0).endswith("outside the inclusion circle of fence item 5")
    assert fence.breach(50.0, 40.0) is None and fence.breach(50.0, 60.0) is None   # on the circle: inside


def test_exclusion_polygon_and_empty_fence():
    fence = Fence((Zone(False, SQUARE, first_seq=2),))
    assert fence.clearance_m(-5.0, 50.0) == 5.0 and fence.contains(-5.0, 50.0)
    assert fence.clearance_m(30.0, 50.0) == -30.0
    assert fence.breach(30.0, 50.0) == "fence breach: 30.0 m inside the exclusion polygon of fence item 2"
    empty = Fence()
    assert not empty and empty.breach(1e6, 1e6) is None and empty.clearance_m(0.0, 0.0) == math.inf


def test_first_point_closer_than_the_margin():
    fence = Fence((Zone(True, SQUARE),))
    path = [(0, 50.0, 50.0), (1, 50.0, 97.0), (2, 50.0, 101.0)]
    assert fence.first_closer(path, 0.0) == (2, 50.0, 101.0, -1.0)
    assert fence.first_closer(path, 5.0) == (1, 50.0, 97.0, pytest.approx(3.0))
    assert fence.first_closer(path[:1], 5.0) is None
