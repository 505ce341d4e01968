"""Where the mouse believes it is, from its encoders with the walls' help.

:class:`Odometry` integrates the heading from the left/right count difference,
measures distance driven from any point, and keeps the believed cell and
cardinal heading. The side walls correct it twice: while centred between two
walls the heading drifts back towards the corridor's (``trust_heading``), and
the :class:`LateralEstimate` keeps the offset from the corridor's centre line,
ranged from the side walls and dead-reckoned between rangings, so that a turn
knows how far off the line it starts.

It also keeps where all of that puts the mouse in the maze (:meth:`Odometry.pose`),
for observers: the position dead-reckoned from the encoders, put where the
firmware's own beliefs put it whenever it has them (along the straight where a
straight starts or the front wall moves its cells, across it by the lateral
estimate). The firmware decides nothing from it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from .config import (
    GYRO_PRIOR_SAMPLES,
    GYRO_STILL_S,
    LATERAL_DEAD_RECKON_CELLS,
    LATERAL_LIMIT_CELLS,
    Geometry,
)
from .hal import Readings
from .wallmap import DELTAS, Cell

MS_PER_S = 1000


class Odometry:
    """Heading, distance, cell and cardinal heading as the encoders tell them."""

    def __init__(self, geometry: Geometry):
        self.geometry = geometry
        self.m_per_count = 2 * math.pi * geometry.wheel_radius_m / geometry.counts_per_wheel_rev
        self.counts_per_rad = (geometry.track_m / 2) / self.m_per_count
        """Counts per wheel for a radian of body rotation in place."""
        self.t = 0.0
        """Seconds since power-on, as of the last readings."""
        ratio = geometry.wheel_radius_ratio
        self._count_scale = (2 / (1 + ratio), 2 * ratio / (1 + ratio))
        """Each wheel's counts in counts of a wheel of the mean radius."""
        self.encoders = (0, 0)
        """Each wheel's counts since power-on, as counts of a wheel of the mean radius."""
        self.theta = 0.0
        """Heading (rad, anticlockwise) since the start, integrated from the encoders."""
        self.heading = geometry.start_heading
        """The cardinal direction faced: 0 north, 1 east, 2 south, 3 west."""
        self.cell: Cell = tuple(geometry.start)
        self._start_yaw = math.pi / 2 - geometry.start_heading * math.pi / 2
        """The start heading in the maze frame (rad, 0 east, anticlockwise)."""
        self.x_m, self.y_m = self._centre(self.cell)
        """Where the mouse believes it is in the maze frame (m, from the south-west
        corner); see :meth:`pose`."""
        self.lateral = LateralEstimate(LATERAL_LIMIT_CELLS * geometry.cell_m,
                                       LATERAL_DEAD_RECKON_CELLS * geometry.cell_m,
                                       self.heading_error)
        self.gyro = GyroRate() if geometry.has_gyro else None
        """The gyro's rate, if the mouse has one: the heading follows it."""

    def update(self, readings: Readings) -> None:
        """New readings: the time, and the counts, whose difference turns the mouse (or,
        with a gyro, its rate)."""
        last_t, self.t = self.t, readings.t_ms / MS_PER_S
        left_scale, right_scale = self._count_scale
        if left_scale == right_scale:  # wheels of one size (the common case): counts as read
            encoders = readings.encoders
        else:
            encoders = (readings.encoders[0] * left_scale, readings.encoders[1] * right_scale)
        d_left = encoders[0] - self.encoders[0]
        d_right = encoders[1] - self.encoders[1]
        theta = self.theta
        if self.gyro is not None and readings.gyro_mdps is not None:
            rate = self.gyro.rate(readings.gyro_mdps, self.t - last_t, not (d_left or d_right))
            self.theta = theta + rate * (self.t - last_t)
        else:
            self.theta = theta + (d_right - d_left) / 2 / self.counts_per_rad
        self.encoders = encoders
        if self.lateral.offset_m is not None:
            self.x_m, self.y_m = self._across(self.lateral.offset_m)
        if d_left or d_right:
            moved = (d_left + d_right) / 2 * self.m_per_count
            yaw = self._start_yaw + (theta + self.theta) / 2
            self.x_m += moved * math.cos(yaw)
            self.y_m += moved * math.sin(yaw)

    def travelled(self, ref: tuple[int, int]) -> float:
        """Metres driven (the axle's midpoint) since the counts were ``ref``."""
        counts = ((self.encoders[0] - ref[0]) + (self.encoders[1] - ref[1])) / 2
        return counts * self.m_per_count

    def cardinal(self, heading: int) -> float:
        """The encoder heading (rad) that faces ``heading`` (0 north .. 3 west), the one
        nearest the present heading."""
        quarters = (heading - self.geometry.start_heading) % 4
        turns = round((self.theta + quarters * math.pi / 2) / (2 * math.pi))
        return -quarters * math.pi / 2 + 2 * math.pi * turns

    def heading_error(self) -> float:
        """How far (rad, anticlockwise) the encoder heading is off the cardinal one."""
        return self.theta - self.cardinal(self.heading)

    def trust_heading(self, share: float) -> None:
        """Take ``share`` of the heading's error out: the walls say it faces the corridor."""
        cardinal = self.cardinal(self.heading)
        self.theta += share * (cardinal - self.theta)

    def _centre(self, cell: Cell) -> tuple[float, float]:
        cell_m = self.geometry.cell_m
        return (cell[0] + 0.5) * cell_m, (cell[1] + 0.5) * cell_m

    def _across(self, left_of_line_m: float) -> tuple[float, float]:
        """The believed position moved onto the line ``left_of_line_m`` left of the
        corridor's centre line (the one through the cell, along the cardinal heading)."""
        cx, cy = self._centre(self.cell)
        heading = self.heading
        if heading % 2 == 0:  # north or south: the line is x = cx, left of north is west
            return cx + (-left_of_line_m if heading == 0 else left_of_line_m), self.y_m
        return self.x_m, cy + (left_of_line_m if heading == 1 else -left_of_line_m)

    def place_along(self, past_centre_m: float) -> None:
        """The firmware puts the mouse ``past_centre_m`` past the centre of its cell, along
        the cardinal heading (a straight starts there)."""
        cx, cy = self._centre(self.cell)
        dx, dy = DELTAS[self.heading]
        if dx:
            self.x_m = cx + dx * past_centre_m
        else:
            self.y_m = cy + dy * past_centre_m

    def move_along(self, delta_m: float) -> None:
        """The firmware now puts the mouse ``delta_m`` further along the cardinal heading."""
        dx, dy = DELTAS[self.heading]
        self.x_m += dx * delta_m
        self.y_m += dy * delta_m

    def pose(self) -> tuple[float, float, float]:
        """Where the firmware believes the mouse is: x and y in the maze frame (m, from
        the south-west corner, cell (0, 0) there) and the heading (rad, 0 east,
        anticlockwise, not wrapped), the lateral estimate's offset taken when known."""
        x, y = self.x_m, self.y_m
        if self.lateral.offset_m is not None:
            x, y = self._across(self.lateral.offset_m)
        return x, y, self._start_yaw + self.theta

    def turned(self, turn: int) -> None:
        """A turn ended: 1 right, 2 around, 3 left (quarter turns clockwise)."""
        self.heading = (self.heading + turn) % 4


