"""Wall sensing: the ToF thresholds follow from the geometry, computed here by hand
for the classic maze (180 mm cells, 12 mm walls, sensors 60 mm ahead and 28 mm aside)."""

import math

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


def walls(s, readings, at_centre, sense_m=None):
    return {turn: present for turn, present, _ in s.cell_walls(readings, at_centre, sense_m)}


def test_walls_of_a_cell_at_its_centre_and_at_the_sense_point():
    s = WallSensing(FirmwareConfig())
    at_centre = walls(s, reading(front=24, left=56, right=236), at_centre=True)
    assert at_centre == {FRONT: True, LEFT: True, RIGHT: False}
    far_front = 24 + 180  # the wall of the next cell
    assert walls(s, reading(front=far_front), at_centre=True) == {FRONT: False}
    # with no votes (nothing sampled) the sense point's own readings decide
    at_sense = walls(s, reading(front=89, left=60), at_centre=False, sense_m=0.0)
    assert at_sense == {FRONT: True, LEFT: True}
    assert walls(s, reading(front=89 + 180), at_centre=False, sense_m=0.0) == {FRONT: False}


PERIOD_S = 0.002
SPEED_MPS = 0.4
SENSE_M = 0.5 * 0.180 + 0.14 * 0.180  # the first sense point of a straight from a centre
# the side sensors (34 mm ahead of the axle) pass the boundary 90 mm on, are clear of the
# posts 27 mm later, and the rangings first read 27 ms after that count, to the sense point
SIDE_CLEAR_AT_S = (0.090 - 0.034 + 0.15 * 0.180) / SPEED_MPS
SIDE_VOTES_FROM_S = SIDE_CLEAR_AT_S + 0.027


def drive_in(s, side_mm, front_mm, until_m=SENSE_M):
    """Sample each control period from a cell centre to the next sense point at the
    search speed; ``side_mm(t)`` and ``front_mm(t)`` give the readings at time t."""
    t, travelled = 0.0, 0.0
    while travelled < until_m:
        readings = Readings(t_ms=round(t * 1000), encoders=(0, 0),
                            tof_mm={"front": front_mm(t, travelled), "left": side_mm(t),
                                    "right": side_mm(t)})
        s.update(readings)  # as the firmware does, each period before it samples
        s.sample(readings, travelled, SENSE_M, t)
        t += PERIOD_S
        travelled += SPEED_MPS * PERIOD_S
    return t


def ranging(period_s, lost):
    """A held reading per ranging period: 56 mm (a wall), or 255 (out of range) for the
    rangings whose index is in ``lost``."""
    return lambda t: 255 if int(t / period_s) in lost else 56


def test_a_lost_side_ranging_does_not_open_the_wall():
    counted = range(int(SIDE_VOTES_FROM_S / 0.025), int(SENSE_M / SPEED_MPS / 0.025) + 1)
    assert len(counted) >= 2
    for lost in counted:
        s = WallSensing(FirmwareConfig())
        drive_in(s, ranging(0.025, {lost}), lambda t, x: 1000)
        got = walls(s, reading(front=1000, left=255, right=255), False, SENSE_M)
        assert got[LEFT] is True and got[RIGHT] is True, lost  # the sense point's own: lost
    # every ranging lost: the opening it looks like
    s = WallSensing(FirmwareConfig())
    drive_in(s, ranging(0.025, set(counted)), lambda t, x: 1000)
    assert walls(s, reading(front=1000, left=255, right=255), False, SENSE_M)[LEFT] is False


def test_a_side_wall_ranged_once_between_two_openings_is_taken_back():
    """Crosstalk: one spurious short side ranging in an opening (out of range, as a
    classic opening is for the VL6180X). Its votes would be most of the cell's (8 of
    13 periods); the next ranging, of the opening again, takes them back and the cell
    is open. A wall that goes on after its first ranging keeps its votes."""
    first = math.ceil(SIDE_VOTES_FROM_S / 0.025)  # the first ranging that votes

    def spike(t):
        return 30 if int(t / 0.025) == first else 255

    s = WallSensing(FirmwareConfig())
    drive_in(s, spike, lambda t, x: 1000)
    votes = s.side_votes[LEFT]
    assert votes.retracted > 0 and votes.seen == 0 and s.spikes_retracted == 2  # both sides
    assert walls(s, reading(front=1000, left=255, right=255), False, SENSE_M)[LEFT] is False
    # the same first ranging, and the wall goes on: a wall
    s = WallSensing(FirmwareConfig())
    drive_in(s, lambda t: 30 if int(t / 0.025) >= first else 255, lambda t, x: 1000)
    assert s.side_votes[LEFT].retracted == 0 and s.spikes_retracted == 0
    assert walls(s, reading(front=1000, left=30, right=30), False, SENSE_M)[LEFT] is True


