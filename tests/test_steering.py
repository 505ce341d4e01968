"""Steering on a straight: the wall-centering PID and the encoder PID."""

import pytest
from kinematic import KinematicMouse, firmware_config, geometry

from controllers.config import FirmwareConfig
from controllers.firmware import MouseFirmware
from controllers.hal import Readings
from controllers.odometry import Odometry
from controllers.sensing import WallSensing
from controllers.steering import Steering
from mousesim.maze import EAST, NORTH, SOUTH, WEST, Maze


def steering():
    config = FirmwareConfig()
    odometry = Odometry(config.geometry)
    s = Steering(config, odometry, WallSensing(config))
    s.start_straight()
    return s, odometry


@pytest.mark.parametrize("left, right", [(50, 62), (62, 50), (56, 56)])
def test_the_wall_pid_steers_back_to_the_centre_line(left, right):
    s, _ = steering()
    r = Readings(t_ms=0, tof_mm={"left": left, "right": right}, encoders=(0, 0))
    steer = s.update(r, 0.002, 0, 0.4, lambda: True)
    # left of the line (left wall nearer) it steers right (negative), kp times the offset
    left_of_line_m = (right - left) / 2 / 1000
    assert steer == pytest.approx(-900.0 * left_of_line_m)


def test_the_wall_pids_output_shrinks_above_its_speed():
    slow, _ = steering()
    fast, _ = steering()
    r = Readings(t_ms=0, tof_mm={"left": 53, "right": 59}, encoders=(0, 0))
    at_search = slow.update(r, 0.002, 0, 0.4, lambda: True)
    at_twice = fast.update(r, 0.002, 0, 0.8, lambda: True)
    assert at_twice == pytest.approx(at_search / 2)


@pytest.mark.parametrize("stagger_periods", [0, 1, 2, 12])
def test_the_wall_pids_derivative_is_the_drift_whenever_each_side_ranges(stagger_periods):
    """Drifting left at 40 mm/s between two walls, each side's part ranging every 25
    ms, the right one ``stagger_periods`` milliseconds after the left: the wall
    PID's derivative is kd times the drift at every ranging, whichever side ranged
    last. (Over the time since either side ranged, a part's change over a window
    counted over a period or two: up to 12 times too large, it steered at its limit.)"""
    s, odometry = steering()
    config = FirmwareConfig()
    drift_mps, ranging_ms = 0.04, 25
    drift_per_ranging_mm = drift_mps * ranging_ms  # 1 mm
    derivatives = []
    left = right = 56
    for t_ms in range(0, 400):  # 1 ms periods: the 25 ms rangings end on one
        if t_ms % ranging_ms == 0:
            left = 56 - round(t_ms / ranging_ms * drift_per_ranging_mm)
        if (t_ms - stagger_periods) % ranging_ms == 0 and t_ms >= stagger_periods:
            right = 56 + round((t_ms - stagger_periods) / ranging_ms * drift_per_ranging_mm)
        r = Readings(t_ms=t_ms, tof_mm={"left": left, "right": right}, encoders=(0, 0))
        odometry.update(r)
        before = s.wall_pid.snapshot()
        steer = s.update(r, 0.001, 0, 0.4, lambda: True)
        if s.wall_pid.snapshot() is not before and t_ms > 100:  # updated, rates known
            derivatives.append(s.wall_pid.d)
            assert abs(steer) < config.wall_limit_pwm
    assert len(derivatives) >= 10
    # the offset, (right - left) / 2, grows at the drift: the PID's derivative opposes it
    assert derivatives == pytest.approx([-config.wall_kd * drift_mps] * len(derivatives))


@pytest.mark.parametrize("speed_mps, rangings", [(0.4, 40), (0.8, 20), (1.2, 14)])
def test_between_two_walls_the_heading_is_trusted_by_the_metre(speed_mps, rangings):
    """Centred between two walls the encoder heading drifts back to the corridor's: a
    share per ranging at the wall PID's speed, as much per metre faster (a speedrun
    ranges a third as often per metre at 1.2 m/s and must not keep three times the
    error a turn left)."""
    s, odometry = steering()
    config = FirmwareConfig()
    start_error = 0.05
    odometry.theta += start_error
    metres = 40 * config.wall_pid_speed_mps * config.geometry.side_ranging_s
    for i in range(rangings):
        left, right = (56, 56) if i % 2 else (55, 57)  # fresh, and centred
        r = Readings(t_ms=25 * i, tof_mm={"left": left, "right": right}, encoders=(0, 0))
        odometry.update(r)
        s.update(r, 0.002, 0, speed_mps, lambda: True)
    driven = rangings * speed_mps * config.geometry.side_ranging_s
    per_metre = (1 - config.heading_trust) ** (40 / metres)
    assert odometry.heading_error() == pytest.approx(start_error * per_metre**driven, rel=0.02)


