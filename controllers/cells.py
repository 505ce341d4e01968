"""Cell-level orders from another planner: firmware that drives where it is told.

:class:`CellDriver` is the mouse's firmware when an algorithm outside it (an mms
program) does the planning: it takes orders in cells and eighths of a turn,
executes them on the motion layer (straights held on the centre line by the
wall-centering and encoder PIDs, turns in place) and answers what the mouse's
own sensors say about the walls where it stands. It never sees the maze.

Positions are half-cells along both axes: a cell centre (x, y) is
(2x + 1, 2y + 1), a point on a cell boundary has one even coordinate. The
heading is in eighths of a turn clockwise from north (0 N, 2 E, 4 S, 6 W; odd
values are diagonals). Wall lines lie on even half-cell indices: the first wall
ahead is found from the front ToF reading, and a forward order that would
cross it stops short, at the last cell (or half-cell) before it, and reports a
crash, as a careful firmware would.
"""

from __future__ import annotations

import math
from collections import deque

from .config import FIRST_PERIOD_S, MM_PER_M, FirmwareConfig
from .hal import (
    DONE,
    DRIVE,
    EXPLORE,
    IDLE,
    NO_RANGING_MM,
    ROTATE,
    Command,
    Readings,
    Telemetry,
)
from .motion import Motion, Spin, Straight
from .odometry import Odometry
from .sensing import LEFT, RIGHT, WallSensing
from .steering import Steering
from .wallmap import HEADING_NAMES, WallMap

EIGHTHS_PER_TURN = 8
HALF_STEPS = ((0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1))
"""Half-cell step along each of the eight headings (x, y)."""
ACK, CRASH = "ack", "crash"
NO_WALL_AHEAD = math.inf
LINE_SAMPLES = 5
"""Front rangings the first wall ahead is the median of."""
SIDE_SAMPLES = 5
"""Side rangings (standing) a side wall is decided by."""
MIN_SIDE_SAMPLES = 2
SEEN_AHEAD_CELLS = 1.5
"""Front rangings place a wall on a line only this many cells ahead of the centre-stop
distance: up to the far wall of the next cell. A ranging beyond it says only that no
wall is that near."""


def _next_line(half_index: int) -> int:
    """The first wall line (an even half-cell index) strictly ahead of a position."""
    return half_index + 1 if half_index % 2 else half_index + 2