def test_a_wall_that_loses_every_other_ranging_is_a_wall():
    """A beam at a grazing angle loses every other ranging of a wall (out of range, as
    an opening reads). Each wall ranging after a lost one agrees with the wall's
    before it: they are the wall's, kept (taken back as crosstalk, they left the cell
    no votes, and the sense point an opening)."""
    def half_lost(t):
        index = int(t / 0.025)
        if index < 2 or index % 2:  # ranged twice, then every other one
            return 56 + index % 3  # 56 to 58 mm: one wall
        return 255

    s = WallSensing(FirmwareConfig())
    drive_in(s, half_lost, lambda t, x: 1000, until_m=SENSE_M + 0.06)
    votes = s.side_votes[LEFT]
    assert s.spikes_retracted == 0 and votes.retracted == 0
    assert votes.periods >= 20 and votes.seen == votes.periods  # the lost ones do not vote
    assert walls(s, reading(front=1000, left=255, right=255), False, SENSE_M)[LEFT] is True


def test_a_few_lost_rangings_in_a_row_between_two_of_one_wall_are_no_opening():
    """A dim wall, or a post's edge in the cone, loses a few rangings in a row: out of
    range for up to LOST_RUN_RANGINGS (75 ms: 30 mm at the search speed, less than an
    opening shows). The wall ranging after them agrees with the one before: the votes
    they gave an opening are taken back (zigzag, contest world, seed 0: 23 periods of
    three lost rangings outvoted a wall's 6 in a pass cut short by a turn, and the
    speedrun drove into it). A run one ranging longer keeps its votes."""
    first = math.ceil(SIDE_VOTES_FROM_S / 0.025)  # the first ranging that votes
    for lost, bridged in ((3, True), (4, False)):
        s = WallSensing(FirmwareConfig())
        drive_in(s, ranging(0.025, set(range(first, first + lost))), lambda t, x: 1000,
                 until_m=SENSE_M + 0.06)
        votes = s.side_votes[LEFT]
        assert votes.periods >= 20 and votes.retracted == 0, lost
        # the lost rangings' periods after the first (a ranging held and a control period)
        opening_periods = (lost - 1) * 0.025 / PERIOD_S
        if bridged:
            assert votes.seen == votes.periods, lost
        else:
            assert votes.periods - votes.seen >= opening_periods - 2, lost
    # the longer run's opening votes stand, yet the wall's outnumber them past the share
    assert walls(s, reading(front=1000, left=56, right=56), False, SENSE_M)[LEFT] is True


def test_a_straight_begun_inside_the_cell_counts_the_rangings_of_the_turn_before():
    """Out of a turn in a classic cell the straight begins with the side sensors 39 mm
    into the cell, past the posts: the ranging held then (read in the turn's end) is
    of the cell already, and counts from a ranging period and a control period on,
    as on a straight that crossed into the cell it would only a ranging period later."""
    s = WallSensing(FirmwareConfig())
    next_sense_m = 0.020  # the boundary 5.2 mm behind the axle: the sensors 39 mm past it
    t = 0.0
    while t < 0.050:
        readings = Readings(t_ms=round(t * 1000), encoders=(0, 0),
                            tof_mm={"front": 1000, "left": 56, "right": 56})
        s.update(readings)
        s.sample(readings, 0.0, next_sense_m, t)
        t += PERIOD_S
    # every period from the hold (27 ms) on, none of them waiting for a new ranging
    held = sum(1 for k in range(25) if k * PERIOD_S >= 0.027)
    assert held == 11 and s.side_votes[LEFT].periods == s.side_votes[LEFT].seen == held


def test_an_opening_is_open_though_the_wall_before_it_is_still_held():
    s = WallSensing(FirmwareConfig())
    # a wall beside the cell behind, none beside the cell ahead: the part holds its last
    # ranging of the wall for up to 25 ms after the sensor passed the boundary
    entered_at_s = (0.09 - 0.034) / SPEED_MPS
    drive_in(s, lambda t: 56 if t < entered_at_s + 0.025 else 255, lambda t, x: 1000)
    got = walls(s, reading(front=1000, left=255, right=255), False, SENSE_M)
    assert got[LEFT] is False and got[RIGHT] is False


