"""A whole mission: explore to the goal, celebrate, return, wait IDLE, SW41, speedrun.

The runner owns the simulated operator (who presses SW41 once the mouse waits
at the start), the time limit and the metrics of the run report. It reads the
firmware's phase from its telemetry and the mouse's position from the ground
truth; the firmware itself never sees the truth.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from controllers.config import (
    ROLLING_RADIUS_FACTOR,
    FirmwareConfig,
    Geometry,
    HalfSizeFirmware,
    check_ranges,
)
from controllers.firmware import MouseFirmware
from controllers.hal import DONE, EXPLORE, FAILED, RACE, SEARCH_PHASES, WAIT, Firmware, Telemetry

from . import bound, signals
from .maze import Maze
from .mouse import MouseDescription
from .sim import PhysicsWarning, SimConfig, Simulator
from .world import MazeScale, model_wheel_radius
from .worlds import DEFAULT_WORLD, world_tables

MAX_TIME_LIMIT_S = 86_400.0
"""A simulated day: far beyond any mission, and finite."""
MAX_BUTTON_DELAY_S = 60.0


@dataclass(frozen=True, kw_only=True)
class RunConfig:
    """The mission around the mouse."""

    time_limit_s: float = 600.0
    """Simulated time allowed: the contest's 10 minutes."""
    button_delay_s: float = 1.0
    """How long the operator waits, once the mouse is IDLE at the start, before pressing SW41."""
    speedrun_only: bool = False
    """Skip the search: the firmware starts with the maze's walls remembered, as from an
    earlier search kept in flash, and the operator presses SW41 for the speedrun (tuning
    the race without the minutes of the search before it)."""

    def __post_init__(self) -> None:
        if not self.time_limit_s > 0:
            raise ValueError(f"time_limit_s must be positive, not {self.time_limit_s}")
        check_ranges(self, {"time_limit_s": (0.0, MAX_TIME_LIMIT_S),
                            "button_delay_s": (0.0, MAX_BUTTON_DELAY_S)})


