"""Other people's algorithms on the physical mouse: the mms protocol.

Programs written for mackorone/mms, in any language, drive the simulated mouse
unchanged (:func:`run_program`, or ``python -m mousesim mms``); an algorithm in
Python can use :class:`Mouse`, the same commands as methods, in-process
(:func:`run_algorithm`). Either way every move is a physical one, by the
firmware's motion layer in MuJoCo, and every wall answer comes from the mouse's
own sensors unless the maze file is asked instead (``walls="truth"``).

    from mousesim import maze, mms

    def left_wall_follower(mouse):
        while True:
            if not mouse.wall_left():
                mouse.turn_left()
            while mouse.wall_front():
                mouse.turn_right()
            mouse.move_forward()

    report = mms.run_algorithm(left_wall_follower, maze.load("maze.txt"))
"""

from __future__ import annotations

from collections.abc import Callable

from ..maze import Maze
from ..runner import MissionConfig
from .process import ProgramError, run_program
from .session import MmsSession, StopSession

__all__ = ["Mouse", "MouseCrashedError", "MmsSession", "ProgramError", "run_algorithm",
           "run_program"]


class MouseCrashedError(Exception):
    """A move could not be completed: the mouse stopped short of a wall, or touched one."""


class Mouse:
    """mms's mouse API in Python, answered by an :class:`MmsSession` (the same protocol
    lines, so the same rules and the same recording)."""

    def __init__(self, session: MmsSession):
        self.session = session

    def _ask(self, line: str) -> str | None:
        return self.session.execute(line)

    def maze_width(self) -> int:
        return int(self._ask("mazeWidth"))

    def maze_height(self) -> int:
        return int(self._ask("mazeHeight"))

    def wall_front(self, half_steps: int = 0) -> bool:
        return self._ask(f"wallFront {half_steps}") == "true"

    def wall_right(self, half_steps: int = 0) -> bool:
        return self._ask(f"wallRight {half_steps}") == "true"

    def wall_left(self, half_steps: int = 0) -> bool:
        return self._ask(f"wallLeft {half_steps}") == "true"

    def wall_back(self, half_steps: int = 0) -> bool:
        return self._ask(f"wallBack {half_steps}") == "true"

    def _move(self, line: str) -> None:
        if self._ask(line) != "ack":
            raise MouseCrashedError(line)

    def move_forward(self, cells: int = 1) -> None:
        self._move(f"moveForward {cells}")

    def move_forward_half(self, half_steps: int = 1) -> None:
        self._move(f"moveForwardHalf {half_steps}")

    def turn_right(self) -> None:
        self._move("turnRight")

    def turn_left(self) -> None:
        self._move("turnLeft")

    def turn_right_45(self) -> None:
        self._move("turnRight45")

    def turn_left_45(self) -> None:
        self._move("turnLeft45")

    def set_wall(self, x: int, y: int, direction: str) -> None:
        self._ask(f"setWall {x} {y} {direction}")

    def clear_wall(self, x: int, y: int, direction: str) -> None:
        self._ask(f"clearWall {x} {y} {direction}")

    def set_color(self, x: int, y: int, color: str) -> None:
        self._ask(f"setColor {x} {y} {color}")

    def clear_color(self, x: int, y: int) -> None:
        self._ask(f"clearColor {x} {y}")

    def clear_all_color(self) -> None:
        self._ask("clearAllColor")

    def set_text(self, x: int, y: int, text: str) -> None:
        self._ask(f"setText {x} {y} {text}")

    def clear_text(self, x: int, y: int) -> None:
        self._ask(f"clearText {x} {y}")

    def clear_all_text(self) -> None:
        self._ask("clearAllText")

    def was_reset(self) -> bool:
        return self._ask("wasReset") == "true"

    def ack_reset(self) -> None:
        self._ask("ackReset")

    def get_stat(self, name: str) -> float:
        return float(self._ask(f"getStat {name}"))


def run_algorithm(algorithm: Callable[[Mouse], object], maze: Maze,
                  config: MissionConfig | None = None, *, seed: int = 0,
                  walls: str = "sensed", observer=None) -> dict:
    """Run ``algorithm(mouse)`` on the simulated mouse to its end (it returns, raises
    :class:`MouseCrashedError`, or the time limit ends it); the run report."""
    session = MmsSession(maze, config, seed=seed, walls=walls, observer=observer)
    ended = "the algorithm returned"
    try:
        algorithm(Mouse(session))
    except StopSession as stop:
        ended = str(stop)
    except MouseCrashedError as crash:
        ended = f"the algorithm stopped on a crash ({crash})"
    report = session.report(ended=ended, program=[getattr(algorithm, "__name__", "")])
    session.finish(report)
    return report
