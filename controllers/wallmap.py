"""What the mouse believes about the maze, and floodfill over it.

Walls are known (seen present or absent) or unknown. Floodfill computes cell
moves to the nearest target cell:

- optimistic: an unknown wall is open (used while exploring);
- pessimistic: an unknown wall is closed (used on the way back and for the
  speedrun: only what was seen open is trusted).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from .hal import UNREACHABLE

Cell = tuple[int, int]

NORTH, EAST, SOUTH, WEST = 0, 1, 2, 3
DELTAS: tuple[Cell, ...] = ((0, 1), (1, 0), (0, -1), (-1, 0))
HEADING_NAMES = "NESW"


class WallMap:
    """Believed walls of a ``width`` x ``height`` maze whose boundary is known closed."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        # horizontal[y][x]: wall below cell (x, y) on line y; vertical[x][y]: west of (x, y).
        # Each entry: None unknown, True wall, False open.
        self.horizontal: list[list[bool | None]] = [
            [True if y in (0, height) else None for _ in range(width)] for y in range(height + 1)]
        self.vertical: list[list[bool | None]] = [
            [True if x in (0, width) else None for _ in range(height)] for x in range(width + 1)]
        self.visited: set[Cell] = set()
        self._revision = 0
        """Counts changes, so that snapshots are made again only after one."""
        self._snapshot: tuple | None = None
        self._snapshot_revision = -1
        self._visited_snapshot: frozenset[Cell] = frozenset()

    @property
    def revision(self) -> int:
        """Counts the changes to the walls so far."""
        return self._revision

    def contains(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.width and 0 <= cell[1] < self.height

    def _slot(self, cell: Cell, d: int) -> tuple[list, int]:
        x, y = cell
        if d == NORTH:
            return self.horizontal[y + 1], x
        if d == SOUTH:
            return self.horizontal[y], x
        if d == EAST:
            return self.vertical[x + 1], y
        return self.vertical[x], y

    def wall(self, cell: Cell, d: int) -> bool | None:
        """True (wall), False (open) or None (unknown) on side ``d`` of ``cell``."""
        row, i = self._slot(cell, d)
        return row[i]

    def open_stretch(self, cell: Cell, d: int, cells: int) -> int:
        """The most cells in a row with no side wall known on either side, of the
        ``cells`` a straight enters from ``cell`` going ``d``."""
        longest = run = 0
        for _ in range(cells):
            cell = step(cell, d)
            sides = (self.wall(cell, (d + 1) % 4), self.wall(cell, (d + 3) % 4))
            if True not in sides:
                run += 1
                longest = max(longest, run)
            else:
                run = 0
        return longest

    def set_wall(self, cell: Cell, d: int, present: bool | None) -> None:
        """``present`` None: unknown again."""
        row, i = self._slot(cell, d)
        # the boundary is closed by the rules, whatever a sensor said
        if self.contains(step(cell, d)) and row[i] != present:
            row[i] = present
            self._revision += 1

    def visit(self, cell: Cell) -> None:
        """The walls of ``cell`` have been logged."""
        if cell not in self.visited:
            self.visited.add(cell)
            self._visited_snapshot = frozenset(self.visited)

    def is_open(self, cell: Cell, d: int, optimistic: bool) -> bool:
        state = self.wall(cell, d)
        return (state is None and optimistic) or state is False

    def known(self, cell: Cell) -> bool:
        return all(self.wall(cell, d) is not None for d in range(4))

    def flood(self, targets: Iterable[Cell], optimistic: bool) -> list[list[int]]:
        """Cell moves to the nearest target from every cell (``flood[x][y]``);
        UNREACHABLE where no route exists under the chosen assumption."""
        dist = [[UNREACHABLE] * self.height for _ in range(self.width)]
        queue: deque[Cell] = deque()
        for t in targets:
            if self.contains(t) and dist[t[0]][t[1]] == UNREACHABLE:
                dist[t[0]][t[1]] = 0
                queue.append(t)
        # is_open() inlined on the wall arrays: the flood runs at every decision, and a
        # call per neighbour would be most of its time
        horizontal, vertical = self.horizontal, self.vertical
        passable = (False, None) if optimistic else (False,)
        while queue:
            x, y = queue.popleft()
            here = dist[x][y] + 1
            column = dist[x]
            if horizontal[y + 1][x] in passable and column[y + 1] > here:  # north
                column[y + 1] = here
                queue.append((x, y + 1))
            if vertical[x + 1][y] in passable and dist[x + 1][y] > here:  # east
                dist[x + 1][y] = here
                queue.append((x + 1, y))
            if horizontal[y][x] in passable and column[y - 1] > here:  # south
                column[y - 1] = here
                queue.append((x, y - 1))
            if vertical[x][y] in passable and dist[x - 1][y] > here:  # west
                dist[x - 1][y] = here
                queue.append((x - 1, y))
        return dist

    def reachable(self, cell: Cell, optimistic: bool) -> set[Cell]:
        """The cells a route joins to ``cell`` under the chosen assumption."""
        flood = self.flood([cell], optimistic)
        return {(x, y) for x in range(self.width) for y in range(self.height)
                if flood[x][y] < UNREACHABLE}

    def walls_around(self, region: set[Cell]) -> list[tuple[Cell, int]]:
        """The walls believed present between ``region`` and the cells outside it, each
        once, from its side in ``region``."""
        return [(cell, d) for cell in sorted(region) for d in range(4)
                if self.contains(step(cell, d)) and step(cell, d) not in region
                and self.wall(cell, d) is True]

    def best_direction(self, cell: Cell, heading: int, flood: list[list[int]],
                       optimistic: bool) -> int | None:
        """The open direction from ``cell`` downhill in ``flood``; straight on wins a tie,
        then the order right, left, back. None when no neighbour is closer."""
        here = flood[cell[0]][cell[1]]
        best, best_value = None, here
        for turn in (0, 1, 3, 2):
            d = (heading + turn) % 4
            if self.is_open(cell, d, optimistic):
                n = step(cell, d)
                if flood[n[0]][n[1]] < best_value:
                    best, best_value = d, flood[n[0]][n[1]]
        return best

    def path(self, start: Cell, heading: int, targets: Iterable[Cell],
             optimistic: bool) -> list[Cell] | None:
        """Cells of a shortest route from ``start`` to a target, straights preferred."""
        flood = self.flood(targets, optimistic)
        if flood[start[0]][start[1]] >= UNREACHABLE:
            return None
        cells = [start]
        while flood[cells[-1][0]][cells[-1][1]] > 0:
            d = self.best_direction(cells[-1], heading, flood, optimistic)
            if d is None:  # pragma: no cover - a flood always has a downhill neighbour
                return None
            heading = d
            cells.append(step(cells[-1], d))
        return cells

    def snapshot(self) -> tuple:
        """Walls as tuples: (horizontal, vertical), None for unknown. The same object
        until a wall changes."""
        if self._snapshot_revision != self._revision:
            self._snapshot = (tuple(tuple(r) for r in self.horizontal),
                              tuple(tuple(c) for c in self.vertical))
            self._snapshot_revision = self._revision
        return self._snapshot

    def visited_snapshot(self) -> frozenset[Cell]:
        """The visited cells, the same object until one is added."""
        return self._visited_snapshot


def wall_key(cell: Cell, d: int) -> tuple[int, int, int]:
    """One name for a wall, from either cell beside it: the cell south or west of it
    and 0 (its north) or 1 (its east)."""
    if d == 2:
        return (cell[0], cell[1] - 1, 0)
    if d == 3:
        return (cell[0] - 1, cell[1], 1)
    return (cell[0], cell[1], d)


def step(cell: Cell, d: int) -> Cell:
    return (cell[0] + DELTAS[d][0], cell[1] + DELTAS[d][1])


def direction(a: Cell, b: Cell) -> int:
    """The direction from cell ``a`` to its neighbour ``b``."""
    return next(d for d in range(4) if step(a, d) == b)


def straight_runs(path: list[Cell]) -> list[tuple[int, int]]:
    """A path of neighbouring cells as its straight runs: (direction, cells moved)."""
    runs: list[tuple[int, int]] = []
    for a, b in zip(path, path[1:]):
        d = direction(a, b)
        if runs and runs[-1][0] == d:
            runs[-1] = (d, runs[-1][1] + 1)
        else:
            runs.append((d, 1))
    return runs

