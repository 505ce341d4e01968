"""Exploration strategies by name: the legs of a search run, and the shortest-path proof.

- ``as-raced``: what the design's mouse did: two full runs, each optimistic to
  the goal and pessimistic back, then a pessimistic speedrun.
- ``revised``: the design's proposed revision: one run, optimistic to the goal
  and optimistic back, so that the way home explores a different direction.
- ``proven``: optimistic to the goal, then keep exploring until the shortest
  path is proven (optimistic and pessimistic costs equal: no unexplored cell
  could make it shorter), looking along the route nearest to being seen whole,
  then pessimistic back. The firmware cuts the proof
  short when the way home and a speedrun would no longer fit the contest's time.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from .wallmap import UNREACHABLE, Cell, WallMap, step


@dataclass(frozen=True)
class Leg:
    """One part of the search run."""

    target: str
    """"goal", "start" or "proof" (the unexplored cells that could shorten the path)."""
    optimistic: bool
    """Unknown walls taken as open (explore) or closed (trust only what was seen)."""
    celebrate: bool = False
    """A celebration spin on arrival."""


STRATEGIES: dict[str, tuple[Leg, ...]] = {
    "as-raced": (Leg("goal", True, True), Leg("start", False),
                 Leg("goal", True, True), Leg("start", False)),
    "revised": (Leg("goal", True, True), Leg("start", True)),
    "proven": (Leg("goal", True, True), Leg("proof", True), Leg("start", False)),
}
DEFAULT_STRATEGY = "proven"


def legs(name: str) -> tuple[Leg, ...]:
    try:
        return STRATEGIES[name]
    except KeyError:
        raise ValueError(f"unknown strategy {name!r}; valid: {', '.join(STRATEGIES)}") from None


def unproven_cells(walls: WallMap, start: Cell, goals: Iterable[Cell]) -> set[Cell]:
    """The cells to explore next for the proof: both sides of each unknown wall on the
    candidate route (:func:`candidate_route`: of the optimistic shortest start-goal
    routes, the one that crosses the fewest unknown walls, nearest to being seen whole).

    Empty when the shortest path is proven: the pessimistic cost (only walls seen
    open) equals the optimistic one (unknown walls open), so no unknown wall could
    make a route shorter than one seen open all the way. Routes as short as the
    proven one but not seen whole need no looking at.
    """
    goals = list(goals)
    from_goal = walls.flood(goals, True)
    best = from_goal[start[0]][start[1]]
    if best >= UNREACHABLE or walls.flood(goals, False)[start[0]][start[1]] == best:
        return set()
    cells: set[Cell] = set()
    for cell, d in candidate_route(walls, start, from_goal):
        if walls.wall(cell, d) is None:
            cells |= {cell, step(cell, d)}
    return cells


def candidate_route(walls: WallMap, start: Cell,
                    from_goal: list[list[int]]) -> list[tuple[Cell, int]]:
    """The moves (cell, direction) of the optimistic shortest route from ``start``
    down ``from_goal`` (an optimistic flood) that crosses the fewest unknown walls;
    ties go to the first direction in N, E, S, W order."""
    best = from_goal[start[0]][start[1]]
    layers: list[list[Cell]] = [[] for _ in range(best + 1)]
    for x in range(walls.width):
        for y in range(walls.height):
            if from_goal[x][y] <= best:
                layers[from_goal[x][y]].append((x, y))

    def downhill(cell: Cell):
        value = from_goal[cell[0]][cell[1]]
        for d in range(4):
            n = step(cell, d)
            if (walls.contains(n) and from_goal[n[0]][n[1]] == value - 1
                    and walls.is_open(cell, d, True)):
                yield d, n, walls.wall(cell, d) is None

    # unknown walls still to cross from each cell to a goal, nearest the goal first
    to_cross = {cell: 0 for cell in layers[0]}
    for layer in layers[1:]:
        for cell in layer:
            to_cross[cell] = min(to_cross[n] + unknown for _, n, unknown in downhill(cell))
    route, cell = [], start
    while from_goal[cell[0]][cell[1]] > 0:
        d, n, _ = min(downhill(cell), key=lambda move: to_cross[move[1]] + move[2])
        route.append((cell, d))
        cell = n
    return route
