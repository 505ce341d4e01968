"""The maze model and its file formats.

A maze is a grid of ``width`` x ``height`` cells; cell ``(x, y)`` has ``(0, 0)``
in the south-west corner, x growing east and y growing north. Walls lie on the
grid lines between cells: horizontal wall lines ``y = 0 .. height`` and vertical
wall lines ``x = 0 .. width``.

File formats (chosen by extension in :func:`load` and :func:`save`):

- ``.txt``: the text format of the public micromouseonline/mazefiles collection:
  posts ``o``, horizontal walls ``---``, vertical walls ``|``, ``S`` start and
  ``G`` goal cells; a W x H maze is 2H+1 lines of 4W+1 characters.
- ``.num``: the mms simulator's text format, one line ``x y N E S W`` per cell
  (1 = wall).
- ``.maz``: 256 bytes, one per cell of a 16 x 16 maze at index ``x * 16 + y``,
  bits N=1, E=2, S=4, W=8.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError

Cell = tuple[int, int]

MAX_SIZE = 32  # cells, the half-size contest's largest maze

# Directions, with the .maz/.num wall bits.
NORTH, EAST, SOUTH, WEST = 0, 1, 2, 3
DIRECTION_NAMES = ("N", "E", "S", "W")
DELTAS: tuple[Cell, ...] = ((0, 1), (1, 0), (0, -1), (-1, 0))
WALL_BITS = (1, 2, 4, 8)


class MazeFormatError(InputError):
    """A maze file that cannot be read, with the place at fault."""


@dataclass(frozen=True)
class Maze:
    """An immutable maze.

    ``horizontal[y][x]`` is the wall on horizontal line ``y`` (``0..height``)
    below cell ``(x, y)``; ``vertical[x][y]`` is the wall on vertical line
    ``x`` (``0..width``) west of cell ``(x, y)``.
    """

    width: int
    height: int
    horizontal: tuple[tuple[bool, ...], ...]
    vertical: tuple[tuple[bool, ...], ...]
    start: Cell = (0, 0)
    goals: tuple[Cell, ...] = ()
    #: Whether the start and goal are drawn in the text format. False for files
    #: that came without ``S`` and ``G``, so that they are written back as read.
    marked: bool = True
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not (1 <= self.width <= MAX_SIZE and 1 <= self.height <= MAX_SIZE):
            raise ValueError(f"maze size {self.width}x{self.height} is outside 1x1..32x32")
        if len(self.horizontal) != self.height + 1 or any(
            len(row) != self.width for row in self.horizontal
        ):
            raise ValueError("horizontal walls must be (height + 1) rows of width")
        if len(self.vertical) != self.width + 1 or any(
            len(col) != self.height for col in self.vertical
        ):
            raise ValueError("vertical walls must be (width + 1) columns of height")
        for cell in (self.start, *self.goals):
            if not self.contains(cell):
                raise ValueError(f"cell {cell} is outside the {self.width}x{self.height} maze")
        if not self.goals:
            object.__setattr__(self, "goals", default_goals(self.width, self.height))
        object.__setattr__(self, "goals", tuple(sorted(set(self.goals))))

    # -- construction -------------------------------------------------------

    @classmethod
    def from_cell_walls(
        cls,
        width: int,
        height: int,
        has_wall,
        **kwargs,
    ) -> Maze:
        """Build from ``has_wall(cell, direction) -> bool``, read on each wall once."""
        horizontal = tuple(
            tuple(
                has_wall((x, y), SOUTH) if y < height else has_wall((x, y - 1), NORTH)
                for x in range(width)
            )
            for y in range(height + 1)
        )
        vertical = tuple(
            tuple(
                has_wall((x, y), WEST) if x < width else has_wall((x - 1, y), EAST)
                for y in range(height)
            )
            for x in range(width + 1)
        )
        return cls(width, height, horizontal, vertical, **kwargs)

    def replace(self, **changes) -> Maze:
        """A copy with some fields changed (for example ``start`` or ``goals``)."""
        return dataclasses.replace(self, **changes)

    # -- queries ------------------------------------------------------------

    @property
    def size(self) -> tuple[int, int]:
        return (self.width, self.height)

    def contains(self, cell: Cell) -> bool:
        x, y = cell
        return 0 <= x < self.width and 0 <= y < self.height

    def cells(self) -> Iterator[Cell]:
        for y in range(self.height):
            for x in range(self.width):
                yield (x, y)

    def has_wall(self, cell: Cell, direction: int) -> bool:
        """Whether ``cell`` has a wall on its side ``direction`` (NORTH..WEST)."""
        x, y = cell
        if direction == NORTH:
            return self.horizontal[y + 1][x]
        if direction == SOUTH:
            return self.horizontal[y][x]
        if direction == EAST:
            return self.vertical[x + 1][y]
        if direction == WEST:
            return self.vertical[x][y]
        raise ValueError(f"direction must be 0..3 (N, E, S, W), not {direction!r}")

    def wall_bits(self, cell: Cell) -> int:
        """The cell's walls as N=1, E=2, S=4, W=8."""
        return sum(bit for d, bit in enumerate(WALL_BITS) if self.has_wall(cell, d))

    def neighbours(self, cell: Cell) -> list[Cell]:
        """Cells reachable from ``cell`` in one move (no wall between)."""
        x, y = cell
        return [
            (x + dx, y + dy)
            for d, (dx, dy) in enumerate(DELTAS)
            if not self.has_wall(cell, d) and self.contains((x + dx, y + dy))
        ]

    def distances(self, targets: Iterable[Cell]) -> dict[Cell, int]:
        """Cell moves from every reachable cell to the nearest of ``targets``."""
        dist: dict[Cell, int] = {}
        queue: deque[Cell] = deque()
        for t in targets:
            dist[t] = 0
            queue.append(t)
        while queue:
            cell = queue.popleft()
            for n in self.neighbours(cell):
                if n not in dist:
                    dist[n] = dist[cell] + 1
                    queue.append(n)
        return dist

    def shortest_path(self, start: Cell | None = None) -> list[Cell] | None:
        """The cells of a shortest route from ``start`` to the nearest goal, or None."""
        start = self.start if start is None else start
        dist = self.distances(self.goals)
        if start not in dist:
            return None
        path = [start]
        while dist[path[-1]] > 0:
            here = path[-1]
            path.append(min(self.neighbours(here), key=lambda n: dist.get(n, 1 << 30)))
        return path

    def shortest_path_length(self) -> int | None:
        """Cell moves from the start to the nearest goal cell, or None without a path."""
        path = self.shortest_path()
        return None if path is None else len(path) - 1