class CellDriver:
    """Firmware for cell-level orders: ``forward(half_steps)``, ``turn(eighths)``, and the
    walls the sensors see. ``loop`` each control period, as any firmware."""

    def __init__(self, config: FirmwareConfig | None = None):
        self.setup(config or FirmwareConfig())

    def setup(self, config: FirmwareConfig) -> None:
        self.config = config
        g = config.geometry
        self.cell_m = g.cell_m
        self.walls = WallMap(g.maze_width, g.maze_height)
        """What the sensors have shown, logged at every stand point."""
        self.odometry = Odometry(g)
        self.sensing = WallSensing(config)
        self.steering = Steering(config, self.odometry, self.sensing)
        self.motion = Motion(config, self.odometry, self.sensing, self.steering)
        self.position = (2 * g.start[0] + 1, 2 * g.start[1] + 1)
        self.heading8 = 2 * g.start_heading
        self.result: str | None = None
        """ACK or CRASH once the last order is done; None while it runs."""
        self.readings: Readings | None = None
        self._lines: deque[float] = deque(maxlen=LINE_SAMPLES)
        """Where the last front rangings put the first wall line ahead (since the last
        turn: a turn changes the axis)."""
        self._sides: deque[tuple[int, int]] = deque(maxlen=SIDE_SAMPLES)
        """The side rangings taken standing since the last order."""
        self._last_sides: tuple[int, int] | None = None
        self._order_halves = 0
        self._planned_halves = 0
        self._sensed_reach = True
        self._last_t: float | None = None
        self._phase = EXPLORE

    # -- orders ----------------------------------------------------------------------

    @property
    def busy(self) -> bool:
        return self.result is None

    def forward(self, half_steps: int, reach: float | None = None) -> None:
        """Drive ``half_steps`` half-cells on, as one straight run; CRASH (without moving)
        on a diagonal or for fewer than one, or (stopping short) before a wall: the
        first one the front ToF sees, or ``reach`` half-cells on when the caller
        knows better (the maze file, for debugging an algorithm apart from sensing)."""
        self._order_halves = half_steps
        self._sensed_reach = reach is None
        reach = self._reach() if reach is None else reach
        if half_steps < 1 or self.heading8 % 2 or reach < 1:
            self.result = CRASH
            return
        self.result = None
        self._sides.clear()
        self._planned_halves = min(half_steps, reach)
        cfg = self.config
        on_boundary = self._ahead() % 2 == 0
        self.motion.run(Straight(cfg.base_pwm, cfg.accel_pwm_per_s,
                                 end_m=self._planned_halves * self.cell_m / 2,
                                 from_m=self.cell_m / 2 if on_boundary else 0.0))

    def turn(self, eighths: int) -> None:
        """Turn in place by ``eighths`` of a turn clockwise (2 a right angle, -1 left 45)."""
        self.result = None
        self._lines.clear()
        self._sides.clear()
        target = (self.heading8 + eighths) % EIGHTHS_PER_TURN
        cardinal = target // 2
        self.motion.run(Spin((cardinal - self.odometry.heading) % 4, eighth=target % 2))
        self.heading8 = target

    def reset_to(self, position: tuple[int, int], heading8: int) -> None:
        """Put back on the start by hand (mms's ackReset): the layers start afresh."""
        self.setup(self.config)
        self.position, self.heading8 = position, heading8
        self.result = ACK

    # -- the walls where it stands ------------------------------------------------------

    def sensed_wall(self, turn8: int, half_steps_ahead: int = 0) -> bool:
        """Is there a wall on the ``turn8`` side (eighths clockwise from the heading: 0
        front, 2 right, 4 back, 6 left) of the position ``half_steps_ahead`` on? The front
        from the front ToF (the first wall ahead hides what lies beyond it), the sides
        where the mouse stands from the side ToF, everything else from what the
        sensors showed before (unknown: no wall)."""
        if self.heading8 % 2:  # on a diagonal a post lies ahead, and no corridor aside
            return turn8 == 0
        if turn8 == 0:
            return _next_line(self._ahead() + half_steps_ahead) >= self._first_wall_line()
        if half_steps_ahead == 0 and turn8 in (2, 6):
            sensed = self._side_walls().get(RIGHT if turn8 == 2 else LEFT)
            if sensed is not None:
                return sensed
        cell = self._cell_at(half_steps_ahead)
        if cell is None or self.heading8 % 2:
            return False
        return self.walls.wall(cell, ((self.heading8 + turn8) // 2) % 4) is True

    def log_walls(self) -> None:
        """Log the sensed walls of the cell the mouse stands in (a centre, facing along a
        corridor) into its own map."""
        cell = self._cell_at(0)
        if cell is None or self.heading8 % 2 or self.readings is None:
            return
        heading = self.heading8 // 2
        self.walls.set_wall(cell, heading, self.sensed_wall(0))
        for turn, present in self._side_walls().items():
            self.walls.set_wall(cell, (heading + turn) % 4, present)
        self.walls.visit(cell)

    def sure(self) -> bool:
        """Has the mouse ranged enough, standing, to answer for the walls: a front ranging
        since the last turn, and two side rangings? (Standing on, a ranging lost close
        to a wall comes again; with nothing in range, the front never gets one, and
        the caller stops waiting.)"""
        return bool(self._lines) and len(self._sides) >= MIN_SIDE_SAMPLES

    def _side_walls(self) -> dict[int, bool]:
        """The side walls where the mouse stands, by a majority of the side rangings
        taken standing (a tie is a wall: a lost ranging reads as an opening)."""
        samples = list(self._sides) or ([self._last_sides] if self._last_sides else [])
        walls = {}
        for side, index in ((LEFT, 0), (RIGHT, 1)):
            votes = [reading[index] < self.sensing.side_wall_mm for reading in samples
                     if reading[index] is not None]
            if votes:
                walls[side] = 2 * sum(votes) >= len(votes)
        return walls

    def _ahead(self) -> int:
        """The position's half-cell index along the heading, counted the way it faces
        (so that driving on counts up); 0 on a diagonal."""
        x, y = self.position
        return {0: y, 2: x, 4: -y, 6: -x}.get(self.heading8, 0)

    def _first_wall_line(self) -> float:
        """The index (as :meth:`_ahead` counts) of the first wall line ahead: the median
        of where the last front rangings put it, infinite when they saw no wall near."""
        if not self._lines:
            return NO_WALL_AHEAD
        return sorted(self._lines)[len(self._lines) // 2]

    def _range_ahead(self, front_mm: int, travelled_m: float) -> None:
        """A fresh front ranging taken ``travelled_m`` on from the position."""
        if front_mm in NO_RANGING_MM:
            return  # lost, or nothing in range: no sample (a lost one would read as open)
        if front_mm >= self.sensing.front_at_centre_mm + SEEN_AHEAD_CELLS * self.cell_m * MM_PER_M:
            # a ranging far off: no wall near ahead (far off, a beam a degree off
            # the axis meets a side wall or a post, so a long ranging says no more)
            self._lines.append(NO_WALL_AHEAD)
            return
        ahead_m = (front_mm - self.sensing.front_at_centre_mm) / MM_PER_M + self.cell_m / 2
        halves = (travelled_m + ahead_m) / (self.cell_m / 2)
        self._lines.append(2 * round((self._ahead() + halves) / 2))

    def _reach(self) -> float:
        """How many half-cells on from the position the mouse can drive before the first
        wall ahead."""
        return self._first_wall_line() - self._ahead() - 1

    def _cell_at(self, half_steps_ahead: int) -> tuple[int, int] | None:
        dx, dy = HALF_STEPS[self.heading8]
        x, y = self.position[0] + dx * half_steps_ahead, self.position[1] + dy * half_steps_ahead
        if x % 2 == 0 or y % 2 == 0:
            return None  # on a boundary, not in a cell
        cell = ((x - 1) // 2, (y - 1) // 2)
        return cell if self.walls.contains(cell) else None

    # -- the loop ------------------------------------------------------------------------

    def loop(self, readings: Readings) -> Command:
        readings = self.readings = self.sensing.square(readings)
        self.odometry.update(readings)
        self.sensing.update(readings)
        t = self.odometry.t
        dt = t - self._last_t if self._last_t is not None and t > self._last_t else FIRST_PERIOD_S
        self._last_t = t
        self._sample(readings)
        if (self._sensed_reach and isinstance(self.motion.current, Straight)
                and self.sensing.front_fresh):
            self._watch_ahead()
        left, right = self.motion.update(readings, dt)
        if self.result is None and self.motion.idle:
            self._finish_order()
        return Command(pwm_left=left, pwm_right=right, oled=self.oled_lines())

    def _sample(self, readings: Readings) -> None:
        """Keep the fresh rangings that say where the walls are: the front's on straights
        and standing (not while turning), the sides' standing."""
        move = self.motion.current
        tof = readings.tof_mm
        if self.sensing.front_fresh and "front" in tof and not isinstance(move, Spin):
            travelled = self.odometry.travelled(move.ref) if move is not None else 0.0
            self._range_ahead(tof["front"], travelled)
        sides = (tof.get("left"), tof.get("right"))
        if sides != self._last_sides:
            self._last_sides = sides
            if move is None:
                self._sides.append(sides)

    def _watch_ahead(self) -> None:
        """A fresh front ranging while driving: stop short of a wall the order would hit."""
        reach = self._reach()
        if reach < self._planned_halves:
            travelled = self.odometry.travelled(self.motion.current.ref)
            self._planned_halves = max(0, int(reach))
            self.motion.stop_at(max(travelled, self._planned_halves * self.cell_m / 2))

    def _finish_order(self) -> None:
        if self._planned_halves:  # a forward order: on by what was driven
            dx, dy = HALF_STEPS[self.heading8]
            n = self._planned_halves
            self.position = (self.position[0] + dx * n, self.position[1] + dy * n)
            self.odometry.cell = self._cell_at(0) or self.odometry.cell
        self.result = ACK if self._planned_halves >= self._order_halves else CRASH
        self._planned_halves = self._order_halves = 0

    def finish(self) -> None:
        """The program has ended: the mouse stops."""
        self.motion.clear()
        self._phase = DONE

    # -- telemetry -----------------------------------------------------------------------

    def oled_lines(self) -> tuple[str, ...]:
        state = IDLE if self.motion.idle else (
            DRIVE if isinstance(self.motion.current, Straight) else ROTATE)
        return (state, f"dir {HEADING_NAMES[self.odometry.heading]}", "mms")

    def telemetry(self) -> Telemetry:
        odo, steering = self.odometry, self.steering
        oled = self.oled_lines()
        return Telemetry(
            state=oled[0], phase=self._phase, heading=HEADING_NAMES[odo.heading],
            cell=self._cell_at(0) or odo.cell, heading_rad=odo.theta,
            lateral_m=odo.lateral.offset_m, walls=self.walls.snapshot(),
            visited=self.walls.visited_snapshot(), pid_wall=steering.wall_pid.snapshot(),
            pid_encoder=steering.enc_pid.snapshot(), strategy="mms", oled=oled,
            pose=odo.pose())
