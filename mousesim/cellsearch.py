"""The firmware's search at the cell level: its planner's decisions, no physics.

:func:`search` walks a maze cell by cell as the firmware's
:class:`~controllers.planner.Planner` decides, each cell's four walls seen
exactly on entry (what the mouse's sensors log there, without their faults), and
counts the cell moves of each leg. A rule of the planner is measured on every
maze in seconds this way (``benchmarks/bench_search.py``) before whole missions
try it; the firmware's own missions repeat the same decisions where its sensing
is right.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from controllers.config import FirmwareConfig, Geometry
from controllers.motion import MotionStats
from controllers.planner import ARRIVED, Planner
from controllers.wallmap import Cell, WallMap, step

from .maze import Maze

MAX_MOVES_PER_CELL = 20
"""A search that takes more cell moves than this per cell of the maze is going round
in circles: stopped, as a failure."""


@dataclass
class _Position:
    """What the planner reads of the odometry: the cell, the heading, the time."""

    cell: Cell
    heading: int
    t: float = 0.0
    """Always 0: the contest's time never runs short at the cell level."""


@dataclass
class CellSearch:
    """A search's cell moves and the speedrun path it ends with."""

    moves: int = 0
    """Cell moves, the return included."""
    leg_moves: list[tuple[str, int]] = field(default_factory=list)
    """Each leg's target and its cell moves, in order."""
    speedrun_cells: int | None = None
    """Cell moves of the speedrun path through the walls seen open; None without one."""


def search(maze: Maze, strategy: str = "proven") -> CellSearch:
    """The firmware's planner's search of ``maze`` with ``strategy``, cell by cell."""
    geometry = Geometry(maze_width=maze.width, maze_height=maze.height,
                        start=tuple(maze.start), goals=maze.goals)
    config = FirmwareConfig(geometry=geometry, strategy=strategy)
    walls = WallMap(maze.width, maze.height)
    position = _Position(tuple(maze.start), geometry.start_heading)
    planner = Planner(config, walls, position, MotionStats(), 0.0)
    result = CellSearch()

    def enter(cell: Cell) -> None:
        for d in range(4):
            walls.set_wall(cell, d, maze.has_wall(cell, d))
        walls.visit(cell)

    enter(position.cell)
    leg_start = 0
    while planner.leg is not None:
        leg = planner.leg
        direction = planner.next_direction()
        if planner.leg is not leg:  # a proof ended where it stands: the next leg
            result.leg_moves.append((leg.target, result.moves - leg_start))
            leg_start = result.moves
            continue
        if direction == ARRIVED:
            planner.end_leg()
            result.leg_moves.append((leg.target, result.moves - leg_start))
            leg_start = result.moves
            continue
        if direction is None or result.moves > MAX_MOVES_PER_CELL * maze.width * maze.height:
            return result  # no path, or round in circles: no speedrun
        position.cell, position.heading = step(position.cell, direction), direction
        result.moves += 1
        planner.cell_moves += 1
        enter(position.cell)
    path = planner.speedrun_path()
    result.speedrun_cells = None if path is None else len(path) - 1
    return result
