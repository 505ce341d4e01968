"""Seeded generation of contest-legal mazes, and the legality check.

The generator carves a spanning tree (a randomized depth-first search), with the
start cell and the goal area attached as leaves so that each has exactly one
entrance, then knocks out extra walls to make loops. Two knobs set the
difficulty:

- ``loops`` (0..1): the fraction of the removable interior walls knocked out
  after the tree is carved. 0 gives a perfect maze (one route to every cell;
  the generator then still adds the few loops it needs to defeat a
  wall-follower); contest mazes sit around 0.05 to 0.15. More loops mean more
  routes and a harder proof of the shortest path.
- ``straightness`` (0..1): the probability that the carving keeps its heading
  where it can. High values give long straights (fast for a speedrun, easy to
  map); low values give staircases and twisty corridors.

Same seed and knobs, same maze; the generator uses only its own
``numpy.random.Generator``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .maze import DELTAS, EAST, NORTH, SOUTH, Cell, Maze, default_goals


@dataclass(frozen=True, kw_only=True)
class GeneratorConfig:
    """Difficulty knobs of :func:`generate`."""

    loops: float = 0.08
    """Fraction (0..1) of removable interior walls knocked out to make loops."""
    straightness: float = 0.5
    """Probability (0..1) that a corridor keeps its heading while carving."""

    def __post_init__(self) -> None:
        for name in ("loops", "straightness"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be within 0..1, not {value}")


MAX_ATTEMPTS = 200


def generate(
    seed: int, width: int = 16, height: int | None = None, config: GeneratorConfig | None = None
) -> Maze:
    """A contest-legal ``width`` x ``height`` maze for ``seed``.

    The start is the south-west cell, open to the north only; the goal is the
    centre (2x2, or 1 cell along odd sides) with exactly one entrance. The
    smallest legal mazes are 3x5 and 5x3: in smaller ones (4x4 included) no
    maze defeats a wall-follower. Raises ValueError for a size with no legal maze.
    """
    height = width if height is None else height
    config = config or GeneratorConfig()
    goals = default_goals(width, height)
    if min(width, height) < 3 or max(width, height) < 5:
        raise ValueError(
            f"no legal {width}x{height} maze exists: a wall-follower reaches the goal of any"
            " maze smaller than 3x5 or 5x3")
    rng = np.random.default_rng(seed)
    for _ in range(MAX_ATTEMPTS):
        maze = _attempt(rng, width, height, goals, config)
        if not legality_problems(maze):
            return maze
    raise ValueError(f"found no legal {width}x{height} maze in {MAX_ATTEMPTS} attempts")


class _Walls:
    """Mutable walls during generation: all walls up at first."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.horizontal = np.ones((height + 1, width), dtype=bool)
        self.vertical = np.ones((width + 1, height), dtype=bool)

    def _index(self, cell: Cell, d: int):
        x, y = cell
        if d == NORTH:
            return self.horizontal, (y + 1, x)
        if d == SOUTH:
            return self.horizontal, (y, x)
        if d == EAST:
            return self.vertical, (x + 1, y)
        return self.vertical, (x, y)

    def get(self, cell: Cell, d: int) -> bool:
        array, index = self._index(cell, d)
        return bool(array[index])

    def set(self, cell: Cell, d: int, value: bool) -> None:
        array, index = self._index(cell, d)
        array[index] = value

    def freeze(self, goals, name: str) -> Maze:
        return Maze(
            self.width,
            self.height,
            tuple(tuple(bool(v) for v in row) for row in self.horizontal),
            tuple(tuple(bool(v) for v in col) for col in self.vertical),
            start=(0, 0),
            goals=goals,
            name=name,
        )


def _inside(width: int, height: int, cell: Cell) -> bool:
    return 0 <= cell[0] < width and 0 <= cell[1] < height


def _attempt(rng, width, height, goals, config) -> Maze:
    walls = _Walls(width, height)
    goal_set = set(goals)
    # Open the goal area's inside walls: it is one room.
    for g in goals:
        for d, (dx, dy) in enumerate(DELTAS):
            if (g[0] + dx, g[1] + dy) in goal_set:
                walls.set(g, d, False)
    start = (0, 0)
    reserved = goal_set | {start}
    # Depth-first carving over the cells outside the reserved ones.
    first = (0, 1)
    visited = {first}
    stack: list[tuple[Cell, int]] = [(first, NORTH)]
    while stack:
        cell, heading = stack[-1]
        options = [
            d
            for d, (dx, dy) in enumerate(DELTAS)
            if _inside(width, height, (cell[0] + dx, cell[1] + dy))
            and (cell[0] + dx, cell[1] + dy) not in visited
            and (cell[0] + dx, cell[1] + dy) not in reserved
        ]
        if not options:
            stack.pop()
            continue
        if heading in options and rng.random() < config.straightness:
            d = heading
        else:
            d = options[int(rng.integers(len(options)))]
        nxt = (cell[0] + DELTAS[d][0], cell[1] + DELTAS[d][1])
        walls.set(cell, d, False)
        visited.add(nxt)
        stack.append((nxt, d))
    # The start cell opens north only; the goal room gets one entrance.
    walls.set(start, NORTH, False)
    entrances = [
        (g, d)
        for g in goals
        for d, (dx, dy) in enumerate(DELTAS)
        if _inside(width, height, (g[0] + dx, g[1] + dy))
        and (g[0] + dx, g[1] + dy) not in reserved
    ]
    g, d = entrances[int(rng.integers(len(entrances)))]
    walls.set(g, d, False)
    # Loops: knock out walls that keep every post touching a wall.
    candidates = [
        ((x, y), d)
        for x in range(width)
        for y in range(height)
        for d in (NORTH, EAST)
        if _inside(width, height, (x + DELTAS[d][0], y + DELTAS[d][1]))
        and (x, y) not in reserved
        and (x + DELTAS[d][0], y + DELTAS[d][1]) not in reserved
        and walls.get((x, y), d)
    ]
    order = rng.permutation(len(candidates))
    quota = round(config.loops * len(candidates))
    removed = 0
    for k in order:
        cell, d = candidates[k]
        if removed >= quota and removed > 0 and not _wall_follower_reaches_goal(walls, goal_set):
            break
        if _removable(walls, cell, d):
            walls.set(cell, d, False)
            removed += 1
    return walls.freeze(goals, name="")


