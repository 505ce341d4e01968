"""The mouse firmware: the FSM that ties the layers together, as the design describes it.

``setup()`` initializes the maze memory and the layers; every ``loop()`` then
reads the sensors into the odometry and the wall sensing and runs the design's
five steps:

1. Check SW41: pressed while IDLE, back at the start with the goal found,
   starts the SPEEDRUN.
2. Update wall tracking: on entering a cell (decided by the forward encoder
   counts) log its walls if it was unvisited, check whether it is a goal cell,
   and decide the next move by floodfill (the planner).
3. Update the PIDs and 4. the motors: the motion layer drives the move under
   way (the wall-centering PID from the side ToF sensors, the encoder PID on the
   count difference) and the FSM reacts when the move queue runs dry. The FSM
   state follows the move: DRIVE on a straight, ROTATE in a turn (in place where
   the mouse must stop anyway, smooth at speed on the way), SPEEDRUN (srDriving,
   srTurning) in the race.
5. Update the OLED: state, cardinal direction, goal found.

It sees only :class:`~controllers.hal.Readings` and returns a
:class:`~controllers.hal.Command`; distances are metres inside, millimetres
only where the readings arrive. docs/firmware.md shows the layers.
"""

from __future__ import annotations

import math
import statistics

from .config import (
    ALONG_RESYNC_DEADBAND_CELLS,
    ALONG_RESYNC_LIMIT_CELLS,
    ALONG_RESYNC_RANGINGS,
    BACK_OFF_MIN_CELLS,
    BACK_OFF_PWM_ABOVE_MIN,
    BLIND_OPENING_CHECK_PERIODS,
    CHECK_MIN_PERIODS,
    DOUBTFUL_PERIODS,
    FIRST_PERIOD_S,
    FRONT_MARK_RANGINGS,
    FRONT_MARK_SPAN_CELLS,
    GYRO_CALIBRATION_S,
    KNOWN_RUN_MIN_CELLS,
    MM_PER_M,
    OPEN_STRETCH_CELLS,
    PASS_WALL_SHARE,
    SIDE_WALL_SHARE,
    STALL_COUNTS,
    STALL_S,
    TOF_SILENT_S,
    TOF_SILENT_SHARE,
    WALL_AHEAD_AGREE_CELLS,
    WALL_AHEAD_MARGIN_CELLS,
    WALL_AHEAD_RANGINGS,
    WEAK_OPENING_PERIODS,
    WEAK_WALL_CHECK_PERIODS,
    WHEEL_HELD_MIN_COUNTS,
    WHEEL_HELD_SHARE,
    FirmwareConfig,
    Geometry,
)
from .hal import (
    CELEBRATE,
    DONE,
    DRIVE,
    EXPLORE,
    FAILED,
    IDLE,
    NO_RANGING_MM,
    PHASES,
    RACE,
    RETURN,
    ROTATE,
    SEARCH_PHASES,
    SPEEDRUN,
    SR_DRIVING,
    SR_TURNING,
    WAIT,
    Command,
    Readings,
    Telemetry,
)
from .motion import BackOff, Celebration, Motion, SmoothTurn, Spin, Straight
from .odometry import Odometry
from .planner import ARRIVED, Planner
from .sensing import FRONT, LEFT, RIGHT, WallSensing
from .steering import Steering
from .wallmap import HEADING_NAMES, SOUTH, WEST, WallMap, step, wall_key

__all__ = ["CELEBRATE", "DONE", "DRIVE", "EXPLORE", "FAILED", "IDLE", "PHASES", "RACE",
           "RETURN", "ROTATE", "SPEEDRUN", "SR_DRIVING", "SR_TURNING", "WAIT",
           "FirmwareConfig", "Geometry", "MouseFirmware"]

STALL_WATCHED = (Straight, SmoothTurn, Spin, Celebration)
"""The moves the stall watch looks after."""
STALL_WATCHED_PHASES = (*SEARCH_PHASES, RACE)


