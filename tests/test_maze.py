from collections import deque

import pytest
from conftest import AAMC15, maze_files

from mousesim import maze as mz
from mousesim.maze import EAST, NORTH, SOUTH, WEST, Maze, MazeFormatError


def text_bfs(text: str) -> int | None:
    """Shortest start-to-goal moves computed on the raw text, independent of Maze."""
    lines = [line.rstrip("\r") for line in text.splitlines() if line.strip()]
    height, width = (len(lines) - 1) // 2, (len(lines[0]) - 1) // 4

    def char(row, col):
        return lines[row][col] if col < len(lines[row]) else " "

    def content(x, y):
        return char(2 * (height - y) - 1, 4 * x + 2)

    cells = [(x, y) for x in range(width) for y in range(height)]
    start = next((c for c in cells if content(*c) == "S"), (0, 0))
    goals = {c for c in cells if content(*c) == "G"} or set(mz.default_goals(width, height))
    dist = {start: 0}
    queue = deque([start])
    while queue:
        x, y = queue.popleft()
        if (x, y) in goals:
            return dist[(x, y)]
        row = 2 * (height - y) - 1
        steps = [
            ((x, y + 1), char(row - 1, 4 * x + 2) == " "),
            ((x, y - 1), char(row + 1, 4 * x + 2) == " "),
            ((x + 1, y), char(row, 4 * x + 4) == " "),
            ((x - 1, y), char(row, 4 * x) == " "),
        ]
        for n, open_ in steps:
            if open_ and 0 <= n[0] < width and 0 <= n[1] < height and n not in dist:
                dist[n] = dist[(x, y)] + 1
                queue.append(n)
    return None


def normalized(text: str) -> list[str]:
    return [line.rstrip() for line in text.splitlines() if line.strip()]


ALL = maze_files()


@pytest.mark.parametrize("path", ALL, ids=[f"{p.parent.name}/{p.name}" for p in ALL])
def test_every_shared_maze_round_trips_and_paths_agree(path):
    text = path.read_text()
    maze = mz.load(path)
    assert normalized(mz.format_text(maze)) == normalized(text)
    assert maze.shortest_path_length() == text_bfs(text)
    # .num keeps every wall; .maz too for 16x16 mazes
    assert mz.parse_num(mz.format_num(maze)).horizontal == maze.horizontal
    assert mz.parse_num(mz.format_num(maze)).vertical == maze.vertical
    if maze.size == (16, 16):
        back = mz.parse_maz(mz.format_maz(maze))
        assert (back.horizontal, back.vertical) == (maze.horizontal, maze.vertical)


def test_shared_maze_collection_is_there(shared_mazes):
    assert len(maze_files("classic")) > 100
    assert len(maze_files("halfsize")) > 10


def test_known_maze_facts(shared_mazes):
    maze = mz.load(AAMC15)
    assert maze.size == (16, 16)
    assert maze.start == (0, 0)
    assert maze.goals == ((7, 7), (7, 8), (8, 7), (8, 8))
    # the start cell: walled west, south and east, open north
    assert [maze.has_wall((0, 0), d) for d in (NORTH, EAST, SOUTH, WEST)] == [
        False, True, True, True]
    assert maze.neighbours((0, 0)) == [(0, 1)]
    assert mz.load(shared_mazes / "classic" / "001.txt").shortest_path_length() is None


def test_sizes_and_odd_goals(shared_mazes):
    sizes = {mz.load(p).size for p in maze_files("halfsize")}
    assert {(32, 32), (21, 21), (16, 16)} <= sizes
    taiwan = mz.load(shared_mazes / "halfsize" / "taiwan2013hef.txt")
    assert taiwan.size == (21, 21)
    assert 1 <= len(taiwan.goals) <= 12


def test_defaults_when_the_file_has_no_marks(shared_mazes):
    maze = mz.load(shared_mazes / "training" / "minimaze.txt")
    assert not maze.marked
    assert maze.start == (0, 0)
    assert maze.goals == ((7, 7), (7, 8), (8, 7), (8, 8))
    assert mz.default_goals(5, 7) == ((2, 3),)
    assert mz.default_goals(5, 6) == ((2, 2), (2, 3))


def test_start_and_goal_overrides():
    maze = mz.load(AAMC15, start=(1, 0), goals=[(3, 3)])
    assert maze.start == (1, 0) and maze.goals == ((3, 3),)
    with pytest.raises(MazeFormatError, match="outside"):
        mz.load(AAMC15, goals=[(16, 3)])


def closed_box(width, height, **kwargs) -> Maze:
    return Maze.from_cell_walls(
        width,
        height,
        lambda c, d: (d == WEST and c[0] == 0) or (d == EAST and c[0] == width - 1)
        or (d == SOUTH and c[1] == 0) or (d == NORTH and c[1] == height - 1),
        **kwargs,
    )


@pytest.mark.parametrize("size", [(1, 1), (1, 5), (7, 3), (32, 32), (32, 5)])
def test_any_size_round_trips_in_text_and_num(size):
    maze = closed_box(*size)
    assert mz.parse_text(mz.format_text(maze)) == maze
    assert mz.parse_num(mz.format_num(maze)).horizontal == maze.horizontal
    assert len(maze.distances([(0, 0)])) == size[0] * size[1]


def test_walls_are_shared_between_neighbours():
    maze = closed_box(3, 3)
    assert maze.has_wall((0, 0), WEST) and not maze.has_wall((0, 0), EAST)
    assert maze.has_wall((2, 1), EAST) == maze.vertical[3][1]
    assert maze.wall_bits((0, 0)) == 4 | 8  # south and west


def test_maze_is_immutable():
    maze = closed_box(2, 2)
    with pytest.raises(AttributeError):
        maze.width = 3
    with pytest.raises(ValueError, match="outside"):
        closed_box(33, 2)


def test_maz_rejects_one_sided_walls():
    data = bytearray(mz.format_maz(closed_box(16, 16)))
    data[0] |= 1  # north wall of (0, 0) that (0, 1) does not have
    with pytest.raises(MazeFormatError, match="byte 1"):
        mz.parse_maz(bytes(data))


def test_num_rejects_one_sided_walls():
    lines = mz.format_num(closed_box(2, 2)).splitlines()
    lines[0] = "0 0 1 0 1 1"
    with pytest.raises(MazeFormatError, match="line 1"):
        mz.parse_num("\n".join(lines))


@pytest.mark.parametrize("text, where", [("o---o---o\n", "line 2"), ("o---o\n\n\n", "line 2"),
                                         ("o---o\n|   |\n", "line 3")])
def test_a_text_maze_without_a_row_of_cells_is_a_format_error(text, where):
    with pytest.raises(MazeFormatError, match="truncated") as caught:
        mz.parse_text(text, "m.txt")
    assert caught.value.where == where


@pytest.mark.parametrize("field", ["--1", "1-", "²", "+1", "0x1"])
def test_a_num_field_that_is_not_a_whole_number_names_its_line(field):
    with pytest.raises(MazeFormatError, match="expected 'x y N E S W'") as caught:
        mz.parse_num(f"0 0 1 0 1 1\n0 1 0 {field} 1 1\n", "m.num")
    assert caught.value.where == "line 2"
