"""Small mazes and drivers shared by the physics tests."""

import math

from controllers.hal import Command
from mousesim.maze import EAST, NORTH, SOUTH, WEST, Maze


def open_maze(width: int = 8, height: int = 8) -> Maze:
    """Boundary walls only: room to drive."""
    return Maze.from_cell_walls(
        width, height,
        lambda c, d: (d == WEST and c[0] == 0) or (d == EAST and c[0] == width - 1)
        or (d == SOUTH and c[1] == 0) or (d == NORTH and c[1] == height - 1),
        name="open",
    )


def run_pwm(sim, left: int, right: int, seconds: float):
    readings = None
    for _ in range(round(seconds / sim.config.control_period_s)):
        readings = sim.step(Command(pwm_left=left, pwm_right=right))
    return readings


def encoder_distance(sim, readings) -> float:
    """Distance (m) the encoders say the axle midpoint moved, straight-line driving."""
    counts = (readings.encoders[0] + readings.encoders[1]) / 2
    return counts / sim.counts_per_wheel_rev * 2 * math.pi * sim.wheel_radius


def worker_processes(pid: int) -> list[int]:
    """The process ids of ``pid``'s children but multiprocessing's resource tracker
    (which runs no missions), from Linux's /proc; skips the test without it."""
    import pytest

    path = f"/proc/{pid}/task/{pid}/children"
    try:
        with open(path) as f:
            children = [int(c) for c in f.read().split()]
    except OSError:
        pytest.skip(f"no {path} on this system: the workers cannot be found")
    found = []
    for child in children:
        try:
            with open(f"/proc/{child}/cmdline", "rb") as f:
                if b"resource_tracker" not in f.read():
                    found.append(child)
        except OSError:
            pass  # ended meanwhile
    return found


def default_signals() -> None:
    """For ``subprocess.Popen(preexec_fn=...)``: the child starts with Ctrl-C and a
    closed terminal acting as they do in a terminal, whatever this process inherited
    (a test run in the background or under nohup starts with them ignored, and a
    program rightly keeps an ignored signal ignored)."""
    import signal

    for signum in (signal.SIGINT, signal.SIGHUP):
        signal.signal(signum, signal.SIG_DFL)
