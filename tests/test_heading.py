"""The heading a side wall shows: the slope of its rangings against the distance
driven, checked against the geometry of a mouse driving askew along a straight wall."""

import math
import random

import numpy as np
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
SENSOR_AHEAD_M = 0.034
"""The classic mouse's side sensors, ahead of the wheels' axle."""


def drive_past(heading: WallHeading, side: int, true_rad: float, believed_rad: float,
               noise_mm: float = 0.0, rangings: int = 10, span_m: float = 0.12,
               seed: int = 0, taken: list | None = None) -> float:
    """Rangings of one cell's wall by a mouse ``true_rad`` anticlockwise of it, every
    ``span_m / rangings`` (appended to ``taken``: metres along, mm); then the posts:
    the correction the stretch gives."""
    rng = random.Random(seed)
    sign = -1 if side == LEFT else 1  # facing left of the wall, the left reading falls
    for i in range(rangings):
        along = i * span_m / (rangings - 1)
        reading = NOMINAL_MM + sign * along * math.sin(true_rad) * 1000 + rng.gauss(0, noise_mm)
        if taken is not None:
            taken.append((along, reading))
        assert heading.ranged(side, reading, along, believed_rad) == 0.0
    return heading.ranged(side, None, span_m, believed_rad)


@pytest.mark.parametrize("side", [LEFT, RIGHT])
@pytest.mark.parametrize("true_deg, believed_deg", [(3.0, 0.0), (-2.0, 1.0), (0.0, 0.0)])
def test_a_straight_wall_shows_how_far_the_believed_heading_is_off(side, true_deg,
                                                                  believed_deg):
    correction = drive_past(WallHeading(CELL_M, SENSOR_AHEAD_M), side, math.radians(true_deg),
                            math.radians(believed_deg))
    expected = WALL_HEADING_GAIN * math.radians(true_deg - believed_deg)
    assert correction == pytest.approx(expected, abs=1e-9)


def test_with_the_parts_noise_the_correction_is_within_a_degree_on_average():
    # the side part's 1.5 mm: over a 0.12 m stretch of ten rangings the slope's
    # standard error is 1.5 / (120 * sqrt(10 / 12)) rad, about 0.8 degrees; a fit that
    # sure takes out WALL_HEADING_PRIOR_RAD^2 / (prior^2 + 0.8^2), about 0.86, of the
    # gain's share
    true, believed = math.radians(3.0), 0.0
    shares = [drive_past(WallHeading(CELL_M, SENSOR_AHEAD_M), LEFT, true, believed,
                         noise_mm=1.5, seed=s) / WALL_HEADING_GAIN / (true - believed)
              for s in range(200)]
    mean = sum(shares) / len(shares)
    sd = math.sqrt(sum((e - mean) ** 2 for e in shares) / len(shares))
    assert 0.75 < mean < 0.95
    assert 0.5 / 3 < sd < 1.1 / 3  # the fit's 0.8 degrees, shrunk, of the 3 degrees


def test_an_unsure_fit_takes_out_less_and_leaves_the_heading_nearer():
    """A half-size cell's stretch (six rangings over 50 mm) at twice the part's noise:
    the slope is over three degrees uncertain, and taking half of what it shows, as a
    sure fit does, would leave the heading further off than it was. Weighed by its
    scatter, the fit takes out little, and the heading ends nearer the truth than with
    the plain least-squares slope (computed here with numpy)."""
    true, believed, span = math.radians(2.0), 0.0, 0.05
    after_weighed, after_plain, shares = [], [], []
    for seed in range(300):
        taken = []
        correction = drive_past(WallHeading(CELL_M / 2, SENSOR_AHEAD_M), LEFT, true, believed,
                                noise_mm=3.0, rangings=6, span_m=span, seed=seed, taken=taken)
        slope = np.polyfit([a for a, _ in taken], [r / 1000 for _, r in taken], 1)[0]
        seen = -math.asin(slope)  # the left reading falls facing left of the wall
        if abs(seen - believed) > WALL_HEADING_LIMIT_RAD or abs(correction) == 0.0:
            continue  # said nothing either way
        after_weighed.append(true - (believed + correction))
        after_plain.append(true - (believed + WALL_HEADING_GAIN * (seen - believed)))
        shares.append(correction / WALL_HEADING_GAIN / (true - believed))

    def rms(values):
        return math.sqrt(sum(v * v for v in values) / len(values))

    assert len(shares) > 100
    assert sum(shares) / len(shares) < 0.5
    assert rms(after_weighed) < 0.9 * rms(after_plain)
    assert rms(after_weighed) < true  # and nearer than before the fit