class GyroRate:
    """The gyro's yaw rate less its zero-rate offset. The offset is what it reads while
    the mouse stands still (the encoders unchanged for GYRO_STILL_S): each still
    period's mean, weighed by its samples against GYRO_PRIOR_SAMPLES for the offset
    measured before it."""

    def __init__(self):
        self.offset_mdps: float | None = None
        self._still_s = 0.0
        self._sum, self._samples = 0.0, 0
        self._before: float | None = None
        """The offset as measured before this still period."""

    def rate(self, reading_mdps: int, dt: float, still: bool) -> float:
        """The yaw rate (rad/s, anticlockwise) from a reading ``dt`` after the last."""
        if not still:
            self._still_s, self._sum, self._samples = 0.0, 0.0, 0
            self._before = self.offset_mdps
        else:
            self._still_s += dt
            if self._still_s >= GYRO_STILL_S:
                self._sum += reading_mdps
                self._samples += 1
                mean = self._sum / self._samples
                self.offset_mdps = mean if self._before is None else (
                    (mean * self._samples + self._before * GYRO_PRIOR_SAMPLES)
                    / (self._samples + GYRO_PRIOR_SAMPLES))
        offset = self.offset_mdps or 0.0
        return (reading_mdps - offset) * math.pi / 180_000


