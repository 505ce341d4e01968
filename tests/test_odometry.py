"""Odometry: heading and distance from the counts, the cardinal heading, the lateral
offset ranged and dead-reckoned. Expected values from the geometry, computed here."""

import math

import pytest

from controllers.config import Geometry
from controllers.hal import Readings
from controllers.odometry import Odometry

GEO = Geometry()
M_PER_COUNT = 2 * math.pi * 0.016 / 240  # 16 mm wheel, 240 counts a turn


def readings(t_ms, left, right):
    return Readings(t_ms=t_ms, tof_mm={}, encoders=(left, right))


def test_the_count_difference_turns_the_mouse_and_the_mean_drives_it():
    odo = Odometry(GEO)
    odo.update(readings(10, -100, 100))
    # each wheel 100 counts on a 37 mm lever arm
    assert odo.theta == pytest.approx(100 * M_PER_COUNT / 0.037)
    assert odo.t == 0.010 and odo.travelled((0, 0)) == 0.0
    odo.update(readings(20, 400, 600))
    assert odo.travelled((-100, 100)) == pytest.approx(500 * M_PER_COUNT)
    assert odo.theta == pytest.approx(100 * M_PER_COUNT / 0.037)  # both moved 500


def test_wheels_of_calibrated_unequal_size_turn_the_mouse_on_equal_counts():
    import dataclasses

    ratio = 1.008  # the right wheel 0.8% larger; the mean radius 16 mm
    odo = Odometry(dataclasses.replace(GEO, wheel_radius_ratio=ratio))
    odo.update(readings(10, 1000, 1000))
    r_left = 2 * 0.016 / (1 + ratio)
    arc_left = 1000 * 2 * math.pi * r_left / 240
    arc_right = 1000 * 2 * math.pi * r_left * ratio / 240
    assert odo.theta == pytest.approx((arc_right - arc_left) / 0.074)
    assert odo.travelled((0, 0)) == pytest.approx((arc_left + arc_right) / 2)


def test_the_cardinal_heading_is_the_nearest_turn_of_it():
    odo = Odometry(GEO)
    odo.theta = 2 * math.pi + 0.1  # a whole turn left, and a little
    assert odo.cardinal(0) == pytest.approx(2 * math.pi)
    assert odo.cardinal(1) == pytest.approx(2 * math.pi - math.pi / 2)  # east is clockwise
    assert odo.heading_error() == pytest.approx(0.1)
    odo.trust_heading(0.25)
    assert odo.heading_error() == pytest.approx(0.075)
    odo.turned(3)
    assert odo.heading == 3


def test_the_lateral_offset_is_dead_reckoned_and_a_ranging_past_a_post_is_ignored():
    odo = Odometry(GEO)
    cell = GEO.cell_m
    lateral = odo.lateral
    lateral.range(0.030, both_walls=False)  # one wall, far off the line: a post
    assert lateral.offset_m is None
    lateral.range(0.004, both_walls=False)
    assert lateral.offset_m == pytest.approx(0.004)  # the first plausible ranging
    lateral.range(0.030, both_walls=False)  # one wall, 26 mm off the estimate: a post
    assert lateral.offset_m == pytest.approx(0.004)
    lateral.range(0.008, both_walls=False)  # close: averaged in
    assert lateral.offset_m == pytest.approx(0.006)
    lateral.range(0.020, both_walls=True)  # both walls: taken as it is
    assert lateral.offset_m == pytest.approx(0.020)
    lateral.range(0.2 * cell + 0.001, both_walls=True)  # beyond any real offset
    assert lateral.offset_m == pytest.approx(0.020)
    # heading 2 degrees left of the corridor for 100 mm: 3.5 mm further left
    odo.theta = odo.cardinal(odo.heading) + math.radians(2)
    lateral.start_straight()
    lateral.dead_reckon(0.100)
    assert lateral.offset_m == pytest.approx(0.020 + 0.1 * math.sin(math.radians(2)))
    # two cells on without a ranging, the estimate is dropped
    lateral.dead_reckon(0.100 + 2 * cell)
    assert lateral.offset_m is None