def test_too_few_rangings_a_short_stretch_or_no_straight_edge_say_nothing():
    true = math.radians(3.0)
    assert drive_past(WallHeading(CELL_M, SENSOR_AHEAD_M), LEFT, true, 0.0,
                      rangings=WALL_HEADING_MIN_RANGINGS - 1) == 0.0
    assert drive_past(WallHeading(CELL_M, SENSOR_AHEAD_M), LEFT, true, 0.0, span_m=0.02) == 0.0
    assert drive_past(WallHeading(CELL_M, SENSOR_AHEAD_M), LEFT, true, 0.0, noise_mm=8.0) == 0.0
    beyond = WALL_HEADING_LIMIT_RAD + math.radians(1)
    assert drive_past(WallHeading(CELL_M, SENSOR_AHEAD_M), LEFT, beyond, 0.0) == 0.0
    heading = WallHeading(CELL_M, SENSOR_AHEAD_M)
    assert heading.ranged(LEFT, None, 0.0, 0.0) == 0.0  # no stretch under way


def test_a_new_straight_drops_the_stretch_under_way():
    heading = WallHeading(CELL_M, SENSOR_AHEAD_M)
    for i in range(8):
        heading.ranged(RIGHT, NOMINAL_MM + i, i * 0.015, 0.0)
    heading.restart()
    assert heading.ranged(RIGHT, None, 0.2, 0.0) == 0.0 and heading.corrections == 0


SWING_SPAN_M = 0.12
"""The stretch of a classic cell's wall a swing is ranged over."""


def swing_past(heading: WallHeading, from_rad: float, to_rad: float, rangings: int = 10,
               span_m: float = SWING_SPAN_M, ahead_m: float = SENSOR_AHEAD_M) -> float:
    """A mouse whose heading swings evenly from ``from_rad`` to ``to_rad`` (anticlockwise
    of the left wall) while it ranges that wall over ``span_m``, the encoders believing
    the heading exactly: the axle drifts across by the integral of the sine of the
    heading, and the sensor ``ahead_m`` in front of it by the sine of the heading more.
    The correction the stretch gives."""
    steps = 1000
    ds = span_m / steps
    lateral = 0.0  # the axle's drift to the left (m)
    ranged_at = {round(i * steps / (rangings - 1)) for i in range(rangings)}
    for k in range(steps + 1):
        theta = from_rad + (to_rad - from_rad) * k / steps
        if k in ranged_at:
            reading = NOMINAL_MM - (lateral + ahead_m * math.sin(theta)) * 1000
            assert heading.ranged(LEFT, reading, k * ds, theta) == 0.0
        lateral += math.sin(theta) * ds
    return heading.ranged(LEFT, None, span_m, to_rad)


def test_a_heading_that_swings_along_the_wall_is_not_taken_for_drift():
    """Settling out of a turn, the heading swings 4 degrees over a cell's wall. The side
    sensor, 34 mm ahead of the axle, swings 2.4 mm across with it: read as the axle's
    drift, that is a slope of a degree more than the mouse's, and the fit would put
    half a degree into a heading the encoders had right. Taken back to the axle, the
    readings show the heading the encoders believed."""
    swing = (math.radians(-4.0), 0.0)
    assert abs(swing_past(WallHeading(CELL_M, SENSOR_AHEAD_M), *swing)) < math.radians(0.02)
    # the same rangings fitted as if the sensor sat on the axle
    unmoved = swing_past(WallHeading(CELL_M, 0.0), *swing)
    expected = WALL_HEADING_GAIN * SENSOR_AHEAD_M * (swing[1] - swing[0]) / SWING_SPAN_M
    assert unmoved == pytest.approx(expected, rel=0.1)  # anticlockwise, as the swing
    assert abs(unmoved) > math.radians(0.4)
