"""What the time-of-flight readings say about the walls.

:class:`WallSensing` turns whole-millimetre ToF readings into the firmware's
wall decisions: which walls the current cell has (logCurrentWalls), how far the
mouse sits off the centre line between the side walls, whether a front ranging
is fresh (the parts update every 20 to 33 ms and hold their value in between)
and close enough to place a stop, and whether the side beams are clear of the
posts. Every threshold follows from the maze's and the mouse's geometry.

A ranging of something further than a wall of this cell (the wall a cell beyond an
opening) is an opening at once: a wall this near would have returned the stronger
light. An out-of-range reading is believed an opening only once it has lasted the
part's ranging period and a control period more (:data:`TOF_HOLD_MARGIN_S`): two
rangings in a row. A lost ranging reads out of range, as an opening with nothing in
range does, for one ranging period; until such an opening is confirmed the side (or
the front, read standing at a centre) keeps what it was last confirmed to be, and the
periods of an unconfirmed opening are not counted as votes.

A side ranging of a wall between two rangings of an opening is a spurious short return
(crosstalk: a cover glass's echo), not a wall: no wall of a cell is as short as one
ranging. Its votes are taken back once the ranging after it reads the opening again
(:meth:`WallSensing.update`).

A cell's walls are decided from every control period's readings on the way in,
not from one: :meth:`WallSensing.sample` counts, period by period, whether the
side sensors (inside the cell, clear of its posts) and the front sensor (its
reading carried forward to the sense point) see a wall. A lost ranging reads
out of range for one ranging period, as an opening would; the share of the
time each wall was seen (:data:`SIDE_WALL_SHARE`, :data:`FRONT_WALL_SHARE`)
outvotes it.
"""

from __future__ import annotations

import math

from .config import (
    BOTH_WALLS_TOLERANCE_CELLS,
    FRONT_WALL_PLAUSIBLE_CELLS,
    FRONT_WALL_RANGINGS,
    FRONT_WALL_SHARE,
    FRONT_WINDOW_CELLS,
    FRONT_WINDOW_MARGIN_MM,
    LATERAL_LIMIT_CELLS,
    LOST_RANGING_AGREE_MM,
    LOST_RUN_RANGINGS,
    MM_PER_M,
    NO_READING_MM,
    POST_CLEARANCE_CELLS,
    SIDE_WALL_SHARE,
    STRAIGHT_OUT_RAD,
    TOF_HALF_CONE_RAD,
    TOF_HOLD_MARGIN_S,
    UNKNOWN_LATERAL_CELLS,
    FirmwareConfig,
)
from .hal import NO_RANGING_MM, Readings
from .odometry import MS_PER_S

FRONT, RIGHT, LEFT = 0, 1, 3
"""The sensors' directions as quarter turns clockwise from the heading."""
BOTH, LEFT_WALL, RIGHT_WALL, NO_WALL = "both", "left", "right", ""
"""Which side walls the centering sees."""


class Votes:
    """How many control periods saw a wall, of how many counted."""

    __slots__ = ("seen", "periods", "retracted")

    def __init__(self) -> None:
        self.seen = self.periods = self.retracted = 0

    def add(self, wall: bool) -> None:
        self.seen += wall
        self.periods += 1

    def retract_wall(self) -> None:
        """Take back one period's vote for a wall (a spurious ranging's)."""
        self.seen -= 1
        self.periods -= 1
        self.retracted += 1

    def retract_opening(self) -> None:
        """Take back one period's vote for an opening (a lost ranging's, of a wall)."""
        self.periods -= 1

    def decide(self, share: float) -> bool | None:
        """A wall if it was seen at least ``share`` of the time; None with no periods."""
        return self.seen >= share * self.periods if self.periods else None


class PassedCell:
    """The side votes of a cell entered, going on until the sensors near its far posts:
    a whole pass to check the walls decided on the way in (or known from before)."""

    __slots__ = ("votes", "zone_t", "crossed", "done")

    def __init__(self, votes: dict, zone_t: float, crossed: bool):
        self.votes = votes
        self.zone_t = zone_t
        self.crossed = crossed
        self.done = False