def default_goals(width: int, height: int) -> tuple[Cell, ...]:
    """The classic goal: the centre 2x2 cells, or the centre cell along odd sides."""
    xs = [width // 2] if width % 2 else [width // 2 - 1, width // 2]
    ys = [height // 2] if height % 2 else [height // 2 - 1, height // 2]
    return tuple((x, y) for x in xs for y in ys)


# -- text format (mazefiles) --------------------------------------------------

TEXT_CELL_MARKS = {"S", "G"}


MIN_TEXT_LINES = 3
"""A post line, a line of cells, a post line: the smallest maze text."""


def parse_text(text: str, path: str | os.PathLike | None = None) -> Maze:
    """Parse the mazefiles text format; raise :class:`MazeFormatError` on bad input."""
    if "\x00" in text:
        raise MazeFormatError(path, f"byte {text.index(chr(0)) + 1}",
                              "binary data, not a maze text")
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise MazeFormatError(path, None, "the file is empty")
    for i, line in enumerate(lines):
        for j, ch in enumerate(line):
            if ch not in " o-|SG":
                raise MazeFormatError(
                    path, f"line {i + 1}, column {j + 1}", f"unexpected character {ch!r}"
                )
    columns = len(lines[0].rstrip())
    if columns < 5 or (columns - 1) % 4:
        raise MazeFormatError(
            path, "line 1", f"a post line must have 4*W+1 characters, this one has {columns}"
        )
    width = (columns - 1) // 4
    if len(lines) < MIN_TEXT_LINES:
        raise MazeFormatError(
            path, f"line {len(lines) + 1}", "the maze is truncated: it needs a post line, "
            "a line of cells and a post line at least")
    if len(lines) % 2 == 0:
        raise MazeFormatError(
            path, f"line {len(lines)}", "the maze is truncated: it must end with a post line"
        )
    height = (len(lines) - 1) // 2
    if width > MAX_SIZE or height > MAX_SIZE:
        raise MazeFormatError(path, None, f"maze of {width}x{height} cells exceeds 32x32")
    for i, line in enumerate(lines):
        # Blanks past the last column are trailing whitespace; anything else
        # off the width of line 1 is a ragged line.
        if len(line) < columns or line[columns:].strip():
            raise MazeFormatError(
                path,
                f"line {i + 1}",
                f"ragged line: {len(line.rstrip())} characters where line 1 has {columns}",
            )
    lines = [line[:columns] for line in lines]

    def bad(i: int, j: int, message: str) -> MazeFormatError:
        return MazeFormatError(path, f"line {i + 1}, column {j + 1}", message)

    horizontal = []
    for y in range(height + 1):
        i = 2 * (height - y)
        row = []
        for x in range(width + 1):
            if lines[i][4 * x] != "o":
                raise bad(i, 4 * x, f"missing post: expected 'o', found {lines[i][4 * x]!r}")
        for x in range(width):
            segment = lines[i][4 * x + 1 : 4 * x + 4]
            if segment not in ("---", "   "):
                raise bad(i, 4 * x + 1, f"a horizontal wall is '---' or blank, not {segment!r}")
            row.append(segment == "---")
        horizontal.append(tuple(row))

    vertical: list[list[bool]] = [[False] * height for _ in range(width + 1)]
    start: Cell | None = None
    goals: list[Cell] = []
    for y in range(height):
        i = 2 * (height - y) - 1
        for x in range(width + 1):
            ch = lines[i][4 * x]
            if ch not in "| ":
                raise bad(i, 4 * x, f"a vertical wall is '|' or blank, not {ch!r}")
            vertical[x][y] = ch == "|"
        for x in range(width):
            body = lines[i][4 * x + 1 : 4 * x + 4]
            if any(c not in " SG" for c in body):
                raise bad(i, 4 * x + 1, f"a cell holds blanks, 'S' or 'G', not {body!r}")
            marks = body.replace(" ", "")
            if len(marks) > 1:
                raise bad(i, 4 * x + 1, f"a cell holds one mark at most, not {body!r}")
            if marks == "S":
                if start is not None:
                    raise bad(i, 4 * x + 1, f"a second start cell; the first is {start}")
                start = (x, y)
            elif marks == "G":
                goals.append((x, y))

    return Maze(
        width,
        height,
        tuple(horizontal),
        tuple(tuple(col) for col in vertical),
        start=(0, 0) if start is None else start,
        goals=tuple(goals),
        marked=start is not None or bool(goals),
        name=Path(path).stem if path else "",
    )


def format_text(maze: Maze, path_cells: Iterable[Cell] = ()) -> str:
    """The maze in the mazefiles text format (with ``*`` on ``path_cells`` if given)."""
    on_path = set(path_cells)
    goals = set(maze.goals)
    out = []
    for y in range(maze.height, -1, -1):
        out.append(
            "o"
            + "o".join("---" if maze.horizontal[y][x] else "   " for x in range(maze.width))
            + "o"
        )
        if y == 0:
            break
        row = y - 1
        parts = []
        for x in range(maze.width + 1):
            parts.append("|" if maze.vertical[x][row] else " ")
            if x < maze.width:
                cell = (x, row)
                mark = " "
                if maze.marked and cell == maze.start:
                    mark = "S"
                elif maze.marked and cell in goals:
                    mark = "G"
                elif cell in on_path:
                    mark = "*"
                parts.append(f" {mark} ")
        out.append("".join(parts))
    return "\n".join(out) + "\n"


# -- mms .num format -------------------------------------------------------------


NUM_FIELD = re.compile(r"-?[0-9]+")
"""A whole number of a .num line (ASCII digits: ``str.isdigit`` takes superscripts)."""


def parse_num(text: str, path: str | os.PathLike | None = None) -> Maze:
    """Parse the mms ``.num`` format: ``x y N E S W`` per cell, 1 for a wall."""
    if "\x00" in text:
        raise MazeFormatError(path, f"byte {text.index(chr(0)) + 1}",
                              "binary data, not a .num text")
    walls: dict[Cell, tuple[int, tuple[bool, bool, bool, bool]]] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.split()
        if len(fields) != 6 or not all(NUM_FIELD.fullmatch(f) for f in fields):
            raise MazeFormatError(path, f"line {number}", f"expected 'x y N E S W', got {line!r}")
        x, y, *bits = (int(f) for f in fields)
        if any(b not in (0, 1) for b in bits):
            raise MazeFormatError(path, f"line {number}", "wall flags are 0 or 1")
        if not (0 <= x < MAX_SIZE and 0 <= y < MAX_SIZE):
            raise MazeFormatError(path, f"line {number}", f"cell ({x}, {y}) outside 32x32")
        if (x, y) in walls:
            raise MazeFormatError(path, f"line {number}", f"cell ({x}, {y}) given twice")
        walls[(x, y)] = (number, tuple(bool(b) for b in bits))
    if not walls:
        raise MazeFormatError(path, None, "the file is empty")
    width = max(x for x, _ in walls) + 1
    height = max(y for _, y in walls) + 1
    for y in range(height):
        for x in range(width):
            if (x, y) not in walls:
                raise MazeFormatError(path, None, f"truncated: no line for cell ({x}, {y})")
    for (x, y), (number, bits) in walls.items():
        for d, (dx, dy) in enumerate(DELTAS):
            other = walls.get((x + dx, y + dy))
            if other is not None and other[1][(d + 2) % 4] != bits[d]:
                raise MazeFormatError(
                    path,
                    f"line {number}",
                    f"cell ({x}, {y}) {DIRECTION_NAMES[d]} wall disagrees with"
                    f" cell ({x + dx}, {y + dy}) on line {other[0]}",
                )
    return Maze.from_cell_walls(
        width,
        height,
        lambda cell, d: walls[cell][1][d],
        name=Path(path).stem if path else "",
    )


def format_num(maze: Maze) -> str:
    lines = []
    for x in range(maze.width):
        for y in range(maze.height):
            bits = " ".join(str(int(maze.has_wall((x, y), d))) for d in range(4))
            lines.append(f"{x} {y} {bits}")
    return "\n".join(lines) + "\n"


# -- binary .maz format ------------------------------------------------------------

MAZ_SIZE = 16


def parse_maz(data: bytes, path: str | os.PathLike | None = None) -> Maze:
    """Parse the 256-byte binary ``.maz`` format (16x16, index ``x * 16 + y``)."""
    n = MAZ_SIZE
    if len(data) != n * n:
        raise MazeFormatError(path, f"byte {min(len(data), n * n) + 1}",
                              f"a .maz file has {n * n} bytes, this one has {len(data)}")
    for index, byte in enumerate(data):
        if byte > 15:
            raise MazeFormatError(path, f"byte {index + 1}",
                                  f"wall byte {byte:#04x} has bits above 15")
        x, y = divmod(index, n)
        for d, (dx, dy) in enumerate(DELTAS):
            nx, ny = x + dx, y + dy
            if 0 <= nx < n and 0 <= ny < n:
                mine = bool(byte & WALL_BITS[d])
                theirs = bool(data[nx * n + ny] & WALL_BITS[(d + 2) % 4])
                if mine != theirs:
                    raise MazeFormatError(
                        path,
                        f"byte {index + 1}",
                        f"cell ({x}, {y}) {DIRECTION_NAMES[d]} wall disagrees with"
                        f" cell ({nx}, {ny}) at byte {nx * n + ny + 1}",
                    )
    return Maze.from_cell_walls(
        n, n, lambda cell, d: bool(data[cell[0] * n + cell[1]] & WALL_BITS[d]),
        name=Path(path).stem if path else "",
    )


def format_maz(maze: Maze) -> bytes:
    if maze.size != (MAZ_SIZE, MAZ_SIZE):
        raise ValueError(f".maz holds 16x16 mazes only, this one is {maze.width}x{maze.height}")
    return bytes(maze.wall_bits((x, y)) for x in range(MAZ_SIZE) for y in range(MAZ_SIZE))


# -- files -------------------------------------------------------------------------

FORMATS = (".txt", ".num", ".maz")


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise MazeFormatError(path, None, f"unknown maze format {suffix or '(none)'!r}; "
                              f"use one of {', '.join(FORMATS)}")
    return suffix


def load(
    path: str | os.PathLike, *, start: Cell | None = None, goals: Iterable[Cell] | None = None
) -> Maze:
    """Read a maze file, the format chosen by extension; override start or goals if given."""
    path = Path(path)
    _suffix(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise MazeFormatError(path, None, error.strerror or str(error)) from None
    return loads(data, path, start=start, goals=goals)


def loads(
    data: bytes, path: str | os.PathLike, *, start: Cell | None = None,
    goals: Iterable[Cell] | None = None
) -> Maze:
    """A maze file's content, read as :func:`load` reads the file ``path`` (its format by
    the extension, errors naming it)."""
    path = Path(path)
    suffix = _suffix(path)
    if suffix == ".maz":
        maze = parse_maz(data, path)
    else:
        try:
            text = data.decode("ascii")
        except UnicodeDecodeError as error:
            raise MazeFormatError(
                path, f"byte {error.start + 1}", "binary data, not a maze text"
            ) from None
        maze = parse_text(text, path) if suffix == ".txt" else parse_num(text, path)
    changes = {}
    if start is not None:
        changes["start"] = tuple(start)
    if goals is not None:
        changes["goals"] = tuple(tuple(g) for g in goals)
    try:
        return maze.replace(**changes) if changes else maze
    except ValueError as error:
        raise MazeFormatError(path, None, str(error)) from None


BUNDLED_DIR = Path(__file__).with_name("mazes")
"""Contest mazes that ship with mousesim (their sources in its README.md)."""
DEFAULT_MAZE = "AAMC15Maze"
"""The bundled maze a mission runs on when none is named."""


def bundled() -> dict[str, Path]:
    """The bundled mazes by name (the file name without its extension)."""
    return {p.stem: p for p in sorted(BUNDLED_DIR.iterdir()) if p.suffix.lower() in FORMATS}


def find(name: str | os.PathLike) -> Path:
    """A maze file's path: ``name`` itself when it exists, else the bundled maze of that
    name (``AAMC15Maze`` or ``AAMC15Maze.txt``)."""
    path = Path(name)
    if path.exists() or path.parent != Path("."):
        return path
    known = bundled()
    stem = path.stem if path.suffix.lower() in FORMATS else path.name
    if stem in known:
        return known[stem]
    raise MazeFormatError(path, None, "no such file, and no bundled maze of that name "
                          "(python -m mousesim maze list shows them)")


def dumps(maze: Maze, suffix: str) -> bytes:
    """The maze encoded in the format of ``suffix`` (.txt, .num, .maz)."""
    if suffix == ".maz":
        return format_maz(maze)
    if suffix == ".num":
        return format_num(maze).encode("ascii")
    return format_text(maze).encode("ascii")


def save(maze: Maze, path: str | os.PathLike) -> None:
    """Write a maze file atomically: a failure leaves no partial file behind."""
    from . import output

    path = Path(path)
    output.write(path, dumps(maze, _suffix(path)))
