"""One mms run: protocol commands answered by the simulated mouse.

:class:`MmsSession` answers each command line of mackorone/mms's protocol with
the simulated mouse: moves are executed by the firmware's motion layer in
MuJoCo (:class:`~controllers.cells.CellDriver`), walls are what the mouse's own
ToF sensors see where it stands (``walls="sensed"``) or what the maze file says
(``"truth"``, for debugging an algorithm apart from sensing). Rules as mms has
them: an invalid command is ignored, commands without a response send none,
``crash`` when a move cannot be completed (the mouse stops short of the wall,
or touched one); the program's walls, colours and texts are kept for the
recording.
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from collections.abc import Callable, Sequence

from controllers.cells import ACK, CRASH, CellDriver
from controllers.hal import Telemetry

from ..maze import Maze
from ..runner import MissionConfig, geometry_for, wall_map_errors
from ..sim import PhysicsWarning, Simulator
from .drawing import Drawing
from .stats import RESET_PENALTY, MmsStats

WALLS = ("sensed", "truth")
TURNS = {"turnRight": 2, "turnRight90": 2, "turnLeft": -2, "turnLeft90": -2,
         "turnRight45": 1, "turnLeft45": -1}
"""The turn commands, in eighths of a turn clockwise."""
WALL_QUERIES = {"wallFront": 0, "wallRight": 2, "wallBack": 4, "wallLeft": 6}
"""The wall queries, as eighths of a turn clockwise from the heading."""
SETTLE_S = 0.07
"""After a move, the mouse stands this long, so that every ToF part has ranged at
least twice where it stands (the VL53L0X every 33 ms)."""
RANGING_S = 0.033
"""One front ranging (the VL53L0X's timing budget)."""
RANGE_AGAIN_S = 0.3
"""Standing, the mouse waits up to this long (a ranging at a time) for a front ranging
of a wall: close to a wall the VL53L0X loses some; beyond its range it never comes."""
STALL_S = 20.0
"""A move that has not ended after this much simulated time is given up: crash."""


class StopSession(Exception):
    """The session ends: the time limit, a physics failure."""


class MmsSession:
    """One mms run: the simulated mouse answering protocol commands, one at a time."""

    def __init__(self, maze: Maze, config: MissionConfig | None = None, *, seed: int = 0,
                 walls: str = "sensed", observer=None):
        if walls not in WALLS:
            raise ValueError(f"walls must be one of {', '.join(WALLS)}, not {walls!r}")
        self.config = config or MissionConfig()
        self.maze, self.seed, self.walls_from, self.observer = maze, seed, walls, observer
        self.sim = Simulator(maze, self.config.sim, seed=seed)
        geometry = geometry_for(self.sim, maze, self.config.run.time_limit_s)
        self.driver = CellDriver(dataclasses.replace(
            self.config.firmware_for(self.sim.scale.name), geometry=geometry))
        self.start_position = self.driver.position
        self.stats = MmsStats()
        self.drawing = Drawing(maze)
        self.commands = self.invalid = self.crashes = 0
        self.reached_goal = False
        self.failure: str | None = None
        self.max_speed = 0.0
        self._wall_start = time.perf_counter()
        self.readings = self.sim.readings()
        self._program_log: deque[str] = deque()
        self._commands = self._handlers()
        if observer:
            observer.start(self.sim, self.driver.telemetry())
        self._stand(SETTLE_S)

    def program_log(self, line: str) -> None:
        """A line the program wrote to its stderr (from any thread): for the recording."""
        self._program_log.append(line)

    def _forward_log(self) -> None:
        while self._program_log:
            line = self._program_log.popleft()
            if self.observer is not None and hasattr(self.observer, "program_log"):
                self.observer.program_log(line)

    # -- the protocol ----------------------------------------------------------------

    def execute(self, line: str) -> str | None:
        """The response to one command line, or None (no response, or invalid)."""
        self._forward_log()
        self.commands += 1
        response = self._execute(line.strip())
        if response is _INVALID:
            self.invalid += 1
            response = None
        if self.observer is not None and hasattr(self.observer, "protocol"):
            self.observer.protocol(line.strip(), response)
        return response

    def _execute(self, line: str):
        if line.startswith("setText"):
            return self._set_text(line)
        tokens = line.split()
        if not tokens:
            return _INVALID
        name, args = tokens[0], tokens[1:]
        handler = self._commands.get(name)
        if handler is None:
            return _INVALID
        try:
            return handler(*args)
        except (TypeError, ValueError):  # wrong number or form of arguments: mms ignores it
            return _INVALID

    def _handlers(self) -> dict[str, Callable]:
        handlers = {
            "mazeWidth": lambda: str(self.maze.width),
            "mazeHeight": lambda: str(self.maze.height),
            "moveForward": lambda n="1": self._forward(2 * _int(n)),
            "moveForwardHalf": lambda n="1": self._forward(_int(n)),
            "setWall": self._draw(self.drawing.set_wall),
            "clearWall": self._draw(self.drawing.clear_wall),
            "setColor": self._draw(self.drawing.set_color),
            "clearColor": self._draw(self.drawing.clear_color),
            "clearAllColor": self._draw(self.drawing.clear_all_colors),
            "clearText": self._draw(self.drawing.clear_text),
            "clearAllText": self._draw(self.drawing.clear_all_texts),
            "wasReset": lambda: "false",  # the simulated operator never presses it
            "ackReset": self._ack_reset,
            "getStat": lambda name: self.stats.stat(name) or _INVALID,
        }
        for name, eighths in TURNS.items():
            handlers[name] = self._turn_command(eighths)
        for name, side in WALL_QUERIES.items():
            handlers[name] = self._wall_command(side)
        return handlers

    def _turn_command(self, eighths: int) -> Callable[[], str]:
        return lambda: self._turn(eighths)

    def _wall_command(self, side8: int) -> Callable[..., str]:
        return lambda n="0": _bool(self._wall_query(side8, _int(n, 0)))

    # -- moves -----------------------------------------------------------------------

    def _forward(self, half_steps: int) -> str:
        driver = self.driver
        reach = self._true_reach() if self.walls_from == "truth" else None
        before = driver.position
        if half_steps >= 1:
            if before == self.start_position:
                self.stats.start_run()
            self.stats.add_distance(half_steps / 2)
        driver.forward(half_steps, reach)
        result = self._run_order()
        self._count_cells(before, driver.position)
        return result

    def _turn(self, eighths: int) -> str:
        self.stats.add_turn()
        self.driver.turn(eighths)
        return self._run_order()

    def _ack_reset(self) -> str:
        """Back to the start by hand: the sim and the driver start afresh."""
        self.stats.penalty = RESET_PENALTY
        self.stats.end_unfinished_run()
        self.sim.reset()
        self.driver.reset_to(self.start_position, 2 * self.driver.config.geometry.start_heading)
        self._stand(SETTLE_S)
        return ACK

    def _run_order(self) -> str:
        """Step the mouse until the order is done; crash on a touch during it."""
        touches, started = self.sim.touches, self.sim.time_s
        while self.driver.busy:
            self._step()
            if self.sim.time_s - started > STALL_S:
                self.driver.motion.clear()
                self.driver.result = CRASH
        result = self.driver.result
        if self.sim.touches > touches:
            result = CRASH
        self._stand(SETTLE_S)
        waited = 0.0
        while not self.driver.sure() and waited < RANGE_AGAIN_S:
            self._stand(RANGING_S)
            waited += RANGING_S
        self.driver.log_walls()
        if result == CRASH:
            self.crashes += 1
        return result

    def _stand(self, seconds: float) -> None:
        """Stand (motors off) for ``seconds``, so that the readings are fresh."""
        end = self.sim.time_s + seconds
        while self.sim.time_s < end - 1e-9:
            self._step()

    def _step(self) -> None:
        command = self.driver.loop(self.readings)
        try:
            self.readings = self.sim.step(command)
        except PhysicsWarning as error:
            self.failure = f"physics: {error}"
            raise StopSession(self.failure) from None
        if not self.reached_goal and self.sim.cell_at(*self.sim.position()) in self.maze.goals:
            self.reached_goal = True
        self.max_speed = max(self.max_speed, abs(self.sim.truth().speed))
        if self.observer:
            self.observer.step(self.sim, self.driver.telemetry(), self.readings, command)
        if self.sim.time_s >= self.config.run.time_limit_s - 1e-9:
            limit = self.config.run.time_limit_s
            raise StopSession(f"time limit of {limit:g} s reached")

    def _count_cells(self, before: tuple[int, int], after: tuple[int, int]) -> None:
        """mms's run bookkeeping over the cell centres a move passed: a run ends in a
        goal cell (finished) or back at the start (unfinished)."""
        dx = (after[0] > before[0]) - (after[0] < before[0])
        dy = (after[1] > before[1]) - (after[1] < before[1])
        x, y = before
        while (x, y) != after:
            x, y = x + dx, y + dy
            if x % 2 and y % 2:
                cell = ((x - 1) // 2, (y - 1) // 2)
                if cell in self.maze.goals:
                    self.stats.finish_run()
                elif (x, y) == self.start_position:
                    self.stats.end_unfinished_run()

    # -- walls -------------------------------------------------------------------------

    def _wall_query(self, side8: int, half_steps: int) -> bool:
        if half_steps < 0:
            raise ValueError("half-steps ahead must be 0 or more")
        if self.walls_from == "sensed":
            return self.driver.sensed_wall(side8, half_steps)
        return self._true_wall(side8, half_steps)

    def _true_wall(self, side8: int, half_steps: int) -> bool:
        """What the maze file says, for a query where the mouse believes it stands."""
        driver = self.driver
        if driver.heading8 % 2:
            return side8 == 0
        heading = driver.heading8 // 2
        dx, dy = ((0, 1), (1, 0), (0, -1), (-1, 0))[heading]
        x, y = driver.position[0] + dx * half_steps, driver.position[1] + dy * half_steps
        if x % 2 == 0 or y % 2 == 0:  # on a boundary: the walls of the cell it enters
            if side8 == 4:
                return False
            x, y = x + dx, y + dy
        cell = ((x - 1) // 2, (y - 1) // 2)
        if not self.maze.contains(cell):
            return True
        return self.maze.has_wall(cell, (heading + side8 // 2) % 4)

    def _true_reach(self) -> int:
        """Half-cells the maze file lets the mouse drive on from where it believes it is:
        up to the first wall line with a wall on it."""
        driver = self.driver
        if driver.heading8 % 2:
            return 0
        heading = driver.heading8 // 2
        dx, dy = ((0, 1), (1, 0), (0, -1), (-1, 0))[heading]
        (x, y), halves = driver.position, 0
        longest = 2 * max(self.maze.width, self.maze.height)
        while halves < longest:
            if x % 2 and y % 2:  # at a centre: the next half-step crosses a wall line
                cell = ((x - 1) // 2, (y - 1) // 2)
                if not self.maze.contains(cell) or self.maze.has_wall(cell, heading):
                    break
            x, y, halves = x + dx, y + dy, halves + 1
        return halves

    # -- the program's drawing -------------------------------------------------------

    def _draw(self, change: Callable[..., bool]) -> Callable[..., None]:
        """A drawing command: the observer sees the drawing again when it changed."""
        def command(*args: str) -> None:
            if change(*args) and self.observer is not None and hasattr(
                    self.observer, "program_map"):
                self.observer.program_map(self.drawing)
        return command

    def _set_text(self, line: str):
        """``setText X Y TEXT``: the text may hold spaces, so it is split here."""
        parts = line.split(" ", 3)
        if parts[0] != "setText" or len(parts) < 3:
            return _INVALID
        try:
            self._draw(self.drawing.set_text)(parts[1], parts[2],
                                              parts[3] if len(parts) > 3 else "")
        except ValueError:
            return _INVALID
        return None

    # -- the end -------------------------------------------------------------------------

    def report(self, *, ended: str, program: Sequence[str] = (),
               exit_code: int | None = None) -> dict:
        t = self.sim.time_s
        wall = time.perf_counter() - self._wall_start
        telemetry: Telemetry = self.driver.telemetry()
        return {
            "maze": self.maze.name,
            "size": [self.maze.width, self.maze.height],
            "seed": self.seed,
            "walls": self.walls_from,
            "program": list(program),
            "success": self.reached_goal and self.failure is None,
            "reached_goal": self.reached_goal,
            "failure": self.failure if self.failure else (
                None if self.reached_goal else f"the mouse did not reach the goal ({ended})"),
            "ended": ended,
            "exit_code": exit_code,
            "touches": self.sim.touches,
            "crashes": self.crashes,
            "commands": self.commands,
            "invalid_commands": self.invalid,
            "stats": self.stats.as_dict(),
            "sensed_wall_errors": wall_map_errors(telemetry.walls, self.maze, telemetry.visited),
            "distance_m": round(self.sim.distance_m, 4),
            "max_speed_mps": round(self.max_speed, 4),
            "sim_time_s": round(t, 4),
            "wall_time_s": round(wall, 3),
            "real_time_factor": round(t / wall, 3) if wall > 0 else None,
        }

    def finish(self, report: dict) -> None:
        self._forward_log()
        self.driver.finish()
        if self.observer:
            self.observer.finish(report)


_INVALID = object()
"""What an invalid command gets: no response, counted in the report."""


def _int(text: str, minimum: int | None = None) -> int:
    value = int(text)
    if minimum is not None and value < minimum:
        raise ValueError(f"{value} is below {minimum}")
    return value


def _bool(value: bool) -> str:
    return "true" if value else "false"
