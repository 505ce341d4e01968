"""Wall sensing: the ToF thresholds follow from the geometry, computed here by hand
for the classic maze (180 mm cells, 12 mm walls, sensors 60 mm ahead and 28 mm aside)."""

import pytest

from controllers.config import FirmwareConfig
from controllers.hal import Readings
from controllers.sensing import BOTH, FRONT, LEFT, LEFT_WALL, NO_WALL, RIGHT, WallSensing

HALF_PASSAGE_MM = (180 - 12) / 2  # 84 mm from the centre line to a wall face
SIDE_ON_LINE_MM = HALF_PASSAGE_MM - 28  # 56 mm


def reading(**tof):
    return Readings(t_ms=0, tof_mm=tof, encoders=(0, 0))


def test_thresholds_come_from_the_geometry():
    s = WallSensing(FirmwareConfig())
    assert s.side_nominal_mm == pytest.approx(SIDE_ON_LINE_MM)
    assert s.front_at_centre_mm == pytest.approx(HALF_PASSAGE_MM - 60)  # 24 mm
    # a side wall of this cell reads ~56 mm; the next cell's wall ~236 mm: the line between
    assert s.side_wall_mm == pytest.approx(SIDE_ON_LINE_MM + 90)
    # at the sense point (0.14 cells into the cell) the far wall is 180 - 6 - 25.2 - 60 away
    assert s.front_wall_mm == pytest.approx(180 - 6 - 0.14 * 180 - 60 + 90)


def test_walls_of_a_cell_at_its_centre_and_at_the_sense_point():
    s = WallSensing(FirmwareConfig())
    at_centre = dict(s.cell_walls(reading(front=24, left=56, right=236), at_centre=True))
    assert at_centre == {FRONT: True, LEFT: True, RIGHT: False}
    far_front = 24 + 180  # the wall of the next cell
    assert dict(s.cell_walls(reading(front=far_front), at_centre=True)) == {FRONT: False}
    at_sense = dict(s.cell_walls(reading(front=89, left=60), at_centre=False))
    assert at_sense == {FRONT: True, LEFT: True}
    assert dict(s.cell_walls(reading(front=89 + 180), at_centre=False)) == {FRONT: False}


def test_the_side_offset_is_positive_left_of_the_line():
    s = WallSensing(FirmwareConfig())
    mode, offset_mm, sides = s.side_offset(reading(left=50, right=62))
    assert (mode, offset_mm, sides) == (BOTH, 6.0, (50, 62))
    mode, offset_mm, _ = s.side_offset(reading(left=50, right=8190))
    assert mode == LEFT_WALL and offset_mm == pytest.approx(SIDE_ON_LINE_MM - 50)
    assert s.side_offset(reading(front=100))[0] == NO_WALL  # no side sensors at all


def test_a_front_ranging_is_trusted_when_fresh_and_in_the_window():
    s = WallSensing(FirmwareConfig())
    low, high = s.front_window_mm
    assert low == 40 and high == pytest.approx(24 + 108)  # front_reliable_mm; 0.6 cells on
    r = reading(front=100)
    s.update(r)
    assert s.trusted_front(r) == 100
    s.update(r)  # the part holds its value between rangings: not fresh
    assert s.trusted_front(r) is None
    for front in (35, 140):  # too close to trust, too far to place a stop
        s.update(reading(front=front))
        assert s.trusted_front(reading(front=front)) is None


def test_side_rangings_count_only_clear_of_the_posts():
    s = WallSensing(FirmwareConfig())
    sense = 0.14 * 0.180
    # the next sense point 0.4 m on: the boundary there is 0.4 - sense
    boundary = 0.4 - sense
    sensor_x = 0.034
    at = [boundary - sensor_x + d for d in (0.0, 0.02, 0.09, 0.16, 0.179)]
    assert [s.clear_of_posts(travelled, 0.4) for travelled in at] == [
        False, False, True, False, False]
