"""What an mms program draws on the maze: its walls, cell colours and cell texts.

mms shows them over its maze; here they are kept for the recording, a layer of
the top-down map. The rules are mms's: a cell outside the maze, an unknown
direction or colour draws nothing; a wall is drawn on both its sides; a text
keeps at most ten printable characters, others shown as ``?``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..maze import EAST, NORTH, SOUTH, WEST, Maze

DIRECTION_LETTERS = {"n": NORTH, "e": EAST, "s": SOUTH, "w": WEST}
COLORS = {
    "k": "black", "b": "blue", "a": "gray", "c": "cyan", "g": "green", "o": "orange",
    "r": "red", "w": "white", "y": "yellow", "B": "dark blue", "C": "dark cyan",
    "A": "dark gray", "G": "dark green", "R": "dark red", "Y": "dark yellow",
}
"""mms's cell colours by their letter."""
MAX_TEXT = 10
"""mms shows at most this many characters of a cell's text."""


@dataclass
class Drawing:
    """The program's drawing. Each command takes its protocol arguments as text and says
    whether the drawing changed; a malformed number is a ValueError."""

    maze: Maze
    walls: set[tuple[int, int, int]] = field(default_factory=set)
    """(x, y, direction) of every wall the program set, both sides of it."""
    colors: dict[tuple[int, int], str] = field(default_factory=dict)
    texts: dict[tuple[int, int], str] = field(default_factory=dict)

    def _cell(self, x: str, y: str) -> tuple[int, int] | None:
        cell = (int(x), int(y))
        return cell if self.maze.contains(cell) else None

    def _wall(self, x: str, y: str, d: str, present: bool) -> bool:
        cell = self._cell(x, y)
        if cell is None or len(d) != 1 or d.lower() not in DIRECTION_LETTERS:
            return False
        direction = DIRECTION_LETTERS[d.lower()]
        other = (cell[0] + (direction == EAST) - (direction == WEST),
                 cell[1] + (direction == NORTH) - (direction == SOUTH))
        for side in ((*cell, direction), (*other, (direction + 2) % 4)):
            if present:
                self.walls.add(side)
            else:
                self.walls.discard(side)
        return True

    def set_wall(self, x: str, y: str, d: str) -> bool:
        return self._wall(x, y, d, True)

    def clear_wall(self, x: str, y: str, d: str) -> bool:
        return self._wall(x, y, d, False)

    def set_color(self, x: str, y: str, color: str) -> bool:
        cell = self._cell(x, y)
        if cell is None or color not in COLORS:
            return False
        self.colors[cell] = color
        return True

    def clear_color(self, x: str, y: str) -> bool:
        return self._clear(self.colors, x, y)

    def clear_all_colors(self) -> bool:
        return self._clear_all(self.colors)

    def set_text(self, x: str, y: str, text: str) -> bool:
        cell = self._cell(x, y)
        if cell is None:
            return False
        self.texts[cell] = "".join(c if " " <= c <= "~" else "?" for c in text)[:MAX_TEXT]
        return True

    def clear_text(self, x: str, y: str) -> bool:
        return self._clear(self.texts, x, y)

    def clear_all_texts(self) -> bool:
        return self._clear_all(self.texts)

    def _clear(self, layer: dict, x: str, y: str) -> bool:
        cell = self._cell(x, y)
        return cell is not None and layer.pop(cell, None) is not None

    @staticmethod
    def _clear_all(layer: dict) -> bool:
        changed = bool(layer)
        layer.clear()
        return changed