def test_without_walls_the_encoder_pid_holds_the_heading():
    s, odometry = steering()
    r = Readings(t_ms=0, tof_mm={"left": 8190, "right": 8190}, encoders=(0, 0))
    # the right wheel 4 counts ahead: the mouse has turned left, so it steers right
    assert s.update(r, 0.002, 4, 0.4, lambda: True) < 0
    assert s.enc_pid.error == pytest.approx(-4)


def test_where_the_side_walls_end_the_mouse_straightens_up():
    """The wall PID steers the mouse back to the centre line; where the walls end,
    the encoder PID must bring it back to the corridor's heading, not hold the
    angle it was steering at (which would carry it sideways across the open maze)."""
    width, height = 3, 7

    def walls(c, d):  # a wall on the start cell's left, open floor beyond
        boundary = ((d == WEST and c[0] == 0) or (d == EAST and c[0] == width - 1)
                    or (d == SOUTH and c[1] == 0) or (d == NORTH and c[1] == height - 1))
        return boundary or (c == (1, 0) and d == WEST)

    maze = Maze.from_cell_walls(width, height, walls, start=(1, 0), goals=((1, height - 1),))
    firmware = MouseFirmware(firmware_config(maze))
    cell = geometry(maze).cell_m
    mouse = KinematicMouse(maze)
    mouse.x = 1.5 * cell + 0.015  # 15 mm right of the centre line: the wall PID turns it left
    readings, track = mouse.readings(), {}
    while mouse.y < 5.0 * cell and mouse.t < 20:
        readings = mouse.step(firmware.loop(readings))
        for mark in (2.5, 4.5):
            if mark not in track and mouse.y >= mark * cell:
                track[mark] = mouse.x
    assert set(track) == {2.5, 4.5}
    # over two open cells the mouse holds its line to within 3 mm
    assert abs(track[4.5] - track[2.5]) < 0.003


