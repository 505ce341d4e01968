import pytest

from mousesim import mazegen
from mousesim.maze import DELTAS, EAST, NORTH, SOUTH, WEST, default_goals

SIZES = [(16, 16), (32, 32), (7, 7), (9, 13)]


def independent_checks(maze):
    """Rules checked here without legality_problems."""
    w, h = maze.size
    assert all(maze.horizontal[0]) and all(maze.horizontal[h]), "closed boundary"
    assert all(maze.vertical[0]) and all(maze.vertical[w]), "closed boundary"
    start = maze.start
    assert start == (0, 0)
    assert [maze.has_wall(start, d) for d in (NORTH, EAST, SOUTH, WEST)] == [
        False, True, True, True]
    goals = set(maze.goals)
    assert goals == set(default_goals(w, h))
    entrances = sum(
        1 for g in goals for d, (dx, dy) in enumerate(DELTAS)
        if not maze.has_wall(g, d) and (g[0] + dx, g[1] + dy) not in goals
    )
    assert entrances == 1
    if len(goals) == 4:  # no wall on the centre post
        cx, cy = max(goals)
        assert not maze.vertical[cx][cy] and not maze.vertical[cx][cy - 1]
        assert not maze.horizontal[cy][cx] and not maze.horizontal[cy][cx - 1]
    assert len(maze.distances([start])) == w * h, "every cell reachable"
    # more than one route: the maze has a cycle (more open walls than a tree)
    openings = sum(len(maze.neighbours(c)) for c in maze.cells()) // 2
    assert openings > w * h - 1


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_two_hundred_seeds_are_legal(size):
    for seed in range(200):
        maze = mazegen.generate(seed, *size)
        assert mazegen.legality_problems(maze) == [], seed
        independent_checks(maze)
        assert not mazegen.wall_follower_reaches_goal(maze)


def test_same_seed_same_maze_other_seed_other_maze():
    assert mazegen.generate(5) == mazegen.generate(5)
    assert len({mazegen.generate(s) for s in range(20)}) == 20


def test_knobs_change_the_maze():
    open_walls = []
    for loops in (0.0, 0.3):
        maze = mazegen.generate(3, config=mazegen.GeneratorConfig(loops=loops))
        assert mazegen.legality_problems(maze) == []
        open_walls.append(sum(len(maze.neighbours(c)) for c in maze.cells()))
    assert open_walls[1] > open_walls[0] + 20

    def straight_runs(maze):  # cells whose neighbours lie straight through
        return sum(
            1 for c in maze.cells()
            if sorted(maze.neighbours(c)) in (
                [(c[0] - 1, c[1]), (c[0] + 1, c[1])], [(c[0], c[1] - 1), (c[0], c[1] + 1)])
        )

    twisty = sum(straight_runs(mazegen.generate(s, config=mazegen.GeneratorConfig(
        straightness=0.0))) for s in range(10))
    straight = sum(straight_runs(mazegen.generate(s, config=mazegen.GeneratorConfig(
        straightness=0.9))) for s in range(10))
    assert straight > 1.5 * twisty


def test_bad_knobs_and_sizes():
    with pytest.raises(ValueError, match="loops"):
        mazegen.GeneratorConfig(loops=1.5)
    with pytest.raises(ValueError, match="legal"):
        mazegen.generate(1, 2, 2)


def test_legality_problems_finds_each_fault():
    maze = mazegen.generate(8)
    h = [list(row) for row in maze.horizontal]
    h[0][5] = False
    assert any("south boundary" in p for p in mazegen.legality_problems(
        maze.replace(horizontal=tuple(map(tuple, h)))))
    v = [list(col) for col in maze.vertical]
    v[1][0] = False  # open the start cell's east wall
    assert any("start cell" in p for p in mazegen.legality_problems(
        maze.replace(vertical=tuple(map(tuple, v)))))
    v = [list(col) for col in maze.vertical]
    v[8][8] = True  # a wall on the goal's centre post
    problems = mazegen.legality_problems(maze.replace(vertical=tuple(map(tuple, v))))
    assert any("centre post" in p for p in problems)
