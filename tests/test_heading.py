"""The heading a side wall shows: the slope of its rangings against the distance
driven, checked against the geometry of a mouse driving askew along a straight wall."""

import math
import random

import pytest

from controllers.config import (
    WALL_HEADING_GAIN,
    WALL_HEADING_LIMIT_RAD,
    WALL_HEADING_MIN_RANGINGS,
)
from controllers.heading import WallHeading
from controllers.sensing import LEFT, RIGHT

CELL_M = 0.18
NOMINAL_MM = 56.0


def drive_past(heading: WallHeading, side: int, true_rad: float, believed_rad: float,
               noise_mm: float = 0.0, rangings: int = 10, span_m: float = 0.12,
               seed: int = 0) -> float:
    """Rangings of one cell's wall by a mouse ``true_rad`` anticlockwise of it, every
    ``span_m / rangings``; then the posts: the correction the stretch gives."""
    rng = random.Random(seed)
    sign = -1 if side == LEFT else 1  # facing left of the wall, the left reading falls
    for i in range(rangings):
        along = i * span_m / (rangings - 1)
        reading = NOMINAL_MM + sign * along * math.sin(true_rad) * 1000
        assert heading.ranged(side, reading + rng.gauss(0, noise_mm), along,
                              believed_rad) == 0.0
    return heading.ranged(side, None, span_m, believed_rad)


@pytest.mark.parametrize("side", [LEFT, RIGHT])
@pytest.mark.parametrize("true_deg, believed_deg", [(3.0, 0.0), (-2.0, 1.0), (0.0, 0.0)])
def test_a_straight_wall_shows_how_far_the_believed_heading_is_off(side, true_deg,
                                                                  believed_deg):
    correction = drive_past(WallHeading(CELL_M), side, math.radians(true_deg),
                            math.radians(believed_deg))
    expected = WALL_HEADING_GAIN * math.radians(true_deg - believed_deg)
    assert correction == pytest.approx(expected, abs=1e-9)


def test_with_the_parts_noise_the_correction_is_within_a_degree_on_average():
    # the side part's 1.5 mm: over a 0.12 m stretch of ten rangings the slope's
    # standard error is 1.5 / (120 * sqrt(10 / 12)) rad, about 0.8 degrees
    true, believed = math.radians(3.0), 0.0
    errors = [drive_past(WallHeading(CELL_M), LEFT, true, believed, noise_mm=1.5, seed=s)
              / WALL_HEADING_GAIN - (true - believed) for s in range(200)]
    mean = sum(errors) / len(errors)
    sd = math.sqrt(sum((e - mean) ** 2 for e in errors) / len(errors))
    assert abs(mean) < math.radians(0.15)
    assert math.radians(0.5) < sd < math.radians(1.1)


def test_too_few_rangings_a_short_stretch_or_no_straight_edge_say_nothing():
    true = math.radians(3.0)
    assert drive_past(WallHeading(CELL_M), LEFT, true, 0.0,
                      rangings=WALL_HEADING_MIN_RANGINGS - 1) == 0.0
    assert drive_past(WallHeading(CELL_M), LEFT, true, 0.0, span_m=0.02) == 0.0
    assert drive_past(WallHeading(CELL_M), LEFT, true, 0.0, noise_mm=8.0) == 0.0
    beyond = WALL_HEADING_LIMIT_RAD + math.radians(1)
    assert drive_past(WallHeading(CELL_M), LEFT, beyond, 0.0) == 0.0
    heading = WallHeading(CELL_M)
    assert heading.ranged(LEFT, None, 0.0, 0.0) == 0.0  # no stretch under way


def test_a_new_straight_drops_the_stretch_under_way():
    heading = WallHeading(CELL_M)
    for i in range(8):
        heading.ranged(RIGHT, NOMINAL_MM + i, i * 0.015, 0.0)
    heading.restart()
    assert heading.ranged(RIGHT, None, 0.2, 0.0) == 0.0 and heading.corrections == 0
