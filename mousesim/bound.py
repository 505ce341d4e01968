"""How fast a path could be raced: a point mass's time over it, and the path's moves.

The run report sets each speedrun beside a lower bound computed here, apart from the
firmware, from the mouse's physics alone: a point mass that starts at rest on the
start cell's centre and crosses into the first goal cell along the path's centre
line, with

- the mouse's top speed (the wheels' no-load speed at full duty, on a battery that
  does not sag), on the straights;
- through each quarter turn, an arc of half a cell's radius from the middle of the
  cell's entry side to the middle of its exit side, the widest a cell holds, at no
  more than the speed at which the tyres' friction holds it there: ``sqrt(mu g r)``;
- acceleration no more than the motors give at that speed (their force falls in a
  line from the stall force to nothing at the top speed) and no more than the tyres
  hold, ``mu g``; braking at ``mu g``.

Every limit is one the mouse cannot beat (a point mass has no body to keep clear of
the walls, no motor lag, no turn in place at the start, and brakes with all its
weight on its tyres), so no run is faster; how far above it a run is, is what the
firmware leaves on the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Cell = tuple[int, int]

STEP_M = 0.001
"""The profile's integration step along the path."""
QUARTER_ARC_CELLS = math.pi / 4
"""A quarter circle of half a cell's radius, in cells: the centre line through a turn."""
TURN_RADIUS_CELLS = 0.5


@dataclass(frozen=True)
class PointMass:
    """What the mouse's physics allows, in SI units."""

    top_speed_mps: float
    """The wheels' steady speed at full duty, unloaded, times the rolling radius."""
    push_mps2: float
    """The motors' force at standstill over the mouse's mass."""
    traction_mps2: float
    """The tyres' friction times gravity: the most any push, brake or turn can take."""

    def accel_mps2(self, speed: float) -> float:
        motors = self.push_mps2 * max(0.0, 1 - speed / self.top_speed_mps)
        return min(self.traction_mps2, motors)


def _steps(path: list[Cell]) -> list[tuple[int, int]]:
    return [(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:])]


def path_moves(path: list[Cell]) -> dict[str, int]:
    """The path's moves as a racer counts them: straights (runs of cells in one
    direction), quarter turns each way, turns back, and diagonal moves (none on a path
    of orthogonal straights and quarter turns)."""
    steps = _steps(path)
    moves = {"straights": 0, "right_turns": 0, "left_turns": 0, "turns_back": 0,
             "diagonals": 0}
    for i, step in enumerate(steps):
        if i == 0 or step != steps[i - 1]:
            moves["straights"] += 1
        if i:
            (ax, ay), (bx, by) = steps[i - 1], step
            cross, dot = ax * by - ay * bx, ax * bx + ay * by
            if cross < 0:
                moves["right_turns"] += 1
            elif cross > 0:
                moves["left_turns"] += 1
            elif dot < 0:
                moves["turns_back"] += 1
    return moves


def centre_line(path: list[Cell], cell_m: float) -> list[tuple[float, float | None]]:
    """The path from the start cell's centre to the first goal cell's side, as pieces
    (length in metres, radius in metres, None on a straight); a turn back is a piece of
    no length and radius 0 (the point mass stops there)."""
    steps = _steps(path)
    pieces: list[tuple[float, float | None]] = []
    straight = 0.5  # cells: from the start cell's centre to its side
    for previous, step in zip(steps, steps[1:]):
        if step == previous:
            straight += 1
            continue
        reverse = previous[0] == -step[0] and previous[1] == -step[1]
        straight += 0.5 if reverse else 0.0
        pieces.append((straight * cell_m, None))
        if reverse:
            pieces.append((0.0, 0.0))
            straight = 0.5
        else:
            pieces.append((QUARTER_ARC_CELLS * cell_m, TURN_RADIUS_CELLS * cell_m))
            straight = 0.0
    if steps:
        pieces.append((straight * cell_m, None))
    return [(length, radius) for length, radius in pieces if length > 0 or radius == 0.0]


def lower_bound_s(path: list[Cell], cell_m: float, mass: PointMass) -> float | None:
    """The point mass's least time over ``path`` (cells from the start to the first goal
    cell); None for a path of fewer than two cells."""
    if len(path) < 2:
        return None
    caps: list[float] = []  # the speed allowed at the end of each step
    for length, radius in centre_line(path, cell_m):
        if radius == 0.0:
            caps.append(0.0)
            continue
        cap = mass.top_speed_mps
        if radius is not None:
            cap = min(cap, math.sqrt(mass.traction_mps2 * radius))
        caps.extend([cap] * max(1, round(length / STEP_M)))
    speeds = [0.0]
    for cap in caps:  # as fast as the motors push, within each piece's cap
        v = speeds[-1]
        speeds.append(min(cap, math.sqrt(v * v + 2 * mass.accel_mps2(v) * STEP_M)))
    for i in range(len(speeds) - 2, -1, -1):  # and slow enough to brake for what comes
        speeds[i] = min(speeds[i], math.sqrt(speeds[i + 1] ** 2
                                             + 2 * mass.traction_mps2 * STEP_M))
    return sum(2 * STEP_M / (a + b) for a, b in zip(speeds, speeds[1:]) if a + b > 0)
