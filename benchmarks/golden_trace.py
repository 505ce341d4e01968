"""A golden trace of the firmware's behaviour, to show that a refactoring changed nothing.

Two parts, both deterministic:

- the kinematic mouse (``tests/kinematic.py``, no physics) flown through whole
  missions on generated mazes with every strategy, with smooth and in-place
  turns: a SHA-256 of every control period's Command (PWM, OLED) and of the
  firmware's state, sub-state, phase, cell and heading;
- MuJoCo missions on contest mazes: the run report with its timing fields
  removed, and a SHA-256 of every control period's Command.

``--write FILE`` records the trace; ``--check FILE`` recomputes it and lists
every entry that differs (exit 1 if any does).

    python benchmarks/golden_trace.py --write benchmarks/golden_trace.json
    python benchmarks/golden_trace.py --check benchmarks/golden_trace.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from mousesim import maze as mazes  # noqa: E402
from mousesim import mazegen  # noqa: E402
from mousesim.batch import TIMING_FIELDS  # noqa: E402

MAZES = ROOT.parent / "shared" / "mazes"
KINEMATIC_MAZES = ((7, 6, 6), (3, 5, 5), (11, 8, 8), (5, 7, 4))
"""(seed, width, height) of the generated mazes the kinematic mouse explores."""
KINEMATIC_CONFIGS = {"smooth": {}, "in place": {"search_turn_radius_cells": 0.0}}
STRATEGIES = ("proven", "revised", "as-raced")
CONTEST_MAZES = ("classic/AAMC15Maze.txt", "classic/alljapan-009-1988-fin.txt",
                 "classic/13ye.txt", "classic/zigzag.txt", "classic/001.txt",
                 "classic/Portugal-2025-Final.txt", "classic/86.txt",
                 "training/practice-8x8-a.txt", "training/maze-train-10x5-a.txt",
                 "halfsize/japan2013hes.txt")
SECONDS = 400.0
"""Simulated time a kinematic mission may take."""


def kinematic_trace(job: tuple[int, int, int, str, str]) -> tuple[str, str]:
    from kinematic import KinematicMouse, firmware_config

    from controllers.firmware import MouseFirmware

    seed, width, height, strategy, turns = job
    maze = mazegen.generate(seed, width, height)
    firmware = MouseFirmware(firmware_config(maze, strategy=strategy,
                                             **KINEMATIC_CONFIGS[turns]))
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    digest = hashlib.sha256()
    waited = None
    for _ in range(round(SECONDS / mouse.dt)):
        command = firmware.loop(readings)
        t = firmware.telemetry()
        digest.update(repr((command.pwm_left, command.pwm_right, command.oled, t.state,
                            t.sub_state, t.phase, t.cell, t.heading)).encode())
        if t.phase == "wait":
            waited = waited if waited is not None else mouse.t
            if mouse.t - waited > 0.5:
                mouse.button_until = mouse.t + 0.05
        if t.phase in ("done", "failed"):
            break
        readings = mouse.step(command)
    key = f"kinematic {seed} {width}x{height} {strategy} {turns}"
    return key, f"{t.phase} {mouse.t:.3f} s {digest.hexdigest()}"


class _CommandHash:
    """An observer that hashes every Command of a mission."""

    def __init__(self):
        self.digest = hashlib.sha256()

    def start(self, sim, telemetry) -> None:
        pass

    def step(self, sim, telemetry, readings, command) -> None:
        self.digest.update(repr((command.pwm_left, command.pwm_right, command.oled)).encode())

    def finish(self, report) -> None:
        pass


def mission_trace(name: str) -> tuple[str, dict]:
    from mousesim.runner import Mission

    maze = mazes.load(MAZES / name)
    observer = _CommandHash()
    report = Mission(maze, seed=0, observer=observer).run()
    for field in TIMING_FIELDS:
        report.pop(field)
    report["commands_sha256"] = observer.digest.hexdigest()
    return f"mission {name}", report


def trace(jobs: int) -> dict:
    kinematic = [(seed, w, h, strategy, turns) for seed, w, h in KINEMATIC_MAZES
                 for strategy in STRATEGIES for turns in KINEMATIC_CONFIGS]
    missions = [name for name in CONTEST_MAZES if (MAZES / name).exists()]
    with ProcessPoolExecutor(jobs) as pool:
        results = list(pool.map(kinematic_trace, kinematic))
        results += list(pool.map(mission_trace, missions))
    return dict(results)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", type=Path, metavar="FILE")
    mode.add_argument("--check", type=Path, metavar="FILE")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    result = trace(args.jobs)
    if args.write:
        args.write.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
        print(f"{len(result)} entries written to {args.write}")
        return 0
    golden = json.loads(args.check.read_text())
    differ = sorted(k for k in golden.keys() | result.keys() if golden.get(k) != result.get(k))
    for key in differ:
        print(f"differs: {key}\n  golden: {golden.get(key)}\n  now:    {result.get(key)}")
    print(f"{len(result) - len(differ)} of {len(golden)} entries identical")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