@dataclass(frozen=True, kw_only=True)
class MissionConfig:
    """Everything a ``--config`` TOML file can set: tables [run], [sim], [mouse],
    [firmware], [halfsize]."""

    run: RunConfig = field(default_factory=RunConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    mouse: MouseDescription = field(default_factory=MouseDescription)
    """The mouse as built (mousesim.mouse); the simulator gets it as ``sim.mouse``."""
    firmware: FirmwareConfig = field(default_factory=FirmwareConfig)
    halfsize: HalfSizeFirmware = field(default_factory=HalfSizeFirmware)

    def __post_init__(self) -> None:
        if self.sim.mouse != self.mouse:  # one description, wherever it is read
            object.__setattr__(self, "sim", dataclasses.replace(self.sim, mouse=self.mouse))

    def firmware_for(self, scale: str) -> FirmwareConfig:
        """The firmware parameters of the mouse for a maze of this scale."""
        if scale != "halfsize":
            return self.firmware
        return dataclasses.replace(self.firmware, **dataclasses.asdict(self.halfsize))

    def with_firmware(self, **params) -> MissionConfig:
        """These firmware parameters for both mice (tuning, a strategy chosen by name)."""
        half = {k: v for k, v in params.items() if k in HALF_SIZE_FIELDS}
        return dataclasses.replace(
            self, firmware=dataclasses.replace(self.firmware, **params),
            halfsize=dataclasses.replace(self.halfsize, **half))


HALF_SIZE_FIELDS = frozenset(f.name for f in dataclasses.fields(HalfSizeFirmware))
TABLES = {"run": RunConfig, "sim": SimConfig, "mouse": MouseDescription,
          "firmware": FirmwareConfig, "halfsize": HalfSizeFirmware}


def load_config(path: str | Path | None, world: str = DEFAULT_WORLD) -> MissionConfig:
    """The mission config of the TOML file ``path`` (None: the defaults) on top of the
    named world's imperfections (:mod:`mousesim.worlds`)."""
    from .config import ConfigError, from_tables, line_of, load_tables, read_toml

    base = world_tables(world)
    if path is None:
        return MissionConfig(**from_tables(base, TABLES))
    config = MissionConfig(**load_tables(path, TABLES, base=base))
    check_mouse_config(path, config.sim)
    try:
        config.firmware_for("halfsize")  # [halfsize] must fit with [firmware]
    except ValueError as error:
        raise ConfigError(path, line_of(read_toml(path)[1], "halfsize", ""),
                          f"[halfsize] with [firmware]: {error}") from None
    return config


def check_mouse_config(path: str | Path, sim: SimConfig) -> None:
    """The config file's [mouse] can be built on the mouse of its [sim] scale: else an
    error naming the file and the line."""
    from .config import ConfigError, line_of, read_toml
    from .world import check_mouse

    try:
        check_mouse(sim.mouse, sim.scale)
    except ValueError as error:
        key = str(error).split(":", 1)[0]
        raise ConfigError(path, line_of(read_toml(path)[1], "mouse", key),
                          f"[mouse] {error}") from None


class Observer(Protocol):
    """Something that watches a run (the recorder): called after every control period
    with the firmware's telemetry of that period."""

    def start(self, sim: Simulator, telemetry: Telemetry) -> None: ...

    def step(self, sim: Simulator, telemetry: Telemetry, readings, command) -> None: ...

    def finish(self, report: dict) -> None: ...


def geometry_for(sim: Simulator, maze: Maze, contest_time_s: float = 600.0) -> Geometry:
    """What the builder would hard-code in the firmware: the contest's maze and the mouse.

    Read off the model (the mouse's dimensions, the wheels as calibrated, its top speed
    and grip as measured on a test floor) and the maze's rules (size, start, goal),
    never off the simulation state."""
    m = sim.model
    front = m.site("tof_front").pos  # in the mouse body's frame
    side = m.site("tof_left").pos
    heading = {math.pi / 2: 0, 0.0: 1, -math.pi / 2: 2, math.pi: 3}[sim.world.start_pose[2]]
    wheel_radius = rolling_radius(sim)
    top_wheel_rad_s, traction = sim.rated_limits()
    return Geometry(
        maze_width=maze.width, maze_height=maze.height, start=maze.start,
        start_heading=heading, goals=maze.goals, contest_time_s=contest_time_s,
        cell_m=sim.scale.cell,
        wall_thickness_m=sim.scale.wall_thickness,
        wheel_radius_m=wheel_radius,
        wheel_radius_ratio=sim.calibrated_wheel_ratio,
        track_m=sim.track, counts_per_wheel_rev=sim.counts_per_wheel_rev,
        front_sensor_x_m=float(front[0]), side_sensor_x_m=float(side[0]),
        side_sensor_y_m=float(side[1]), side_sensor_angle_rad=sim.side_beam_angle(),
        front_ranging_s=sim.config.tof.part("front").update_period_s,
        side_ranging_s=sim.config.tof.part("left").update_period_s,
        has_gyro=sim.gyro is not None,
        top_speed_mps=top_wheel_rad_s * wheel_radius, traction_mps2=traction,
        motor_lag_s=sim.motor_lag_s(),
        turn_lag_s=sim.turn_lag_s(),
    )


def rolling_radius(sim: Simulator) -> float:
    """The wheels' rolling radius as a builder calibrates it (ROLLING_RADIUS_FACTOR): the
    loaded tyre creeps by a fixed fraction of a millimetre of radius, measured on the
    model's wheels; a described wheel of another size loses the same."""
    factor = ROLLING_RADIUS_FACTOR.get(sim.scale.name, 1.0)
    if sim.config.mouse.wheel_diameter_m is None:
        return sim.wheel_radius * factor
    return sim.wheel_radius - _tyre_creep_m(sim.scale)


def wheel_radius_rolling(rolling_radius_m: float, scale: MazeScale) -> float:
    """The tyre radius of a described wheel that rolls at ``rolling_radius_m`` (the
    inverse of :func:`rolling_radius`)."""
    return rolling_radius_m + _tyre_creep_m(scale)


def _tyre_creep_m(scale: MazeScale) -> float:
    return model_wheel_radius(scale) * (1 - ROLLING_RADIUS_FACTOR.get(scale.name, 1.0))


def wall_map_errors(belief, maze: Maze, visited) -> int:
    """Believed walls of visited cells that differ from the truth (each wall once)."""
    horizontal, vertical = belief
    wrong = set()
    for x, y in visited:
        checks = (("h", y + 1, x), ("h", y, x), ("v", x + 1, y), ("v", x, y))
        for axis, line, i in checks:
            believed = (horizontal[line][i] if axis == "h" else vertical[line][i])
            true = maze.horizontal[line][i] if axis == "h" else maze.vertical[line][i]
            if believed is not None and believed != true:
                wrong.add((axis, line, i))
    return len(wrong)


class Mission:
    """One run of the mission, stepped to the end by :meth:`run`."""

    def __init__(self, maze: Maze, config: MissionConfig | None = None, *, seed: int = 0,
                 strategy: str | None = None, observer: Observer | None = None):
        config = config or MissionConfig()
        if strategy is not None:
            config = config.with_firmware(strategy=strategy)
        self.config = config
        self.maze = maze
        self.seed = seed
        self.observer = observer
        self.sim = Simulator(maze, config.sim, seed=seed)
        geometry = geometry_for(self.sim, maze, config.run.time_limit_s)
        self.firmware: Firmware = MouseFirmware(dataclasses.replace(
            config.firmware_for(self.sim.scale.name), geometry=geometry))
        self.phase = EXPLORE
        """The mission's phase as the runner sees it (the firmware's PHASES)."""
        self.telemetry = self.firmware.telemetry()
        self.failure: str | None = None
        self.interrupted: KeyboardInterrupt | None = None
        self._explore_end_s: float | None = None
        self._speedrun_start_s: float | None = None
        self._speedrun_end_s: float | None = None
        self._wait_since: float | None = None
        self._steps = 0
        self._explore_distance = 0.0
        self._speedrun_start_m = 0.0
        self._speedrun_distance: float | None = None
        self._visited: set = set()
        self._speedrun_path: list = []
        self._max_speed = 0.0
        self._reached_goal = False
        self.wall_time_s = 0.0
        if config.run.speedrun_only:
            self._remember_map()

    def _remember_map(self) -> None:
        """The maze's walls into the firmware's memory, the mission waiting at the start
        for SW41 (``[run] speedrun_only``)."""
        remember = getattr(self.firmware, "remember_map", None)
        if remember is None:
            raise ValueError("[run] speedrun_only needs a firmware that remembers a map")
        remember(self.maze.horizontal, self.maze.vertical)
        self.telemetry = self.firmware.telemetry()
        self.phase = WAIT
        self._explore_end_s = self._wait_since = 0.0

    def run(self, progress=None) -> dict:
        """Run to the end (success, failure, time limit or Ctrl-C); return the report.

        ``progress(phase, sim_time_s)`` is called about every simulated second.
        """
        sim, firmware = self.sim, self.firmware
        limit = self.config.run.time_limit_s
        wall_start = time.perf_counter()
        truth = sim.truth()
        cell = truth.cell
        self._visited.add(cell)
        readings = sim.readings()
        if self.observer:
            self.observer.start(sim, self.telemetry)
        next_progress = 0.0
        try:
            signals.go_live()  # a stop signal held during the setup ends the run here
            while True:
                try:
                    command = firmware.loop(readings)
                except Exception as error:  # a firmware bug: a failed run, not a traceback
                    self.failure = f"firmware error: {type(error).__name__}: {error}"
                    self.phase = FAILED
                    break
                readings = sim.step(command)
                here = sim.cell_at(*sim.position())
                if here != cell:
                    cell = here
                    self._on_cell(cell)
                now = sim.time_s
                telemetry = self.telemetry = firmware.telemetry()
                self._on_phase(telemetry, now)
                if self.observer:
                    self.observer.step(sim, telemetry, readings, command)
                if progress is not None and now >= next_progress:
                    progress(self.phase, now)
                    next_progress = now + 1.0
                if self.phase in (DONE, FAILED):
                    break
                if now >= limit - 1e-9:
                    self.failure = f"time limit of {limit:g} s reached during the {self.phase}"
                    break
        except PhysicsWarning as error:
            self.failure = f"physics: {error}"
        except KeyboardInterrupt as stop:
            self.interrupted = stop
            self.failure = f"interrupted during the {self.phase}"
        self.wall_time_s = time.perf_counter() - wall_start
        with signals.held():  # the recording is finished whole
            report = self.report()
            if self.observer:
                self.observer.finish(report)
        if self.interrupted is not None:
            self.interrupted.args = (report,)  # the same stop, so its signal is kept
            raise self.interrupted
        return report

    def _on_cell(self, cell) -> None:
        if self.phase in SEARCH_PHASES:
            self._steps += 1
            self._visited.add(cell)
        elif self.phase == RACE:
            self._speedrun_path.append(cell)
            if cell in self.maze.goals and not self._reached_goal:
                self._reached_goal = True
                self._speedrun_end_s = self.sim.time_s
                self._speedrun_distance = self.sim.distance_m - self._speedrun_start_m

    def _on_phase(self, telemetry: Telemetry, now: float) -> None:
        sim = self.sim
        phase = telemetry.phase
        if phase == FAILED:
            message = telemetry.message or "failed"
            self.failure = f"firmware: {message} (during the {self.phase})"
            self.phase = FAILED
            return
        if self.phase in SEARCH_PHASES:
            if phase == WAIT:
                self.phase = WAIT
                self._explore_end_s = now
                self._explore_distance = sim.distance_m
                self._wait_since = now
            else:
                self.phase = phase
        elif self.phase == WAIT:
            if now - self._wait_since >= self.config.run.button_delay_s:
                self.sim.press_button()
            if phase == RACE:
                self.phase = RACE
                self._speedrun_start_s = now
                self._speedrun_start_m = sim.distance_m
                self._speedrun_path = [sim.truth().cell]
        elif self.phase == RACE:
            self._max_speed = max(self._max_speed, sim.truth().speed)
            if phase == DONE:
                self.phase = DONE
                if not self._reached_goal:
                    self.failure = "the speedrun ended outside the goal"

    def _against_the_bound(self) -> dict:
        """The speedrun's path to the goal as moves, and the least time a point mass with
        the mouse's physics needs over it (mousesim.bound), once the goal is reached."""
        if not self._reached_goal:
            return {"moves": None, "lower_bound_s": None}
        path = self._speedrun_path
        to_goal = path[:next(i for i, c in enumerate(path) if c in self.maze.goals) + 1]
        least = bound.lower_bound_s(to_goal, self.sim.scale.cell, self.sim.point_mass())
        return {"moves": bound.path_moves(to_goal),
                "lower_bound_s": None if least is None else round(least, 4)}

    def report(self) -> dict:
        sim, telemetry = self.sim, self.telemetry
        t = sim.time_s
        explore_end = self._explore_end_s if self._explore_end_s is not None else t
        success = (self.failure is None and self.phase == DONE and telemetry.goal_found
                   and self._reached_goal)
        speedrun_time = None
        if self._speedrun_start_s is not None and self._speedrun_end_s is not None:
            speedrun_time = round(self._speedrun_end_s - self._speedrun_start_s, 4)
        wall_time = self.wall_time_s
        return {
            "maze": self.maze.name,
            "size": [self.maze.width, self.maze.height],
            "strategy": telemetry.strategy,
            "seed": self.seed,
            "success": success,
            "failure": None if success else (self.failure or f"stopped during the {self.phase}"),
            "phase": self.phase,
            "speedrun_only": self.config.run.speedrun_only,
            "touches": sim.touches,
            "explore": {
                "sim_time_s": round(explore_end, 4),
                "steps": self._steps,
                "cells_visited": len(self._visited),
                "distance_m": round(self._explore_distance if self._explore_end_s is not None
                                    else sim.distance_m, 4),
            },
            "speedrun": {
                "sim_time_s": speedrun_time,
                "path": [list(c) for c in self._speedrun_path],
                "reached_goal": self._reached_goal,
                "distance_m": (None if self._speedrun_distance is None
                               else round(self._speedrun_distance, 4)),
                "max_speed_mps": round(self._max_speed, 4),
                **self._against_the_bound(),
            },
            # proven: the contest's time ran short and the mouse went home unproven
            "proof_given_up": telemetry.proof_given_up,
            "wall_map_errors": wall_map_errors(telemetry.walls, self.maze, telemetry.visited),
            "motors": {
                # the simulated pair's drive factors, and what the firmware made of them:
                # each motor's speed per PWM above the dead band against the pair's mean
                "drive_factors": [round(f, 4) for f in sim.motor_factors],
                "measured_gains": [round(g, 4) for g in telemetry.motor_gains],
            },
            "sim_time_s": round(t, 4),
            "wall_time_s": round(wall_time, 3),
            "real_time_factor": round(t / wall_time, 3) if wall_time > 0 else None,
            "physics_steps": sim.physics_steps,
        }

