"""What the time-of-flight readings say about the walls.

:class:`WallSensing` turns whole-millimetre ToF readings into the firmware's
wall decisions: which walls the current cell has (logCurrentWalls), how far the
mouse sits off the centre line between the side walls, whether a front ranging
is fresh (the parts update every 20 to 33 ms and hold their value in between)
and close enough to place a stop, and whether the side beams are clear of the
posts. Every threshold follows from the maze's and the mouse's geometry.
"""

from __future__ import annotations

from .config import (
    FRONT_WINDOW_CELLS,
    FRONT_WINDOW_MARGIN_MM,
    MM_PER_M,
    NO_READING_MM,
    POST_CLEARANCE_CELLS,
    FirmwareConfig,
)
from .hal import Readings

FRONT, RIGHT, LEFT = 0, 1, 3
"""The sensors' directions as quarter turns clockwise from the heading."""
BOTH, LEFT_WALL, RIGHT_WALL, NO_WALL = "both", "left", "right", ""
"""Which side walls the centering sees."""


class WallSensing:
    """Wall decisions from the ToF readings of one control period."""

    def __init__(self, config: FirmwareConfig):
        g = config.geometry
        self.cell_m = g.cell_m
        self.side_sensor_x_m = g.side_sensor_x_m
        self.sense_offset_m = config.sense_offset_cells * g.cell_m
        """How far past a cell boundary the walls of the new cell are read."""
        cell_mm = g.cell_m * MM_PER_M
        half_passage_mm = (g.cell_m - g.wall_thickness_m) / 2 * MM_PER_M
        self.side_nominal_mm = half_passage_mm - g.side_sensor_y_m * MM_PER_M
        """A side reading on the centre line."""
        self.side_wall_mm = self.side_nominal_mm + cell_mm / 2
        """Side readings below this are of a wall of this cell."""
        self.side_centering_mm = self.side_nominal_mm + cell_mm / 4
        """Side readings below this are close enough to centre on."""
        front_at_sense_mm = (cell_mm - g.wall_thickness_m * (MM_PER_M / 2)
                             - (self.sense_offset_m + g.front_sensor_x_m) * MM_PER_M)
        self.front_wall_mm = front_at_sense_mm + cell_mm / 2
        """At the sense point, front readings below this are of this cell's far wall."""
        self.front_at_centre_mm = half_passage_mm - g.front_sensor_x_m * MM_PER_M
        """The front reading at a cell's centre with a wall ahead."""
        self.front_window_mm = (
            max(self.front_at_centre_mm + FRONT_WINDOW_MARGIN_MM, config.front_reliable_mm),
            self.front_at_centre_mm + g.cell_m * (FRONT_WINDOW_CELLS * MM_PER_M))
        """Front readings trusted to place a stop: above the VL53L0X's unreliable range,
        and of the wall of this cell or the next."""
        self.front_fresh = False
        """The front reading changed this period: a ranging taken now."""
        self._last_front: int | None = None

    def update(self, readings: Readings) -> None:
        front = readings.tof_mm.get("front")
        self.front_fresh = front != self._last_front
        self._last_front = front

    def cell_walls(self, readings: Readings, at_centre: bool) -> list[tuple[int, bool]]:
        """The walls the sensors see around this cell, as (quarter turns clockwise from
        the heading, present), for the sensors there are. ``at_centre``: read standing
        at the centre; else at the sense point, just inside the cell."""
        tof = readings.tof_mm
        front_limit = (self.front_at_centre_mm + self.cell_m * (MM_PER_M / 2) if at_centre
                       else self.front_wall_mm)
        walls = []
        if "front" in tof:
            walls.append((FRONT, tof["front"] < front_limit))
        if "left" in tof:
            walls.append((LEFT, tof["left"] < self.side_wall_mm))
        if "right" in tof:
            walls.append((RIGHT, tof["right"] < self.side_wall_mm))
        return walls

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
        line... as the wall PID's error), and the two side readings."""
        tof = readings.tof_mm
        left, right = tof.get("left", NO_READING_MM), tof.get("right", NO_READING_MM)
        has_left, has_right = left < self.side_centering_mm, right < self.side_centering_mm
        nominal = self.side_nominal_mm
        if has_left and has_right:
            return BOTH, (right - left) / 2, (left, right)
        if has_left:
            return LEFT_WALL, nominal - left, (left, right)
        if has_right:
            return RIGHT_WALL, right - nominal, (left, right)
        return NO_WALL, 0.0, (left, right)

    def clear_of_posts(self, travelled: float, next_sense_m: float) -> bool:
        """Are the side sensors well inside a cell, ``travelled`` metres along a straight
        whose next sense point is ``next_sense_m``? Near a cell boundary, where a wall
        may begin or end, their beams (25 degrees wide) catch the post's edge."""
        c = self.cell_m
        boundary = next_sense_m - self.sense_offset_m  # of the cell ahead, from the start
        along = (travelled + self.side_sensor_x_m - boundary) % c
        return POST_CLEARANCE_CELLS * c < along < (1 - POST_CLEARANCE_CELLS) * c