def _removable(walls: _Walls, cell: Cell, d: int) -> bool:
    x, y = cell
    if d == NORTH:  # the wall from post (x, y+1) to post (x+1, y+1)
        posts = ((x, y + 1), (x + 1, y + 1))
    else:  # EAST: the wall from post (x+1, y) to post (x+1, y+1)
        posts = ((x + 1, y), (x + 1, y + 1))
    return all(_post_walls(walls, *p) >= 2 for p in posts)


def _wall_follower_reaches_goal(walls, goals: set[Cell], start: Cell = (0, 0)) -> bool:
    """Whether a left-hand or a right-hand wall-follower from the start reaches a goal cell."""
    return any(
        _follow(walls.get, walls.width, walls.height, goals, start, hand) for hand in (-1, 1)
    )


def _follow(has_wall, width, height, goals, start, hand: int) -> bool:
    # hand = +1 keeps the right hand on the wall, -1 the left hand.
    cell, heading = start, NORTH
    seen = set()
    while (cell, heading) not in seen:
        if cell in goals:
            return True
        seen.add((cell, heading))
        for turn in (hand, 0, -hand, 2):
            d = (heading + turn) % 4
            nxt = (cell[0] + DELTAS[d][0], cell[1] + DELTAS[d][1])
            if not has_wall(cell, d) and _inside(width, height, nxt):
                cell, heading = nxt, d
                break
        else:
            return False
    return False


def wall_follower_reaches_goal(maze: Maze) -> bool:
    """Whether a left- or right-hand wall-follower from the start reaches a goal cell."""
    return any(
        _follow(maze.has_wall, maze.width, maze.height, set(maze.goals), maze.start, hand)
        for hand in (-1, 1)
    )


def legality_problems(maze: Maze) -> list[str]:
    """What makes ``maze`` illegal by the contest rules; empty when it is legal.

    Checked: closed boundary; start cell open on exactly one side; a goal of
    2x2 cells has one entrance and no wall on its centre post (a single goal
    cell has one entrance); every post outside the goal touches a wall; every
    cell reachable; the goal reachable; a wall-follower does not reach the goal.
    """
    problems = []
    w, h = maze.width, maze.height
    for x in range(w):
        for y_line, side in ((0, "south"), (h, "north")):
            if not maze.horizontal[y_line][x]:
                problems.append(f"the {side} boundary is open at x={x}")
    for y in range(h):
        for x_line, side in ((0, "west"), (w, "east")):
            if not maze.vertical[x_line][y]:
                problems.append(f"the {side} boundary is open at y={y}")
    openings = 4 - maze.wall_bits(maze.start).bit_count()
    if openings != 1:
        problems.append(f"the start cell {maze.start} is open on {openings} sides, not 1")
    goal_set = set(maze.goals)
    entrances = [
        (g, d)
        for g in maze.goals
        for d, (dx, dy) in enumerate(DELTAS)
        if not maze.has_wall(g, d)
        and maze.contains((g[0] + dx, g[1] + dy))
        and (g[0] + dx, g[1] + dy) not in goal_set
    ]
    xs = sorted({g[0] for g in maze.goals})
    ys = sorted({g[1] for g in maze.goals})
    is_square = len(maze.goals) == 4 and len(xs) == 2 and len(ys) == 2
    is_block = len(maze.goals) == 1 or (is_square and xs[1] == xs[0] + 1 and ys[1] == ys[0] + 1)
    if is_block and len(entrances) != 1:
        problems.append(f"the goal area has {len(entrances)} entrances, not 1")
    interior_posts = set()
    if is_block and len(maze.goals) == 4:
        post = (xs[1], ys[1])
        interior_posts.add(post)
        walls = _post_walls(maze, *post)
        if walls:
            problems.append(f"the goal's centre post {post} has {walls} walls, not 0")
    bare = [
        (px, py)
        for px in range(w + 1)
        for py in range(h + 1)
        if (px, py) not in interior_posts and _post_walls(maze, px, py) == 0
    ]
    if bare:
        listed = ", ".join(f"({px}, {py})" for px, py in bare[:8])
        more = f" and {len(bare) - 8} more" if len(bare) > 8 else ""
        problems.append(f"{len(bare)} posts touch no wall: {listed}{more}")
    reachable = maze.distances([maze.start])
    unreachable = w * h - len(reachable)
    if unreachable:
        problems.append(f"{unreachable} cells cannot be reached from the start")
    if not goal_set & reachable.keys():
        problems.append("no path from the start to the goal")
    elif wall_follower_reaches_goal(maze):
        problems.append("a wall-follower reaches the goal")
    return problems


def _post_walls(grid, px: int, py: int) -> int:
    """Walls touching the post at grid point (px, py), for a Maze or the generator's walls."""
    count = 0
    if py < grid.height and grid.vertical[px][py]:
        count += 1
    if py > 0 and grid.vertical[px][py - 1]:
        count += 1
    if px < grid.width and grid.horizontal[py][px]:
        count += 1
    if px > 0 and grid.horizontal[py][px - 1]:
        count += 1
    return count