def test_a_side_ranging_begun_before_the_sensor_cleared_the_post_does_not_vote():
    """The first ranging read after the side sensors came clear of the posts (the
    reading read from k * 25 ms is of the window from (k - 1) * 25 ms) began 7.5 ms
    before they did, its cone on the post's edge: a wall reading beside an opening. It
    is no vote; the opening's rangings after it are the cell's only evidence, and it
    is open. Counted from a ranging period and a control period after the sensors
    came clear, it outvoted the opening at the sense point."""
    edge = int(SIDE_CLEAR_AT_S / 0.025) + 1  # read from 225 ms, of the window from 200
    assert (edge - 1) * 0.025 < SIDE_CLEAR_AT_S < edge * 0.025 < SIDE_VOTES_FROM_S

    def post_edge(t):
        return 70 if int(t / 0.025) <= edge else 255

    s = WallSensing(FirmwareConfig())
    drive_in(s, post_edge, lambda t, x: 1000)
    votes = s.side_votes[LEFT]
    assert votes.seen == 0 and votes.periods >= 4
    assert walls(s, reading(front=1000, left=255, right=255), False, SENSE_M)[LEFT] is False
    # a wall whose rangings all read the same (none seen to change) still votes from a
    # ranging period on: a ranging of it came in meanwhile
    s = WallSensing(FirmwareConfig())
    drive_in(s, lambda t: 56, lambda t, x: 1000)
    steady = s.side_votes[LEFT].periods
    assert steady == pytest.approx((SENSE_M / SPEED_MPS - SIDE_VOTES_FROM_S - 0.025) / PERIOD_S,
                                   abs=1)
    assert walls(s, reading(front=1000, left=56, right=56), False, SENSE_M)[LEFT] is True


def test_a_front_wall_is_voted_from_where_the_readings_put_it():
    s = WallSensing(FirmwareConfig())
    wall_m = SENSE_M + 0.089 / 1  # the far wall of the cell ahead, as seen at the sense point
    # each reading is the distance to the wall from where the mouse is, but one ranging
    # in three is lost (out of range)
    drive_in(s, lambda t: 255,
             lambda t, x: 8190 if int(t / 0.033) % 3 == 0 else round((wall_m - x) * 1000))
    got = walls(s, reading(front=8190, left=255, right=255), False, SENSE_M)
    assert got[FRONT] is True
    s = WallSensing(FirmwareConfig())
    drive_in(s, lambda t: 255, lambda t, x: round((wall_m + 0.180 - x) * 1000))
    assert walls(s, reading(front=80, left=255, right=255), False, SENSE_M)[FRONT] is False


def test_the_side_offset_is_positive_left_of_the_line():
    s = WallSensing(FirmwareConfig())
    mode, offset_mm, sides = s.side_offset(reading(left=50, right=62))
    assert (mode, offset_mm, sides) == (BOTH, 6.0, (50, 62))
    mode, offset_mm, _ = s.side_offset(reading(left=50, right=8190))
    assert mode == LEFT_WALL and offset_mm == pytest.approx(SIDE_ON_LINE_MM - 50)
    assert s.side_offset(reading(front=100))[0] == NO_WALL  # no side sensors at all


def test_two_side_readings_are_two_walls_only_if_they_span_the_passage():
    """On the line each side reads 56 mm: any offset keeps the sum at 112 mm. A pair
    more than a tenth of a cell (18 mm) off that has a ranging of a post or of a wall
    beyond an opening in it, and is not centred on."""
    s = WallSensing(FirmwareConfig())
    assert s.side_offset(reading(left=40, right=72))[:2] == (BOTH, 16.0)  # 16 mm left
    assert s.side_offset(reading(left=56, right=56 + 17))[0] == BOTH
    assert s.side_offset(reading(left=56, right=56 + 19))[0] == NO_WALL
    assert s.side_offset(reading(left=30, right=56 - 26 - 19))[0] == NO_WALL  # too near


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


def _stand(s, tof, from_ms, to_ms):
    for t_ms in range(from_ms, to_ms, 2):
        last = Readings(t_ms=t_ms, tof_mm=tof, encoders=(0, 0))
        s.update(last)
    return last