class WallSensing:
    """Wall decisions from the ToF readings, voted over the periods on the way into a
    cell."""

    def __init__(self, config: FirmwareConfig):
        g = config.geometry
        self.cell_m = g.cell_m
        self.side_ranging_s = g.side_ranging_s
        self.side_hold_s = g.side_ranging_s + TOF_HOLD_MARGIN_S
        """How long a side reading must last to be surely of a new ranging."""
        self._hold_s = {FRONT: g.front_ranging_s + TOF_HOLD_MARGIN_S,
                        LEFT: self.side_hold_s, RIGHT: self.side_hold_s}
        self.lost_run_s = LOST_RUN_RANGINGS * g.side_ranging_s + TOF_HOLD_MARGIN_S
        """The longest a side reads out of range for rangings lost of a wall."""
        self.sense_offset_m = config.sense_offset_cells * g.cell_m
        """How far past a cell boundary the walls of the new cell are read."""
        cell_mm = g.cell_m * MM_PER_M
        half_passage_mm = (g.cell_m - g.wall_thickness_m) / 2 * MM_PER_M
        self.side_nominal_mm = half_passage_mm - g.side_sensor_y_m * MM_PER_M
        """A side reading on the centre line (square to the wall)."""
        self._side_angled = g.side_sensor_angle_rad != STRAIGHT_OUT_RAD
        self._side_sine = math.sin(g.side_sensor_angle_rad)
        self.side_sensor_x_m = g.side_sensor_x_m
        """Where the side beams meet the walls, ahead of the axle, on the centre line."""
        if self._side_angled:
            self.side_sensor_x_m += (self.side_nominal_mm / MM_PER_M
                                     / math.tan(g.side_sensor_angle_rad))
        self.side_wall_mm = self.side_nominal_mm + cell_mm / 2
        """Side readings below this are of a wall of this cell."""
        self.side_centering_mm = self.side_nominal_mm + cell_mm / 4
        """Side readings below this are close enough to centre on."""
        self.both_walls_tolerance_mm = BOTH_WALLS_TOLERANCE_CELLS * cell_mm
        self.side_plausible_mm = self.side_nominal_mm + LATERAL_LIMIT_CELLS * cell_mm
        """The longest reading a wall of this cell gives, the mouse as far off the centre
        line as it can be. Between this and :attr:`side_wall_mm` a reading is of a
        cone split between a post (or a wall's end) and an opening: no vote."""
        front_at_sense_mm = (cell_mm - g.wall_thickness_m * (MM_PER_M / 2)
                             - (self.sense_offset_m + g.front_sensor_x_m) * MM_PER_M)
        self.front_wall_mm = front_at_sense_mm + cell_mm / 2
        """At the sense point, front readings below this are of this cell's far wall."""
        self.front_at_centre_mm = half_passage_mm - g.front_sensor_x_m * MM_PER_M
        """The front reading at a cell's centre with a wall ahead."""
        self.front_centre_wall_mm = self.front_at_centre_mm + cell_mm / 2
        """Standing at a centre, front readings below this are of a wall of this cell."""
        self.front_to_boundary_mm = (g.front_sensor_x_m + g.wall_thickness_m / 2) * MM_PER_M
        """How much nearer the front sensor is to a wall on a cell boundary than the axle
        is to the boundary."""
        self.front_window_mm = (
            max(self.front_at_centre_mm + FRONT_WINDOW_MARGIN_MM, config.front_reliable_mm),
            self.front_at_centre_mm + g.cell_m * (FRONT_WINDOW_CELLS * MM_PER_M))
        """Front readings trusted to place a stop: above the VL53L0X's unreliable range,
        and of the wall of this cell or the next."""
        self.front_fresh = False
        """The front reading changed this period: a ranging taken now."""
        self._last_front: int | None = None
        self.side_votes = {LEFT: Votes(), RIGHT: Votes()}
        """Of the side walls of the cell ahead, since the side sensors entered it."""
        self._zone_t: float | None = None
        """When the side sensors entered the cell ahead (clear of its posts)."""
        self._short_of_zone = False
        self._zone_crossed = False
        """Whether the side sensors were seen short of that, and so came clear of the
        posts on this straight (not before it began, in a turn). Kept as it was when
        they came clear: the clearance grows with the heading error, so the sensors
        may fall short of it again later in the cell."""
        self.front_seen: list[tuple[float, bool, int]] = []
        """Where along the straight each period's front reading put the wall ahead (m;
        infinite for a lost ranging), since the last sense point, whether the reading
        was beyond :meth:`front_clear_mm` (the wall is at least that far), and which
        ranging it was (:attr:`front_rangings` then)."""
        self.front_rangings = 0
        """Front rangings taken so far (fresh readings)."""
        self.half_passage_mm = half_passage_mm
        self.passed: PassedCell | None = None
        """The side votes of the cell entered last, as it is passed."""
        self.confirmed: dict[int, bool | None] = {FRONT: None, LEFT: None, RIGHT: None}
        """Of each sensor, whether it sees a wall (the front: of the cell it stands at the
        centre of), as last confirmed: a wall at once, an opening after two rangings in
        a row; None before the first reading."""
        self._open_since: dict[int, float | None] = {FRONT: None, LEFT: None, RIGHT: None}
        self._seen_now: dict[int, bool | None] = {FRONT: None, LEFT: None, RIGHT: None}
        """Of each sensor, this period's reading as a vote: None while it is an opening
        not yet confirmed."""
        self._last_side: dict[int, int | None] = {LEFT: None, RIGHT: None}
        self._side_ranged_t: dict[int, float] = {LEFT: -math.inf, RIGHT: -math.inf}
        """When each side sensor's present reading was first seen."""
        self._side_was_open: dict[int, bool] = {LEFT: False, RIGHT: False}
        """Of each side sensor, its last reading, and whether that was of an opening
        (a wall further on, or out of range)."""
        self._suspect_votes: dict[int, list[Votes] | None] = {LEFT: None, RIGHT: None}
        """The wall votes of a side ranging of a wall right after one of an opening,
        taken back if the next ranging sees the opening again; None when the side's
        ranging is not such a one."""
        self.spikes_retracted = 0
        """Side rangings of a wall between two of an opening, whose votes were taken
        back."""
        self._suspect_agrees: dict[int, bool] = {LEFT: False, RIGHT: False}
        """Whether the suspect ranging agrees with the wall before a lost ranging."""
        self._pending_votes: dict[int, tuple[list[Votes], float] | None] = {
            LEFT: None, RIGHT: None}
        """A suspect that agreed, an opening after it: its votes and when the opening
        began, taken back if the opening lasts."""
        self._before_open: dict[int, int | None] = {LEFT: None, RIGHT: None}
        self._open_t: dict[int, float] = {LEFT: 0.0, RIGHT: 0.0}
        """Of each side sensor, the wall reading before its present opening (None: it
        was none, or itself suspect) and when that opening began."""
        self._lost_votes: dict[int, list[Votes]] = {LEFT: [], RIGHT: []}
        """The opening votes of each side's present reading, while it is out of range:
        taken back if the ranging after it agrees with the wall before (they were a
        wall's lost rangings)."""

    def square(self, readings: Readings) -> Readings:
        """The readings with each side ranging of a beam that looks ahead as the
        distance square to the wall it meets (the mouse taken as facing along the
        corridor: facing a little towards a wall, the wall reads nearer than it is,
        which the centering turns away from), so that every threshold holds for it."""
        if not self._side_angled:
            return readings
        tof = dict(readings.tof_mm)
        for name in ("left", "right"):
            mm = tof.get(name)
            if mm is not None and mm not in NO_RANGING_MM:
                tof[name] = round(mm * self._side_sine)
        return readings._replace(tof_mm=tof)

    def update(self, readings: Readings) -> None:
        tof = readings.tof_mm
        front = tof.get("front")
        self.front_fresh = front != self._last_front
        self.front_rangings += self.front_fresh
        self._last_front = front
        t = readings.t_ms / MS_PER_S
        for side, name in ((LEFT, "left"), (RIGHT, "right")):
            self._watch_for_spike(side, tof.get(name), t)
        for sensor, name, limit in ((FRONT, "front", self.front_centre_wall_mm),
                                    (LEFT, "left", self.side_wall_mm),
                                    (RIGHT, "right", self.side_wall_mm)):
            reading = tof.get(name)
            if reading is None:
                continue
            if reading < limit:
                self._open_since[sensor] = None
                if sensor != FRONT and reading > self.side_plausible_mm:
                    self._seen_now[sensor] = None  # a split cone: neither wall nor opening
                    continue
                self.confirmed[sensor] = self._seen_now[sensor] = True
                continue
            if reading not in NO_RANGING_MM:  # a ranging of a wall further on
                self._open_since[sensor] = t
                self.confirmed[sensor] = self._seen_now[sensor] = False
                continue
            since = self._open_since[sensor]
            if since is None:
                since = self._open_since[sensor] = t
            if t - since >= self._hold_s[sensor] or self.confirmed[sensor] is None:
                self.confirmed[sensor] = self._seen_now[sensor] = False
            else:
                self._seen_now[sensor] = None

    def _watch_for_spike(self, side: int, reading: int | None, t: float) -> None:
        """A new side ranging (a changed reading): a wall right after an opening is
        suspect until the next one; an opening after a suspect wall takes its votes
        back. Out of range counts as an opening here (a classic maze's is out of the
        VL6180X's range), but a wall ranging that agrees (within
        LOST_RANGING_AGREE_MM) with an established wall's (not itself suspect) before
        at most LOST_RUN_RANGINGS out-of-range rangings is of a wall that lost them (a
        beam at a grazing angle, a dim wall): the votes they gave the opening are taken
        back, and its own only once an opening after it has lasted longer than lost
        rangings would, not when a lost ranging follows it."""
        pending = self._pending_votes[side]
        if pending is not None and t - pending[1] > self.lost_run_s:
            self._retract(pending[0])  # the opening went on: it was crosstalk
            self._pending_votes[side] = None
        if reading is None or reading == self._last_side[side]:
            return
        lost_votes, self._lost_votes[side] = self._lost_votes[side], []
        last = self._last_side[side]
        self._last_side[side] = reading
        self._side_ranged_t[side] = t
        is_open = reading >= self.side_wall_mm
        wall = reading <= self.side_plausible_mm
        if wall:
            self._pending_votes[side] = None  # the wall goes on: its ranging was lost
        suspect = self._suspect_votes[side]
        # the last ranging, a wall only as far as it was one of an established wall
        last_doubtful = suspect is not None and not self._suspect_agrees[side]
        if is_open and suspect:
            if self._suspect_agrees[side]:
                self._pending_votes[side] = (suspect, t)
            else:
                self._retract(suspect)
        agrees = False
        if wall and self._side_was_open[side] and last in NO_RANGING_MM:
            before = self._before_open[side]
            agrees = (before is not None and abs(reading - before) <= LOST_RANGING_AGREE_MM
                      and t - self._open_t[side] <= self.lost_run_s)
            if agrees:  # the rangings between were lost: they saw no opening
                for votes in lost_votes:
                    votes.retract_opening()
        self._suspect_votes[side] = [] if wall and self._side_was_open[side] else None
        self._suspect_agrees[side] = agrees
        if is_open and not self._side_was_open[side]:
            self._before_open[side] = (last if last is not None and last <= self.side_plausible_mm
                                       and not last_doubtful else None)
            self._open_t[side] = t
        self._side_was_open[side] = is_open

    def _retract(self, suspect: list[Votes]) -> None:
        for votes in suspect:
            votes.retract_wall()
        self.spikes_retracted += 1

    def sample(self, readings: Readings, travelled: float, next_sense_m: float,
               t: float, heading_error: float = 0.0, lateral_m: float | None = None) -> None:
        """Count this period's readings (time ``t``) towards the walls of the cell whose
        sense point is ``next_sense_m`` along the straight (driving, ``travelled`` along
        it), and towards the side walls of the cell passed last.

        The side beams count only clear of the posts; a mouse ``heading_error`` radians
        off the straight's line casts them askew, onto a post further along, and its
        front beam onto a side wall (``lateral_m``: its offset, + left, if known)."""
        tof = readings.tof_mm
        clear = (POST_CLEARANCE_CELLS * self.cell_m
                 + self.side_wall_mm / MM_PER_M * abs(math.tan(heading_error)))
        along = travelled + self.side_sensor_x_m - (next_sense_m - self.sense_offset_m)
        if along > clear:  # the side sensors are inside the cell ahead, off its posts
            if self._zone_t is None:
                self._zone_t, self._zone_crossed = t, self._short_of_zone
            self._vote_sides(tof, self.side_votes, self._zone_t, self._zone_crossed, t)
        else:
            self._short_of_zone = True
        passed = self.passed
        if passed is not None and not passed.done:
            if along + self.cell_m < self.cell_m - clear:
                self._vote_sides(tof, passed.votes, passed.zone_t, passed.crossed, t)
            else:  # the sensors near its far posts: the pass is complete
                passed.done = True
        front = tof.get("front")
        if front is not None:  # where the wall is along the straight (out of range: far)
            where = math.inf if front in NO_RANGING_MM else travelled + front / MM_PER_M
            self.front_seen.append((where, front > self.front_clear_mm(heading_error, lateral_m),
                                    self.front_rangings))

    def front_clear_mm(self, heading_error: float, lateral_m: float | None) -> float:
        """How far the front cone is clear of the side walls: the nearer of the
        distances at which its edges meet a side wall, for a mouse ``heading_error``
        radians (anticlockwise) off the corridor and ``lateral_m`` off its centre line
        (+ left; None: unknown). A reading beyond it may be of a side wall, so it says
        only that the wall ahead is at least that far."""
        if lateral_m is None:
            off_mm = UNKNOWN_LATERAL_CELLS * self.cell_m * MM_PER_M
            offsets = (off_mm, -off_mm)
        else:
            offsets = (lateral_m * MM_PER_M,)
        clear = math.inf
        for off_mm in offsets:
            left = heading_error + TOF_HALF_CONE_RAD  # the edge ray towards the left wall
            right = TOF_HALF_CONE_RAD - heading_error
            if left > 0:
                clear = min(clear, (self.half_passage_mm - off_mm) / math.sin(left))
            if right > 0:
                clear = min(clear, (self.half_passage_mm + off_mm) / math.sin(right))
        return clear

    def _vote_sides(self, tof: dict, votes: dict, zone_t: float, crossed: bool,
                    t: float) -> None:
        """This period's side readings as votes for the walls of a cell whose side
        sensors came clear of its posts at ``zone_t``: a ranging period and a control
        period later (:attr:`side_hold_s`), a ranging has been taken in there.

        If they came clear on this straight (``crossed``), a wall counts only from a
        ranging whose whole window came after that: one first read a ranging period
        and a control period after it, or whatever a side reads a ranging period later
        than that (a ranging with the same reading has come in meanwhile). A wall
        reading first read earlier is of a window begun nearer the post, whose edge
        the cone took in: after a turn into a half-size cell the few periods before
        its sense point are then all of it, and a wall is believed in an opening. An
        opening's reading counts all the same (a post in the cone reads nearer, not
        further), and so do the first rangings of a straight that begins with the
        sensors well inside the cell (out of a turn in a classic cell): of the turn's
        end, inside the cell already."""
        held = t - zone_t
        if held < self.side_hold_s:
            return
        every_ranging = not crossed or held >= self.side_hold_s + self.side_ranging_s
        for side, name in ((LEFT, "left"), (RIGHT, "right")):
            seen = self._seen_now[side]
            if name not in tof or seen is None:
                continue
            if seen and not (every_ranging
                             or self._side_ranged_t[side] - zone_t >= self.side_hold_s):
                continue
            votes[side].add(seen)
            if not seen and tof[name] in NO_RANGING_MM:
                self._lost_votes[side].append(votes[side])
            suspect = self._suspect_votes[side]
            if seen and suspect is not None:
                suspect.append(votes[side])

    def cell_walls(self, readings: Readings, at_centre: bool,
                   sense_m: float | None = None) -> list[tuple[int, bool | None, int]]:
        """The walls the sensors see around this cell, as (quarter turns clockwise from
        the heading, present, control periods of evidence), for the sensors there are;
        present is None for a front wall no ranging saw (:meth:`_front_at_sense`).
        ``at_centre``: read standing at the centre, as last confirmed (one period of
        evidence); else at the sense point, just inside the cell, ``sense_m`` along the
        straight, by the votes since the last one. A side with no votes (no ranging
        taken inside the cell yet: a half-size cell leaves room for about one) is, with
        no periods of evidence, a wall as last confirmed, or open if its sensor has
        begun to read an opening that is not yet confirmed."""
        tof = readings.tof_mm
        walls = []
        if "front" in tof:
            if at_centre:
                now = self._confirmed_or(FRONT, tof["front"] < self.front_centre_wall_mm)
                walls.append((FRONT, now, 1))
            else:
                walls.append((FRONT, *self._front_at_sense(tof["front"], sense_m)))
        for side, name in ((LEFT, "left"), (RIGHT, "right")):
            if name not in tof:
                continue
            now = self._confirmed_or(side, tof[name] < self.side_wall_mm)
            if at_centre:
                walls.append((side, now, 1))
            elif self.side_votes[side].periods:
                walls.append(self._decided(self.side_votes[side], SIDE_WALL_SHARE, side, now))
            else:  # no ranging inside the cell yet: an opening begun is one, unconfirmed
                walls.append((side, now and self._open_since[side] is None, 0))
        return walls

    def _front_at_sense(self, front_mm: int, sense_m: float) -> tuple[bool | None, int]:
        """The far wall of the cell entered, at the sense point ``sense_m`` along the
        straight, by where the front rangings since the last one put it: (present,
        periods of evidence), present None when every ranging was lost."""
        limit_m = sense_m + self.front_wall_mm / MM_PER_M
        split_m = limit_m - (0.5 - FRONT_WALL_PLAUSIBLE_CELLS) * self.cell_m
        votes, wall_rangings, open_rangings, lost = Votes(), set(), set(), False
        for where, at_least, ranging in self.front_seen:
            if where == math.inf:  # a lost ranging places no wall, nor an opening
                lost = True
            elif split_m <= where < limit_m:
                continue  # a cone split between the far posts and the wall beyond
            elif not (at_least and where < limit_m):  # else it may be a side wall
                votes.add(where < limit_m)
                (wall_rangings if where < limit_m else open_rangings).add(ranging)
        if lost and not votes.periods:
            return None, 0
        _, present, periods = self._decided(votes, FRONT_WALL_SHARE, FRONT,
                                            front_mm < self.front_wall_mm)
        if present and wall_rangings and len(wall_rangings) < FRONT_WALL_RANGINGS:
            if open_rangings:
                return False, 0  # another ranging saw past it: open, and unsure
            periods = min(periods, 1)  # one ranging's word: doubtful
        return present, periods

    def sees_wall(self, sensor: int) -> bool:
        """This period's reading of ``sensor`` is of a wall of this cell."""
        return self._seen_now[sensor] is True

    def _confirmed_or(self, sensor: int, now: bool) -> bool:
        confirmed = self.confirmed[sensor]
        return now if confirmed is None else confirmed

    @staticmethod
    def _decided(votes: Votes, share: float, turn: int, now: bool) -> tuple[int, bool, int]:
        seen = votes.decide(share)
        return (turn, now, 1) if seen is None else (turn, seen, votes.periods)

    def restart_votes(self, passing: bool = False) -> None:
        """Start the votes of the next cell: at a sense point (``passing``: the side
        votes of the cell entered go on as it is passed), or on a new straight."""
        self.passed = (PassedCell(self.side_votes, self._zone_t, self._zone_crossed)
                       if passing and self._zone_t is not None else None)
        self.side_votes = {LEFT: Votes(), RIGHT: Votes()}
        self._zone_t: float | None = None
        self._short_of_zone = self._zone_crossed = False
        self.front_seen = []

    def trusted_front(self, readings: Readings) -> int | None:
        """A fresh front ranging in the window trusted to place a stop, or None."""
        front = readings.tof_mm.get("front")
        low, high = self.front_window_mm
        if self.front_fresh and front is not None and low < front < high:
            return front
        return None

    def side_offset(self, readings: Readings) -> tuple[str, float, tuple[int, int]]:
        """Which side walls are close enough to centre on (BOTH, LEFT_WALL, RIGHT_WALL
        or NO_WALL), the offset from the centre line they give (mm, + right of the
        line... as the wall PID's error), and the two side readings. Two readings
        that do not add up to the passage's width are not of two walls: one of them
        is of a post or of a wall beyond an opening, and neither is centred on."""
        tof = readings.tof_mm
        left, right = tof.get("left", NO_READING_MM), tof.get("right", NO_READING_MM)
        has_left, has_right = left < self.side_centering_mm, right < self.side_centering_mm
        nominal = self.side_nominal_mm
        if has_left and has_right:
            if abs(left + right - 2 * nominal) > self.both_walls_tolerance_mm:
                return NO_WALL, 0.0, (left, right)
            return BOTH, (right - left) / 2, (left, right)
        if has_left:
            return LEFT_WALL, nominal - left, (left, right)
        if has_right:
            return RIGHT_WALL, right - nominal, (left, right)
        return NO_WALL, 0.0, (left, right)

    def clear_of_posts(self, travelled: float, next_sense_m: float,
                       speed_mps: float = 0.0) -> bool:
        """Were the side sensors well inside a cell for the whole of their last ranging,
        ``travelled`` metres along a straight whose next sense point is ``next_sense_m``,
        at ``speed_mps``? Near a cell boundary, where a wall may begin or end, their
        beams (25 degrees wide) catch the post's edge; and a ranging is of the window
        before it (a VL6180X's 27 ms is 18 mm of a speedrun at 0.67 m/s), so the start
        of that window must be clear too."""
        c = self.cell_m
        boundary = next_sense_m - self.sense_offset_m  # of the cell ahead, from the start
        along = (travelled + self.side_sensor_x_m - boundary) % c
        window_m = speed_mps * self.side_hold_s
        return POST_CLEARANCE_CELLS * c < along - window_m and along < (
            1 - POST_CLEARANCE_CELLS) * c