class LateralEstimate:
    """The offset from the corridor's centre line (m, + left): ranged from the side
    walls, dead-reckoned from the encoders in between; None until ranged since the
    last turn."""

    def __init__(self, limit_m: float, dead_reckon_m: float,
                 heading_error: Callable[[], float]):
        self.limit_m = limit_m
        self.dead_reckon_m = dead_reckon_m
        self._heading_error = heading_error
        """How far (rad) the mouse faces off the corridor, asked only when needed."""
        self.offset_m: float | None = None
        self._travelled = 0.0
        self._unranged_m = 0.0
        """How far the mouse has driven since the offset was last ranged."""

    def start_straight(self) -> None:
        """Distances now count from the start of a new straight."""
        self._travelled = 0.0

    def range(self, offset_m: float, both_walls: bool) -> None:
        """A fresh side ranging of the offset. One wall seen near where walls begin or
        end is often a ranging past a post: far off the estimate (or, with no
        estimate, far off the line), it is ignored; otherwise it is averaged in. Both
        walls seen is taken as it is."""
        limit = self.limit_m
        if abs(offset_m) > limit:
            return
        if both_walls or (self.offset_m is None and abs(offset_m) < limit / 2):
            self.offset_m = offset_m
        elif self.offset_m is not None and abs(offset_m - self.offset_m) < limit / 2:
            self.offset_m += 0.5 * (offset_m - self.offset_m)
        else:
            return
        self._unranged_m = 0.0

    def bound(self, low_m: float | None, high_m: float | None) -> None:
        """A ranging that bounds the offset: at least ``low_m``, at most ``high_m`` (None:
        no bound that way). A known offset outside is moved to the bound; an unknown
        one is set there only if the bound puts the line itself out (it says which way
        the mouse is off, and at least how far)."""
        low = -math.inf if low_m is None else low_m
        high = math.inf if high_m is None else high_m
        offset = 0.0 if self.offset_m is None else self.offset_m
        if low <= offset <= high or max(abs(low_m or 0.0), abs(high_m or 0.0)) > self.limit_m:
            return
        self.offset_m = min(high, max(low, offset))
        self._unranged_m = 0.0

    def dead_reckon(self, travelled: float) -> None:
        """Driven on to ``travelled`` metres along the straight."""
        moved, self._travelled = travelled - self._travelled, travelled
        if self.offset_m is None:
            return
        self.offset_m += moved * math.sin(self._heading_error())
        self._unranged_m += moved
        if self._unranged_m > self.dead_reckon_m:
            self.offset_m = None

    def ahead_after_turn(self, turn: int) -> float:
        """How far ahead of the cell centre a quarter turn puts the mouse along the new
        corridor, from its last offset (then forgotten): left of the centre line is
        ahead turning left and behind turning right."""
        left_of_line, self.offset_m = self.offset_m, None
        if turn == 2 or left_of_line is None:
            return 0.0
        limit = self.limit_m
        left_of_line = max(-limit, min(limit, left_of_line))
        return left_of_line if turn == 3 else -left_of_line