def test_standing_at_a_centre_a_lost_ranging_is_not_an_opening():
    """An out-of-range reading is an opening once it has lasted the part's ranging
    period and a control period more: 27 ms for a side VL6180X (25 ms), 35 ms for the
    front VL53L0X (33 ms). One lost ranging lasts one period."""
    s = WallSensing(FirmwareConfig())
    _stand(s, {"front": 24, "left": 56, "right": 56}, 0, 100)  # walls on three sides
    out = {"front": 8190, "left": 255, "right": 56}
    lost = _stand(s, out, 100, 102)
    assert walls(s, lost, at_centre=True) == {FRONT: True, LEFT: True, RIGHT: True}
    lost = _stand(s, out, 102, 128)  # out of range for 26 ms: not yet two rangings
    assert walls(s, lost, at_centre=True) == {FRONT: True, LEFT: True, RIGHT: True}
    side_open = _stand(s, out, 128, 134)  # 28 to 32 ms: the side's second ranging
    assert walls(s, side_open, at_centre=True) == {FRONT: True, LEFT: False, RIGHT: True}
    front_open = _stand(s, out, 134, 136)  # 34 ms: not yet the front's second
    assert walls(s, front_open, at_centre=True) == {FRONT: True, LEFT: False, RIGHT: True}
    front_open = _stand(s, out, 136, 138)
    assert walls(s, front_open, at_centre=True) == {FRONT: False, LEFT: False, RIGHT: True}
    # a wall is believed at once
    back = _stand(s, {"front": 24, "left": 56, "right": 56}, 138, 140)
    assert walls(s, back, at_centre=True) == {FRONT: True, LEFT: True, RIGHT: True}


def test_a_ranging_of_a_wall_further_on_is_an_opening_at_once():
    """Beyond a wall of this cell, in range: a wall this near would have returned the
    stronger light, so it is an opening without waiting for a second ranging. Out of
    range it may be a lost ranging, and waits for the second."""
    further_mm = 180  # above the 146 mm side threshold, within the VL6180X's 200 mm
    for far, opened_at_once in ((further_mm, True), (255, False)):
        s = WallSensing(FirmwareConfig())
        _stand(s, {"front": 24, "left": 56, "right": 56}, 0, 100)
        now = _stand(s, {"front": 24, "left": far, "right": 56}, 100, 102)
        assert walls(s, now, at_centre=True)[LEFT] is not opened_at_once


def test_with_no_ranging_inside_the_cell_yet_an_opening_begun_is_open_on_no_evidence():
    """At the sense point with no votes (a half-size cell leaves room for about one
    ranging): a side that has begun to read an opening is open, a side still reading a
    wall is one, each on no periods of evidence."""
    s = WallSensing(FirmwareConfig())
    _stand(s, {"front": 1000, "left": 56, "right": 56}, 0, 100)
    now = _stand(s, {"front": 1000, "left": 255, "right": 56}, 100, 110)
    decided = {turn: (present, periods)
               for turn, present, periods in s.cell_walls(now, False, SENSE_M)}
    assert decided[LEFT] == (False, 0) and decided[RIGHT] == (True, 0)
    # standing at a centre the same opening is not yet believed
    assert walls(s, now, at_centre=True)[LEFT] is True


def test_a_cone_split_between_a_post_and_an_opening_is_no_vote():
    """A side reading too long for a wall of this cell (the mouse can be at most 0.2
    cells off the centre line: 56 + 36 mm) and too short for the wall a cell further on
    is of a cone part on a post, part through an opening: it counts neither way."""
    s = WallSensing(FirmwareConfig())
    assert s.side_plausible_mm == pytest.approx(SIDE_ON_LINE_MM + 0.2 * 180)
    split_until_s = (SIDE_VOTES_FROM_S + SENSE_M / SPEED_MPS) / 2  # the first half of the votes
    drive_in(s, lambda t: 120 if t < split_until_s else 255, lambda t, x: 1000)
    got = walls(s, reading(front=1000, left=255, right=255), False, SENSE_M)
    assert got[LEFT] is False and got[RIGHT] is False
    # a wall of this cell read off the line, within the limit, is a wall
    s = WallSensing(FirmwareConfig())
    drive_in(s, lambda t: 88, lambda t, x: 1000)
    assert walls(s, reading(front=1000, left=88, right=88), False, SENSE_M)[LEFT] is True


def test_a_lost_front_ranging_places_neither_a_wall_nor_an_opening():
    """A lost ranging (out of range) says nothing of the wall ahead: with most rangings
    lost, the one that placed the wall decides; with every one lost, the wall is not
    seen (None: the map keeps what it had)."""
    wall_m = SENSE_M + 0.089  # the far wall of the cell entered, from the sense point
    one_in = 0.8 * SENSE_M  # the rangings before it are lost
    s = WallSensing(FirmwareConfig())
    drive_in(s, lambda t: 255,
             lambda t, x: 8190 if x < one_in else round((wall_m - x) * 1000))
    assert walls(s, reading(front=8190, left=255, right=255), False, SENSE_M)[FRONT] is True
    s = WallSensing(FirmwareConfig())
    drive_in(s, lambda t: 255, lambda t, x: 8190)
    got = s.cell_walls(reading(front=8190, left=255, right=255), False, SENSE_M)
    assert [w for w in got if w[0] == FRONT] == [(FRONT, None, 0)]


