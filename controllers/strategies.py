"""Exploration strategies by name: the legs of a search run, and the shortest-path proof.

- ``as-raced``: what the design's mouse did: two full runs, each optimistic to
  the goal and pessimistic back, then a pessimistic speedrun.
- ``revised``: the design's proposed revision: one run, optimistic to the goal
  and optimistic back, so that the way home explores a different direction.
- ``proven``: optimistic to the goal, then keep exploring until the shortest
  path is proven (optimistic and pessimistic costs equal: no unexplored cell
  could make it shorter), then pessimistic back. The firmware cuts the proof
  short when the way home and a speedrun would no longer fit the contest's time.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from .wallmap import UNREACHABLE, Cell, WallMap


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
    """Cells with an unknown wall on some optimistic shortest start-goal route.

    Empty when the shortest path is proven: then the optimistic cost equals the
    pessimistic one, and no unknown wall could make the path shorter.
    """
    goals = list(goals)
    from_start = walls.flood([start], True)
    from_goal = walls.flood(goals, True)
    best = from_goal[start[0]][start[1]]
    if best >= UNREACHABLE:
        return set()
    return {
        (x, y)
        for x in range(walls.width)
        for y in range(walls.height)
        if from_start[x][y] + from_goal[x][y] == best and not walls.known((x, y))
    }