def test_a_bound_moves_the_offset_only_where_it_rules_the_offset_out():
    lateral = Odometry(GEO).lateral
    lateral.bound(None, 0.003)  # at most 3 mm left: the line itself allowed
    assert lateral.offset_m is None
    lateral.bound(None, -0.004)  # at least 4 mm right: which way, and how far at least
    assert lateral.offset_m == pytest.approx(-0.004)
    lateral.bound(-0.010, None)  # allowed: unchanged
    assert lateral.offset_m == pytest.approx(-0.004)
    lateral.bound(-0.001, None)  # at least 1 mm right: moved up to it
    assert lateral.offset_m == pytest.approx(-0.001)
    lateral.bound(None, -0.2 * GEO.cell_m - 0.001)  # beyond any real offset: ignored
    assert lateral.offset_m == pytest.approx(-0.001)


@pytest.mark.parametrize("turn, ahead", [(3, 0.010), (1, -0.010), (2, 0.0)])
def test_a_turn_turns_the_offset_into_distance_along_the_new_corridor(turn, ahead):
    odo = Odometry(GEO)
    odo.lateral.offset_m = 0.010  # 10 mm left of the line
    assert odo.lateral.ahead_after_turn(turn) == pytest.approx(ahead)
    assert odo.lateral.offset_m is None  # forgotten: the new corridor has its own line
    odo.lateral.offset_m = 0.5  # beyond any real offset: clipped to 0.2 cells
    assert abs(odo.lateral.ahead_after_turn(turn)) <= 0.2 * GEO.cell_m + 1e-12


def test_the_believed_pose_is_dead_reckoned_and_put_where_the_firmware_puts_it():
    odo = Odometry(GEO)  # at the centre of (0, 0), facing north
    cell = GEO.cell_m
    assert odo.pose() == pytest.approx((cell / 2, cell / 2, math.pi / 2))
    odo.update(readings(10, 1000, 1000))  # straight on: north by the counts
    assert odo.pose() == pytest.approx((cell / 2, cell / 2 + 1000 * M_PER_COUNT, math.pi / 2))
    # a quarter turn right in place: the heading turns, the position stays
    quarter = round(math.pi / 2 * 0.037 / M_PER_COUNT)
    odo.update(readings(20, 1000 + quarter, 1000 - quarter))
    x, y, yaw = odo.pose()
    assert (x, y) == pytest.approx((cell / 2, cell / 2 + 1000 * M_PER_COUNT))
    assert yaw == pytest.approx(quarter * M_PER_COUNT / 0.037 * -1 + math.pi / 2)
    odo.turned(1)
    odo.cell = (0, 1)
    # the firmware starts a straight 10 mm past the centre of (0, 1), 4 mm left of its
    # line (north of it, facing east), and the front wall then moves the cells 3 mm on
    odo.place_along(0.010)
    odo.lateral.range(0.004, both_walls=True)
    odo.move_along(-0.003)
    x, y, _ = odo.pose()
    assert (x, y) == pytest.approx((cell / 2 + 0.007, 1.5 * cell + 0.004))
    # on east by the counts, the heading a little left of east: y grows by the lateral
    # estimate's own dead reckoning, x by the counts
    odo.theta = odo.cardinal(1) + 0.01
    odo.lateral.start_straight()
    before = odo.encoders
    odo.update(readings(30, before[0] + 2000, before[1] + 2000))
    odo.lateral.dead_reckon(odo.travelled(before))
    moved = 2000 * M_PER_COUNT
    x, y, yaw = odo.pose()
    assert x == pytest.approx(cell / 2 + 0.007 + moved * math.cos(0.01))
    assert y == pytest.approx(1.5 * cell + 0.004 + moved * math.sin(0.01))
    assert yaw == pytest.approx(0.01)