def test_a_front_cone_split_between_the_far_posts_and_the_wall_beyond_is_no_vote():
    """A front reading that puts the wall ahead more than a quarter cell beyond the far
    wall of the cell entered (88.8 mm past the sense point), yet short of the wall a cell
    on, is of the cone part on the far posts, part on the wall beyond: no vote."""
    far_m = SENSE_M + 0.0888
    split_m, beyond_m = far_m + 0.060, far_m + 0.180
    until_m = 0.6 * SENSE_M  # the first 60% of the way in reads split
    s = WallSensing(FirmwareConfig())
    drive_in(s, lambda t: 255,
             lambda t, x: round(((split_m if x < until_m else beyond_m) - x) * 1000))
    assert walls(s, reading(front=269, left=255, right=255), False, SENSE_M)[FRONT] is False
    # the far wall itself, a little further than it should be (a wall built off its
    # line, odometry short): still a wall
    s = WallSensing(FirmwareConfig())
    drive_in(s, lambda t: 255, lambda t, x: round((far_m + 0.030 - x) * 1000))
    assert walls(s, reading(front=119, left=255, right=255), False, SENSE_M)[FRONT] is True


def test_a_front_wall_seen_by_one_ranging_alone_is_open_if_seen_past_else_doubtful():
    """Out of a turn, a straight begins just short of the sense point. A spurious short
    return held for its whole ranging window outvotes, period by period, the open
    rangings around it. Seen by one ranging alone, the wall is open when another
    ranging of the straight saw past it, before or after (no wall can stand nearer
    than what a ranging reaches), and counts as one period of evidence when the others
    were lost (the firmware doubts it first when there is no path). Two rangings that
    place the wall are evidence of their periods."""
    ranging_s, start_m = 0.033, SENSE_M - 0.030
    lost = 8190
    # each ranging in turn: S short (a wall at 40 mm), F far (the next cell's wall), L lost
    for rangings, expected in (("SF", (False, 0)), ("FS", (False, 0)), ("SL", (True, 1)),
                               ("LS", (True, 1)), ("SSF", (True, None))):
        s = WallSensing(FirmwareConfig())
        t, travelled = 0.0, start_m
        while travelled < SENSE_M:
            far_mm = round((SENSE_M + 0.089 + 0.180 - travelled) * 1000)  # the next cell's
            i = min(int(t / ranging_s), len(rangings) - 1)
            front = {"S": 40 + i, "F": far_mm, "L": lost}[rangings[i]]
            readings = Readings(t_ms=round(t * 1000), encoders=(0, 0),
                                tof_mm={"front": front, "left": 255, "right": 255})
            s.update(readings)
            s.sample(readings, travelled - start_m, SENSE_M - start_m, t)
            t += PERIOD_S
            travelled += SPEED_MPS * PERIOD_S
        assert int(t / ranging_s) + 1 >= len(rangings)  # every ranging was taken
        (turn, present, periods), = [w for w in s.cell_walls(
            readings, False, SENSE_M - start_m) if w[0] == FRONT]
        assert present is expected[0], rangings
        if expected[1] is None:
            assert periods > 1
        else:
            assert periods == expected[1], (rangings, periods)


def test_a_side_ranging_is_clear_of_the_posts_only_if_its_whole_window_was():
    """Clear of the posts: the side sensors 27 mm (0.15 cells) or more past a boundary
    and as far short of the next. At speed the ranging read now is of the 27 ms before
    (the part's 25 ms and a control period), so its window's start must be clear too:
    at 0.67 m/s that is 18.1 mm further into the cell."""
    config = FirmwareConfig()
    s = WallSensing(config)
    side_x = config.geometry.side_sensor_x_m
    next_sense_m = (0.5 + 0.14) * 0.180  # a straight from a centre: the cell ahead's
    boundary_m = 0.5 * 0.180  # boundary, and its sense point 0.14 cells past it

    def clear(along_mm, speed_mps):
        travelled = boundary_m + along_mm / 1000 - side_x
        return s.clear_of_posts(travelled, next_sense_m, speed_mps)

    window_mm = 0.67 * (0.025 + 0.002) * 1000
    assert window_mm == pytest.approx(18.09)
    for along_mm, at_rest, at_speed in ((20, False, False), (30, True, False),
                                        (27 + window_mm - 1, True, False),
                                        (27 + window_mm + 1, True, True), (150, True, True),
                                        (155, False, False), (180 + 50, True, True)):
        assert clear(along_mm, 0.0) is at_rest, along_mm
        assert clear(along_mm, 0.67) is at_speed, along_mm