@pytest.mark.parametrize("fit_heading", [True, False])
def test_a_wall_askew_corrects_the_heading_only_where_asked(fit_heading):
    """A left wall whose reading falls 3 mm every 60 mm driven (the mouse about 2.9
    degrees anticlockwise of it, the encoders saying 0): past its post, half of that
    goes into the encoder heading on a search straight, nothing on a speedrun's."""
    import math

    s, odometry = steering()
    t_ms = 0
    for i in range(12):  # a ranging every 10 mm over 110 mm of wall, clear of the posts
        r = Readings(t_ms=t_ms, tof_mm={"left": 56 - i // 2, "right": 255}, encoders=(0, 0))
        s.update(r, 0.002, 0, 0.4, lambda: True, travelled=i * 0.010,
                 fit_heading=fit_heading)
        t_ms += 25
    r = Readings(t_ms=t_ms, tof_mm={"left": 56, "right": 255}, encoders=(0, 0))
    s.update(r, 0.002, 0, 0.4, lambda: False, travelled=0.12, fit_heading=fit_heading)
    expected = 0.5 * math.asin(0.0005 / 0.010 * 1.0) if fit_heading else 0.0
    assert odometry.theta == pytest.approx(expected, abs=math.radians(0.3))
    assert s.wall_heading.corrections == (1 if fit_heading else 0)


def post_fixes():
    from controllers.steering import PostFixes

    config = FirmwareConfig()
    return PostFixes(WallSensing(config), config.geometry.cell_m, config.geometry.side_ranging_s)


def pass_by(fixes, side, readings_mm, start_m=0.0, step_m=0.010, near_post=True):
    """Fresh rangings of ``side`` 25 ms and ``step_m`` apart: what the last one gives."""
    result = None
    for i, reading in enumerate(readings_mm):
        t = (start_m + i * step_m) / 0.4
        result = fixes.ranged(side, reading, t, start_m + i * step_m, lambda: not near_post)
    return result


def test_a_lone_post_bounds_the_offset_by_its_second_closest_ranging():
    """Open, a post's face and edge, open again. A post reads long, never short: the
    second closest ranging plus 2.7 mm of noise is as far as the post can be. The
    nominal side reading is 56 mm: a left post within 54.7 mm puts the mouse at least
    1.3 mm left of the line; a right one within 52.7 mm at least 3.3 mm right of it."""
    from controllers.sensing import LEFT, RIGHT

    left = pass_by(post_fixes(), LEFT, [255, 58, 50, 52, 255])
    assert left[0] == pytest.approx(0.0013) and left[1] is None
    right = pass_by(post_fixes(), RIGHT, [255, 50, 51, 48, 255])
    assert right[0] is None and right[1] == pytest.approx(-0.0033)


def test_a_crosstalk_return_does_not_tighten_a_posts_bound():
    from controllers.sensing import LEFT

    bound = pass_by(post_fixes(), LEFT, [255, 20, 70, 255])  # 20: a spurious return
    assert bound[0] == pytest.approx((56 - 72.7) / 1000) and bound[1] is None


def test_what_is_not_a_lone_post_bounds_nothing():
    from controllers.sensing import LEFT

    crosstalk = pass_by(post_fixes(), LEFT, [255, 40, 255])  # one short return
    wall = pass_by(post_fixes(), LEFT, [255] + [56] * 8 + [255])  # 80 mm: a wall
    from_the_start = pass_by(post_fixes(), LEFT, [50, 51, 255])  # never seen open first
    mid_cell = pass_by(post_fixes(), LEFT, [255, 50, 51, 255], near_post=False)
    assert (crosstalk, wall, from_the_start, mid_cell) == (None,) * 4


def test_without_walls_the_mouse_heads_back_to_the_centre_line():
    """Known to be 10 mm left of the line with no walls in reach, the encoder PID's
    target turns right of the heading, by atan(10 mm / a cell) in counts."""
    import math

    s, odometry = steering()
    odometry.lateral.offset_m = 0.010
    r = Readings(t_ms=0, tof_mm={"left": 255, "right": 255}, encoders=(0, 0))
    s.update(r, 0.002, 0, 0.4, lambda: True)
    expected = -math.atan2(0.010, 0.180) * 2 * odometry.counts_per_rad
    assert s.enc_pid.error == pytest.approx(expected)


def test_a_speedrun_straight_steers_back_to_the_line_through_the_heading():
    """20 mm left of the line between two walls at 1 m/s: by the heading, the encoder
    PID's error is the heading back to the line (atan(20 mm / a cell) = 6.3 degrees,
    at most 4), whatever the speed; the wall PID does not steer."""
    import math

    s, odometry = steering()
    r = Readings(t_ms=0, tof_mm={"left": 36, "right": 76}, encoders=(0, 0))
    steer = s.update(r, 0.002, 0, 1.0, lambda: True, fit_heading=False, by_heading=True)
    assert odometry.lateral.offset_m == pytest.approx(0.020)
    expected = -math.radians(4.0) * 2 * odometry.counts_per_rad
    assert s.enc_pid.error == pytest.approx(expected)
    config = FirmwareConfig()  # its first update: kp and one period's integral
    assert steer == pytest.approx((config.enc_kp + config.enc_ki * 0.002) * expected)


def test_a_speedrun_straight_steers_on_the_walls_in_view_beyond_the_estimates_limit():
    """Two walls that put the mouse 42 mm off the line (out of a turn started 40 mm
    early), beyond what the lateral estimate takes: the walls in view still steer it
    back, at the steepest 4 degrees."""
    import math

    s, odometry = steering()
    r = Readings(t_ms=0, tof_mm={"left": 14, "right": 98}, encoders=(0, 0))
    s.update(r, 0.002, 0, 0.6, lambda: True, fit_heading=False, by_heading=True)
    assert odometry.lateral.offset_m is None
    assert s.enc_pid.error == pytest.approx(-math.radians(4.0) * 2 * odometry.counts_per_rad)
