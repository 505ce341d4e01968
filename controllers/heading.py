"""The heading as a side wall shows it.

The encoders' heading drifts: each turn's tyre slip, a gearbox's play, wheels of
slightly different size. Between two walls and on the centre line the mouse faces
the corridor on average (``Odometry.trust_heading``), but a staircase of one-cell
straights, or a corridor with one wall, never gives it that, and a few degrees
become a touch within a few cells. A wall of the corridor is a straight edge along
the cardinal heading: as the mouse drives along it, a side ranging changes by the
sine of the angle between them for every metre driven. :class:`WallHeading` fits
that slope to the fresh rangings of each side over one cell's wall (between its
posts: walls of neighbouring cells are built a millimetre or so apart), compares it
with the heading error the encoders believed over the same stretch, and takes part
of the difference out of the encoder heading. The side sensors sit ahead of the
wheels' axle: as the heading swings (settling out of a turn, a PID's correction),
they swing across the corridor with it, which is not the mouse's drift; each ranging
is taken back to the axle by the heading believed at it before the fit.
"""

from __future__ import annotations

import math

from .config import (
    MM_PER_M,
    WALL_HEADING_GAIN,
    WALL_HEADING_LIMIT_RAD,
    WALL_HEADING_MAX_RESIDUAL_MM,
    WALL_HEADING_MIN_RANGINGS,
    WALL_HEADING_MIN_SPAN_CELLS,
    WALL_HEADING_PRIOR_RAD,
)
from .sensing import LEFT, RIGHT

SIDE_SIGN = {LEFT: -1.0, RIGHT: 1.0}
"""Facing anticlockwise of the corridor, the left reading falls and the right rises."""


class WallHeading:
    """Per side, the fresh rangings of the wall beside the cell being driven through:
    (metres along the straight, reading in metres, believed heading error in rad)."""

    def __init__(self, cell_m: float, sensor_ahead_m: float):
        self.min_span_m = WALL_HEADING_MIN_SPAN_CELLS * cell_m
        self.sensor_ahead_m = sensor_ahead_m
        """How far ahead of the wheels' axle the side sensors sit (m)."""
        self._samples: dict[int, list[tuple[float, float, float]]] = {LEFT: [], RIGHT: []}
        self.corrections = 0
        """Times a wall's slope corrected the heading."""

    def restart(self) -> None:
        """A new straight: no stretch of wall is under way."""
        for samples in self._samples.values():
            samples.clear()

    def ranged(self, side: int, reading_mm: float | None, travelled_m: float,
               believed_error: float) -> float:
        """A fresh ranging of ``side`` (``reading_mm`` None: no wall of this cell, or a
        post near): the heading correction (rad, anticlockwise) to apply, 0 while the
        stretch of wall goes on or when it says nothing sure."""
        samples = self._samples[side]
        if reading_mm is not None:
            # turned anticlockwise by the error, the sensor stands that much further left
            # than the axle: the left reading shorter, the right one longer
            swing = self.sensor_ahead_m * math.sin(believed_error)
            samples.append((travelled_m, reading_mm / MM_PER_M - SIDE_SIGN[side] * swing,
                            believed_error))
            return 0.0
        if not samples:
            return 0.0
        correction = self._fit(side, samples)
        samples.clear()
        if correction:
            self.corrections += 1
        return correction

    def _fit(self, side: int, samples: list[tuple[float, float, float]]) -> float:
        n = len(samples)
        if n < WALL_HEADING_MIN_RANGINGS:
            return 0.0
        along = [s[0] for s in samples]
        if along[-1] - along[0] < self.min_span_m:
            return 0.0
        readings = [s[1] for s in samples]
        mean_x, mean_y = sum(along) / n, sum(readings) / n
        sxx = sum((x - mean_x) ** 2 for x in along)
        slope = sum((x - mean_x) * (y - mean_y) for x, y in zip(along, readings)) / sxx
        residual = math.sqrt(sum((y - mean_y - slope * (x - mean_x)) ** 2
                                 for x, y in zip(along, readings)) / n)
        if residual * MM_PER_M > WALL_HEADING_MAX_RESIDUAL_MM or abs(slope) >= 1:
            return 0.0  # not one straight edge: a post's edge, a gap, a split cone
        seen = SIDE_SIGN[side] * math.asin(slope)
        believed = sum(s[2] for s in samples) / n
        error = seen - believed
        if abs(error) > WALL_HEADING_LIMIT_RAD:
            return 0.0  # beyond what drift does between walls: not this wall's edge
        # the slope's standard error from the scatter about the line: a short stretch
        # of noisy rangings (a half-size cell, a part noisier than its datasheet) is
        # degrees uncertain, and takes little of what it shows
        slope_sd = residual * math.sqrt(n / (n - 2) / sxx)
        weight = WALL_HEADING_PRIOR_RAD**2 / (WALL_HEADING_PRIOR_RAD**2 + slope_sd**2)
        return WALL_HEADING_GAIN * weight * error