class MouseFirmware:
    """The firmware of the design's mouse. ``setup`` then ``loop`` each control period."""

    def __init__(self, config: FirmwareConfig | None = None):
        self.setup(config or FirmwareConfig())

    def setup(self, config: FirmwareConfig) -> None:
        self.config = config
        g = config.geometry
        self.walls = WallMap(g.maze_width, g.maze_height)
        self.odometry = Odometry(g)
        self.sensing = WallSensing(config)
        self._sampled_straight: Straight | None = None
        self._passing: tuple[tuple[int, int], int] | None = None
        """The cell being passed and the heading: its side walls are checked."""
        self._walls_ahead = 0
        """Fresh front rangings in a row that put a wall at the end of this cell, at one
        place (WALL_AHEAD_AGREE_CELLS)."""
        self._wall_ahead_m = 0.0
        """Where along its straight the last of them put the wall."""
        self.walls_corrected = 0
        """Side walls a whole pass found otherwise than believed."""
        self.stalls = 0
        """Times it was blocked driving, and backed off."""
        self.turn_stalls = 0
        """Of the stalls, those in a turn (smooth or in place)."""
        self._doubtful: dict[tuple[int, int, int], tuple[tuple[int, int], int]] = {}
        """Walls believed on too little evidence (no votes at the sense point, one front
        ranging, a wall ahead from two rangings or a stall), by wall: the first to be
        doubted when the floodfill finds no path."""
        self.walls_doubted = 0
        """Walls forgotten because without them there was no path."""
        self._doubted: set[tuple[int, int, int]] = set()
        """Walls forgotten once for want of a path: seen again, they are believed."""
        self.along_resyncs = 0
        """Times a front ranging moved the cells along a straight."""
        self._unsure_openings: set[int] = set()
        """Directions out of the cell just entered that are open on no votes (seen at
        the sense point only, or not yet): the mouse stops and turns in place there
        rather than turning smoothly into what may be a wall."""
        self._weak_openings: dict[tuple[int, int, int], int] = {}
        """Side openings believed on few votes, and on how many control periods of them,
        until the pass of their cell has its say (as doubtful walls, they give way to a
        short one)."""
        self._turning_into: tuple[Straight, int, int] | None = None
        """A smooth turn decided at the sense point and not yet begun: (the straight
        that turns, quarter turns clockwise, the side sensor of that side)."""
        self.turns_called_off = 0
        """Smooth turns not begun: the side they turned into read a wall first."""
        self._stall_since: float | None = None
        self._stall_counts = (0, 0)
        self._stall_expected = [0.0, 0.0]
        """Counts each wheel's duties would have turned it, free, since _stall_since."""
        self._counts_per_pwm_s = g.counts_per_wheel_rev / (2 * math.pi * config.pwm_per_wheel_rad_s)
        self.steering = Steering(config, self.odometry, self.sensing)
        self.motion = Motion(config, self.odometry, self.sensing, self.steering)
        self.planner = Planner(config, self.walls, self.odometry, self.motion.stats,
                               self.motion.turn_size_m, self.motion.race_turn_pwm)
        self.goal_reached = False
        self.message = ""
        self._homing = False
        """Turning to face the start heading before waiting for SW41."""
        self._last_t: float | None = None
        self._first_loop = True
        self._ranged_share = 0.0
        """The share of recent control periods in which some ToF part ranged something."""
        self._ranged_t = 0.0
        self._oled: tuple[str, ...] = ()
        self._oled_key: tuple | None = None
        """What the OLED lines were made of, last time."""

    # -- the FSM state -----------------------------------------------------------

    @property
    def state(self) -> str:
        """IDLE, DRIVE, ROTATE or SPEEDRUN: what the move under way makes it."""
        move = self.motion.current
        if move is None:
            return IDLE
        if self.planner.phase == RACE:
            return SPEEDRUN
        return DRIVE if isinstance(move, Straight) else ROTATE

    @property
    def sr_state(self) -> str:
        """srDriving or srTurning in SPEEDRUN, else empty."""
        if self.state != SPEEDRUN:
            return ""
        return SR_DRIVING if isinstance(self.motion.current, Straight) else SR_TURNING

    @property
    def phase(self) -> str:
        return self.planner.phase

    # -- the loop ----------------------------------------------------------------

    def loop(self, readings: Readings) -> Command:
        readings = self.sensing.square(readings)
        dt = self._read(readings)
        if (self._first_loop and self.config.geometry.has_gyro
                and self.odometry.t < GYRO_CALIBRATION_S):
            # still at power-on while the gyro's offset is measured, as builders do
            self._oled = (self.state, "gyro: still")
            return Command(oled=self._oled)
        if self._first_loop:
            self._first_loop = False
            if self.phase != WAIT:  # a remembered map waits for SW41 at once
                self._log_walls(readings, at_centre=True)
                self._decide_at_centre()
        # 1. SW41
        if readings.button and self.state == IDLE and self.goal_reached and self.phase == WAIT:
            self._start_speedrun()
        # 2. wall tracking: a new cell by the forward encoder counts
        if isinstance(self.motion.current, Straight):
            self._track_cells(readings)
        # 3. PIDs and 4. motors, by the move under way; the FSM goes on when it ends
        left, right = self.motion.update(readings, dt)
        if self.phase in STALL_WATCHED_PHASES:
            self._watch_for_stall(left, right, dt)
            self._watch_for_rangings(readings)
        if self.motion.idle:
            self._after_moves()
        # 5. OLED
        self._oled = self.oled_lines()
        return Command(pwm_left=left, pwm_right=right, oled=self._oled)

    def _read(self, readings: Readings) -> float:
        """The clock, the encoders and the ToF into the layers; the control period."""
        self.odometry.update(readings)
        self.sensing.update(readings)
        t = self.odometry.t
        dt = t - self._last_t if self._last_t is not None else FIRST_PERIOD_S
        self._last_t = t
        return dt if dt > 0 else FIRST_PERIOD_S

    def oled_lines(self) -> tuple[str, ...]:
        """State, cardinal direction, goal found, and the message if there is one."""
        state = self.state
        key = (state, self.motion.current.__class__, self.odometry.heading, self.goal_reached,
               self.message)
        if key == self._oled_key:  # the common case: the same lines as last period
            return self._oled
        self._oled_key = key
        state = state if state != SPEEDRUN else f"{SPEEDRUN} {self.sr_state}"
        lines = (state, f"dir {HEADING_NAMES[self.odometry.heading]}",
                 "goal: found" if self.goal_reached else "goal: not yet")
        return (*lines, self.message) if self.message else lines

    # -- cells and walls -----------------------------------------------------------

    def _track_cells(self, readings: Readings) -> None:
        straight, odo = self.motion.current, self.odometry
        travelled = odo.travelled(straight.ref)
        front = self.sensing.trusted_front(readings)
        if front is not None:  # taken over the window since the last fresh ranging
            window_start = straight.last_front_m
            straight.front_rangings.append(
                (front, travelled if window_start is None else (window_start + travelled) / 2))
        self._resync_along(readings, straight, travelled)
        if self.state == DRIVE and self.phase != RACE and straight.turn_m is None:
            self._wall_ahead_check(readings, straight, travelled)
        if self.state == DRIVE and self.phase != RACE:
            self._wall_gone_check(readings, straight, travelled)
        # the search's straights, and the speedrun's staircase steps, driven as the search's
        if ((self.state == DRIVE or not straight.by_heading)
                and (straight.stop_m is not None or straight.turn_m is not None)):
            self._front_correction(straight, travelled)
        if self.phase != RACE:
            if straight is not self._sampled_straight:  # votes are along one straight
                self._sampled_straight = straight
                self._check_passed_walls(ended=True)  # the last one's, cut by a turn
                self.sensing.restart_votes()
                self._passing = None
            self.sensing.sample(readings, travelled, straight.next_sense_m, odo.t,
                                odo.heading_error(), odo.lateral.offset_m)
            self._check_passed_walls()
            if self._turning_into is not None:
                self._check_turn_side(straight, travelled)
        if travelled < straight.next_sense_m:
            return
        sense_m = straight.next_sense_m
        straight.next_sense_m += self.config.geometry.cell_m
        ahead = step(odo.cell, odo.heading)
        if not self.walls.contains(ahead):
            # the counts say it drove through the outer wall: it is lost
            self._fail("LOST")
            return
        odo.cell = ahead
        self.planner.cell_moves += 1
        if self.phase == RACE:  # no wall logging: the path is planned
            return
        self._unsure_openings.clear()
        if odo.cell not in self.walls.visited:
            self._log_walls(readings, at_centre=False, sense_m=sense_m)
        elif not self.walls.known(odo.cell):  # a wall doubted since: look again
            self._log_walls(readings, at_centre=False, sense_m=sense_m, revisit=True)
        self.sensing.restart_votes(passing=True)
        self._passing = (odo.cell, odo.heading)
        if odo.cell in self.planner.goal_set:
            self.goal_reached = True
        self._decide_on_entry(travelled)

    def _wall_ahead_check(self, readings: Readings, straight: Straight,
                          travelled: float) -> None:
        """The front sensor sees a wall at the end of this cell that the map has open
        (a misread, or a wall not yet seen): believe it after two fresh rangings put it
        at one place, and stop at the cell's centre to decide again, instead of driving
        into it."""
        odo, sensing = self.odometry, self.sensing
        front = readings.tof_mm.get("front")
        if (front is None or not sensing.front_fresh
                or self.walls.wall(odo.cell, odo.heading) is True):
            return
        cell_m = self.config.geometry.cell_m
        boundary_m = self._centre_m(straight) + cell_m / 2
        to_wall_mm = (boundary_m - travelled) * MM_PER_M - sensing.front_to_boundary_mm
        if to_wall_mm - front > -WALL_AHEAD_MARGIN_CELLS * cell_m * MM_PER_M:
            wall_m = travelled + front / MM_PER_M  # where along the straight it is
            if (self._walls_ahead and abs(wall_m - self._wall_ahead_m)
                    > WALL_AHEAD_AGREE_CELLS * cell_m):
                self._walls_ahead = 0  # not the wall the last ranging saw
            self._walls_ahead += 1
            self._wall_ahead_m = wall_m
        else:
            self._walls_ahead = 0
        if self._walls_ahead < WALL_AHEAD_RANGINGS:
            return
        self._walls_ahead = 0
        self._believe_inferred_wall(odo.cell, odo.heading)
        centre_m = self._centre_m(straight)
        if straight.stop_m is None or straight.stop_m > centre_m:
            self.motion.stop_at(max(centre_m, travelled))

    def _check_turn_side(self, straight: Straight, travelled: float) -> None:
        """Between the sense point and a smooth turn's start, a reading of a wall of
        this cell on the side the turn goes into (the opening decided on was a ranging
        or two lost near the posts) calls the turn off: the wall is believed, and the
        mouse stops at the centre to decide again (where a whole pass's votes have the
        last word on it)."""
        watched, turn, side = self._turning_into
        if watched is not straight or straight.turn_m is None or travelled >= straight.turn_m:
            self._turning_into = None
            return
        if not self.sensing.sees_wall(side):
            return
        self._turning_into = None
        self.turns_called_off += 1
        odo = self.odometry
        self._believe_inferred_wall(odo.cell, (odo.heading + turn) % 4)
        self.motion.stop_instead_of_turning(self._centre_m(straight))

    def _resync_along(self, readings: Readings, straight: Straight,
                      travelled: float) -> None:
        """A fresh front ranging of the wall believed ahead, near enough that its cone
        misses the side walls, says where the cells lie along the straight. The turn
        the straight came out of may have left the mouse further off than its odometry
        knows: when rangings in a row agree, the cells move by the least of their
        errors beyond the deadband, never back past the sense point last crossed."""
        front = readings.tof_mm.get("front")
        if front is None or not self.sensing.front_fresh:
            return
        window_start, straight.last_front_m = straight.last_front_m, travelled
        errors = straight.along_errors
        error = None if window_start is None else self._front_wall_error(
            front, straight, (window_start + travelled) / 2)
        if error is None or (errors and error * errors[-1] <= 0):
            errors.clear()
        if error is None:
            return
        errors.append(error)
        if len(errors) < ALONG_RESYNC_RANGINGS:
            return
        shift = min(errors, key=abs)
        errors.clear()
        last_sense_m = straight.next_sense_m - self.config.geometry.cell_m
        straight.shift_cells(self.odometry, min(shift, travelled - last_sense_m))
        self.along_resyncs += 1

    def _front_wall_error(self, front_mm: int, straight: Straight,
                          ranged_m: float) -> float | None:
        """How much further (m) than the odometry puts it the front ranging puts the wall
        believed ahead, beyond the deadband, for a ranging taken ``ranged_m`` along the
        straight (the middle of its window: the part averages over it). None within the
        deadband, beyond the limit (another wall), with a wall ahead not yet known, or
        a ranging too near to trust or far enough to be of a side wall."""
        odo, cell_m = self.odometry, self.config.geometry.cell_m
        if not (self.config.front_reliable_mm < front_mm < self.sensing.front_clear_mm(
                odo.heading_error(), odo.lateral.offset_m)):
            return None
        boundary_m = self._centre_m(straight) + cell_m / 2
        cell = odo.cell
        while (wall := self.walls.wall(cell, odo.heading)) is False:
            cell = step(cell, odo.heading)
            boundary_m += cell_m
        if wall is None:
            return None
        expected_m = boundary_m - ranged_m - self.sensing.front_to_boundary_mm / MM_PER_M
        error = front_mm / MM_PER_M - expected_m
        deadband = ALONG_RESYNC_DEADBAND_CELLS * cell_m
        if not deadband < abs(error) <= ALONG_RESYNC_LIMIT_CELLS * cell_m:
            return None
        return math.copysign(abs(error) - deadband, error)

    def _wall_gone_check(self, readings: Readings, straight: Straight,
                         travelled: float) -> None:
        """A wall ahead believed on one ranging's word (doubtful: a crosstalk return
        among lost rangings) that a fresh ranging sees past, in range and beyond it by
        WALL_AHEAD_MARGIN_CELLS, is open, as it would have been had that ranging come
        before the sense point: nothing stands nearer than a ranging reaches
        (alljapan-016-1995-exp-fin, contest world, seed 2: an 81 mm return between two
        lost rangings, the wall 670 mm on). The next decision replans."""
        odo, sensing = self.odometry, self.sensing
        front = readings.tof_mm.get("front")
        key = wall_key(odo.cell, odo.heading)
        if (front is None or front in NO_RANGING_MM or not sensing.front_fresh
                or key not in self._doubtful or self.walls.wall(odo.cell, odo.heading) is not True):
            return
        cell_m = self.config.geometry.cell_m
        boundary_m = self._centre_m(straight) + cell_m / 2
        to_wall_mm = (boundary_m - travelled) * MM_PER_M - sensing.front_to_boundary_mm
        if front - to_wall_mm > WALL_AHEAD_MARGIN_CELLS * cell_m * MM_PER_M:
            self.walls.set_wall(odo.cell, odo.heading, False)
            del self._doubtful[key]
            self.walls_corrected += 1

    def _centre_m(self, straight: Straight) -> float:
        """How far along ``straight`` the centre of the cell the mouse is in lies."""
        return (straight.next_sense_m - self.sensing.sense_offset_m
                - self.config.geometry.cell_m / 2)

    def _watch_for_stall(self, left: int, right: int, dt: float) -> None:
        """Driving and the encoders stand still, or one wheel turns far less than its
        duty drives it: the mouse is pushing against a wall or a post. On a straight
        it read the wall ahead as open: believe a wall at the end of the cell if it is
        past the centre. In a turn (its nose or a corner wedged against a wall it cut
        too close, or turned into), or a smooth turn that goes on far longer than a
        turn takes, its wheels slipping: the turn is given up. Either way it backs off,
        towards the centre, and decides again. A celebration held spins back the way
        it came (held that way too, it is a turn given up). In the speedrun it has
        crashed: the motors stop, and the run ends, reported, rather than pushing on."""
        move, odo = self.motion.current, self.odometry
        if move.__class__ is SmoothTurn and move.held(self.motion):
            self._stall_since = None
            self._stalled(move)
            return
        # a straight drives with both motors forward, a turn with either one
        drive = min(left, right) if move.__class__ is Straight else max(abs(left), abs(right))
        if move.__class__ not in STALL_WATCHED or drive <= self.config.min_pwm:
            self._stall_since = None
            return
        counts = odo.encoders
        if self._stall_since is None:
            self._start_stall_window(counts)
            return
        moved = (abs(counts[0] - self._stall_counts[0]), abs(counts[1] - self._stall_counts[1]))
        expected = self._stall_expected
        for side, duty in enumerate((left, right)):
            expected[side] += max(0, abs(duty) - self.config.min_pwm) * dt * self._counts_per_pwm_s
        if (moved[0] + moved[1]) / 2 >= STALL_COUNTS and not any(
                e >= WHEEL_HELD_MIN_COUNTS and m < WHEEL_HELD_SHARE * e
                for m, e in zip(moved, expected)):
            if odo.t - self._stall_since >= STALL_S:
                self._start_stall_window(counts)  # both wheels turned as driven: a new look
            return
        if odo.t - self._stall_since < STALL_S:
            return
        self._stall_since = None
        self._stalled(move)

    def _stalled(self, move) -> None:
        """The move under way is held: back off and decide again, or, racing, crashed."""
        odo = self.odometry
        self.stalls += 1
        if move.__class__ is Celebration and move.held(self.motion):
            self.turn_stalls += 1
            return
        if self.phase == RACE:
            self._fail("CRASHED")
            return
        cell_m = self.config.geometry.cell_m
        back_m = BACK_OFF_MIN_CELLS * cell_m
        if move.__class__ is Straight:
            travelled = odo.travelled(move.ref)
            centre_m = self._centre_m(move)
            if travelled > centre_m and self.walls.wall(odo.cell, odo.heading) is not True:
                self._believe_inferred_wall(odo.cell, odo.heading)
            back_m = max(travelled - centre_m, back_m)
        else:  # a turn's cell offsets no longer hold: it decides again from the centre
            self.turn_stalls += 1
            self.motion.ahead_m = 0.0
        self.motion.clear()
        self.motion.run(BackOff(back_m, self.config.min_pwm + BACK_OFF_PWM_ABOVE_MIN))

    def _believe_inferred_wall(self, cell: tuple[int, int], direction: int) -> None:
        """A wall ahead the map had open, believed from two rangings or from a stall (the
        mouse may have been held by a post): doubted first when there is no path, unless
        it was doubted once already and is seen again."""
        self.walls.set_wall(cell, direction, True)
        self.walls_corrected += 1
        key = wall_key(cell, direction)
        if key not in self._doubted:
            self._doubtful[key] = (cell, direction)

    def _watch_for_rangings(self, readings: Readings) -> None:
        """A mouse whose ToF parts range almost nothing while it explores or races (none
        connected, or all pointing at the floor or the sky: a crosstalk return now and
        then) cannot see a wall: once the share of control periods with a ranging,
        averaged over TOF_SILENT_S, falls below TOF_SILENT_SHARE, it stops, reporting NO
        TOF, rather than feeling its way by the stall watch."""
        ranged = any(mm not in NO_RANGING_MM for mm in readings.tof_mm.values())
        t = self.odometry.t
        share = min(1.0, (t - self._ranged_t) / TOF_SILENT_S)
        self._ranged_t = t
        self._ranged_share += share * (ranged - self._ranged_share)
        if t > TOF_SILENT_S and self._ranged_share < TOF_SILENT_SHARE:
            self._fail("NO TOF")

    def _start_stall_window(self, counts: tuple[int, int]) -> None:
        self._stall_since, self._stall_counts = self.odometry.t, counts
        self._stall_expected = [0.0, 0.0]

    def _check_passed_walls(self, ended: bool = False) -> None:
        """A cell passed from end to end, or (``ended``) the straight ended in it, at its
        centre or in a turn: its side walls as the pass saw them correct what was
        believed (a misread on the way in, or on an earlier visit): a wall on a majority
        of its periods (PASS_WALL_SHARE), an opening on a share below SIDE_WALL_SHARE, as
        on the way in. A pass cut short still has every period its side sensors spent
        in the cell clear of the posts, which outnumber the first few (a post's edge, or
        the wall of the cell before, lingering in a ranging's window)."""
        passed = self.sensing.passed
        if passed is None or not (passed.done or ended) or self._passing is None:
            return
        cell, heading = self._passing
        self.sensing.passed, self._passing = None, None
        for side, votes in passed.votes.items():
            seen = votes.decide(SIDE_WALL_SHARE)
            direction = (heading + side) % 4
            key = wall_key(cell, direction)
            # believed on little, or on a spurious ranging's votes
            opening_periods = self._weak_openings.pop(key, None)
            weak_opening = opening_periods is not None
            weak = key in self._doubtful or weak_opening or votes.retracted
            if opening_periods == 0:
                if not votes.periods:
                    # guessed on the way in and not seen in the pass either: unknown, so
                    # that the search and the proof look at it again
                    self.walls.set_wall(cell, direction, None)
                    continue
                needed = BLIND_OPENING_CHECK_PERIODS
            else:
                needed = WEAK_WALL_CHECK_PERIODS if weak else CHECK_MIN_PERIODS
            # an opening believed on next to nothing closes as the way in closes one
            closing_share = SIDE_WALL_SHARE if weak_opening else PASS_WALL_SHARE
            if votes.periods < needed or seen and not votes.decide(closing_share):
                continue
            self._doubtful.pop(key, None)  # a long look: no doubt
            if self.walls.wall(cell, direction) is not seen:
                self.walls.set_wall(cell, direction, seen)
                self.walls_corrected += 1

    def _front_correction(self, straight: Straight, travelled: float) -> None:
        """Stopping, or turning, before a known front wall: trust the front ToF while it
        is in range.

        Each ranging gives a mark from its reading and where the mouse was while it was
        taken (the middle of the part's ranging window, as the part averages over it),
        so that a ranging from just before the wall became known (a half-size cell
        leaves little room after the sense point) still counts. The end is placed at
        the median of the last FRONT_MARK_RANGINGS marks, of rangings taken within
        FRONT_MARK_SPAN_CELLS of where the mouse now is (``travelled`` along the
        straight): one ranging's noise, or a crosstalk ranging, does not move it alone,
        and one taken a cell before does not move it at all, even when it is the last
        trusted one (japan2010hes, contest world, seed 9: a crosstalk ranging three cells
        before a dead end, the only front ranging trusted since, placed the stop 0.24 m
        behind the mouse, which drove back along the straight and was lost).

        A ranging taken where the stop as placed puts the wall nearer than the part's
        reliable range does not move the stop on: there the part reads long as often
        as short (ideal world with twice the noise: hk90's stop, reached and 1 mm off,
        was moved 18 mm on by one such ranging, into the wall)."""
        odo, sensing = self.odometry, self.sensing
        if not straight.front_rangings or self.walls.wall(odo.cell, odo.heading) is not True:
            return
        span_m = FRONT_MARK_SPAN_CELLS * self.config.geometry.cell_m
        recent = [(front, ranged_m) for front, ranged_m
                  in straight.front_rangings[-FRONT_MARK_RANGINGS:]
                  if travelled - ranged_m <= span_m]
        if not recent:
            return
        end_m = statistics.median(ranged_m + (front - sensing.front_at_centre_mm) / MM_PER_M
                                  for front, ranged_m in recent)
        stop_m, ranged_m = straight.stop_m, recent[-1][1]
        if stop_m is not None and end_m > stop_m:
            expected_mm = sensing.front_at_centre_mm + (stop_m - ranged_m) * MM_PER_M
            if expected_mm <= sensing.front_window_mm[0]:
                return
        self.motion.place_end(end_m)

    def _log_walls(self, readings: Readings, at_centre: bool,
                   sense_m: float | None = None, revisit: bool = False) -> None:
        """logCurrentWalls: the current cell's front, left and right walls from the ToF.
        ``revisit``: a cell logged before, with a wall doubted since: only the walls
        unknown are logged."""
        cell, heading = self.odometry.cell, self.odometry.heading
        for turn, present, periods in self.sensing.cell_walls(readings, at_centre, sense_m):
            if present is None:  # not seen: left as it was, to be seen from nearer
                continue
            direction = (heading + turn) % 4
            known = self.walls.wall(cell, direction)
            # a wall already seen from the other side gives way only to a longer look
            if known is None or not revisit and (known is present
                                                 or periods >= CHECK_MIN_PERIODS):
                self.walls.set_wall(cell, direction, present)
                key = wall_key(cell, direction)
                if (present and periods < DOUBTFUL_PERIODS and not at_centre
                        and key not in self._doubted):
                    self._doubtful[key] = (cell, direction)
                elif periods >= DOUBTFUL_PERIODS or not present:
                    self._doubtful.pop(key, None)
                if not (present or periods or at_centre):
                    self._unsure_openings.add(direction)
                if not (present or at_centre) and periods < WEAK_OPENING_PERIODS and turn != FRONT:
                    self._weak_openings[key] = periods
        if not at_centre:  # it came in from behind
            self.walls.set_wall(cell, (heading + 2) % 4, False)
        self.walls.visit(cell)

    # -- decisions -------------------------------------------------------------------

    def _decide_on_entry(self, travelled: float) -> None:
        """In a new cell while driving: carry straight on, turn smoothly round its
        centre, or stop there."""
        direction = self.planner.next_direction()
        heading = self.odometry.heading
        if direction == heading:
            self._hurry_through_known_run()
            return
        centre_m = travelled + self.config.geometry.cell_m / 2 - self.sensing.sense_offset_m
        turn = (direction - heading) % 4 if isinstance(direction, int) else 0
        if turn in (1, 3) and self.motion.arc_profile and direction not in self._unsure_openings:
            self.planner.log_turn(turn)
            straight = self.motion.current
            self.motion.turn_at(centre_m, turn, then=self._search_straight())
            self._turning_into = (straight, turn, RIGHT if turn == 1 else LEFT)
            return
        self.motion.stop_at(centre_m)

    def _hurry_through_known_run(self) -> None:
        """Driving straight on: through the known run ahead (``search_known_speed_mps``)
        faster, back at the search's speed by the decision in the first cell past it."""
        pwm = self.config.known_run_pwm()
        if pwm is None or self.state != DRIVE:
            return
        run = self.planner.known_run()
        odo = self.odometry
        # through an open stretch only the posts check the encoders' heading: as the
        # speedrun, a mouse without a gyro keeps the search's speed there
        if run >= KNOWN_RUN_MIN_CELLS and (
                self.config.geometry.has_gyro
                or self.walls.open_stretch(odo.cell, odo.heading, run) < OPEN_STRETCH_CELLS):
            straight = self.motion.current
            self.motion.hurry(straight.next_sense_m + run * self.config.geometry.cell_m, pwm)

    def _decide_at_centre(self) -> None:
        """Stopped at a cell centre: arrive, turn, or drive on."""
        self._check_passed_walls(ended=True)
        direction = self._direction_or_doubt()
        if direction is None:
            self._fail("NO PATH")
            return
        if direction == ARRIVED:
            self._arrive()
            return
        turn = (direction - self.odometry.heading) % 4
        if turn:
            self.planner.log_turn(turn)
            self.motion.run(Spin(turn), self._search_straight())
        else:
            self.motion.run(self._search_straight())

    def _search_straight(self) -> Straight:
        return Straight(self.config.base_pwm, self.config.accel_pwm_per_s)

    def _after_moves(self) -> None:
        """The move queue has run dry: what follows depends on the phase."""
        if self.phase == RACE:
            self.planner.phase = DONE
            self.message = "speedrun done"
        elif self.phase in SEARCH_PHASES:
            if self._homing:
                self._wait_for_button()
            else:
                self._decide_at_centre()

    def _arrive(self) -> None:
        if self.planner.leg is None:
            self._finish_search()
            return
        leg = self.planner.end_leg()
        if leg.target == "goal":
            self.goal_reached = True
        if leg.celebrate:
            self.planner.phase = CELEBRATE
            self.motion.run(Celebration(seconds=self.config.celebration_s))
            return
        if leg.target == "start" and self.planner.leg is None:
            self._finish_search()
            return
        self._decide_at_centre()

    def _direction_or_doubt(self) -> int | None | str:
        """The next direction. With no path with every wall believed, the walls that may
        be wrong are forgotten (unknown again, to be looked at) and the plan made again:
        first those believed on too little evidence; then, on a leg that explores (an
        unknown wall open), those that close off the cells the mouse can reach, which
        hold any wall misread or put a cell off by the odometry that blocks the way.
        A wall is forgotten so once at most: seen again, it is believed, and with
        nothing left to doubt there is no path."""
        direction = self.planner.next_direction()
        if direction is None and self._doubtful:
            self._doubt(list(self._doubtful.values()))
            self._doubtful.clear()
            direction = self.planner.next_direction()
        leg = self.planner.leg
        if direction is None and leg is not None and leg.optimistic:
            around = self.walls.walls_around(self.walls.reachable(self.odometry.cell, True))
            around = [(cell, d) for cell, d in around if wall_key(cell, d) not in self._doubted]
            if around:
                self._doubt(around)
                direction = self.planner.next_direction()
        return direction

    def _doubt(self, walls: list[tuple[tuple[int, int], int]]) -> None:
        for cell, d in walls:
            if self.walls.wall(cell, d) is True:
                self.walls.set_wall(cell, d, None)
                self.walls_doubted += 1
                self._doubted.add(wall_key(cell, d))

    def _finish_search(self) -> None:
        """Back at the start: face the start heading, then wait IDLE for SW41."""
        turn = (self.config.geometry.start_heading - self.odometry.heading) % 4
        if turn:
            self._homing = True
            self.motion.run(Spin(turn))
        else:
            self._wait_for_button()

    def remember_map(self, horizontal, vertical) -> None:
        """Start from the walls an earlier search left in flash, as builders keep them
        between runs: every cell known, the goal found, IDLE at the start waiting for
        SW41 (a speedrun alone). ``horizontal[y][x]`` is the wall south of cell (x, y) and
        ``vertical[x][y]`` the wall west of it, True a wall (WallMap's layout)."""
        walls = self.walls
        for x in range(walls.width):  # each cell's south and west: the boundary is closed
            for y in range(walls.height):
                walls.set_wall((x, y), SOUTH, bool(horizontal[y][x]))
                walls.set_wall((x, y), WEST, bool(vertical[x][y]))
                walls.visit((x, y))
        self.goal_reached = True
        self.planner.leg_index = len(self.planner.legs)
        self._wait_for_button()

    def _wait_for_button(self) -> None:
        self._homing = False
        self.planner.phase = WAIT
        self.planner.planned_path = tuple(self.planner.speedrun_path() or ())
        self.message = "press SW41" if self.planner.planned_path else "NO PATH"
        if not self.planner.planned_path:
            self._fail("NO PATH")

    def _fail(self, message: str) -> None:
        self.planner.phase = FAILED
        self.message = message
        self.motion.clear()

    def _start_speedrun(self) -> None:
        path = self.planner.speedrun_path()
        if not path:
            self._fail("NO PATH")
            return
        self.planner.planned_path = tuple(path)
        self.planner.phase = RACE
        self.message = ""
        self.motion.run(*self.planner.speedrun_moves(path))

    # -- telemetry ---------------------------------------------------------------------

    def telemetry(self) -> Telemetry:
        odo, planner, steering = self.odometry, self.planner, self.steering
        move, phase = self.motion.current, planner.phase
        # the state properties, inlined: the runner asks every control period
        state = sub_state = ""
        if move is None:
            state = IDLE
        elif phase == RACE:
            state = SPEEDRUN
            sub_state = SR_DRIVING if move.__class__ is Straight else SR_TURNING
        else:
            state = DRIVE if move.__class__ is Straight else ROTATE
        # positional, in the order of Telemetry's fields: the keyword form costs twice
        # as much, and this runs every control period
        return Telemetry(
            state, sub_state, phase, HEADING_NAMES[odo.heading], odo.cell, odo.theta,
            odo.lateral.offset_m, self.goal_reached, self.walls.snapshot(),
            self.walls.visited_snapshot(), planner.flood_snapshot(),
            steering.wall_pid.snapshot(), steering.enc_pid.snapshot(), planner.planned_path,
            self.config.strategy, planner.leg_index, planner.proof_given_up,
            planner.turn_log_snapshot(), self.message, self._oled, odo.pose(),
            self.motion.motor_gains)
