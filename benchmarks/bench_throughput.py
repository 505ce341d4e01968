"""Throughput: closed loop against raw mj_step, floodfill, world build, batch on all cores.

Run: python benchmarks/bench_throughput.py   (writes the "throughput" section of BENCHMARKS.md)

Ratios are measured in one process on the same model, medians over repeats.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import mujoco

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, median_time, no_options, write_section  # noqa: E402

from controllers.wallmap import WallMap  # noqa: E402
from mousesim import batch, mazegen, world  # noqa: E402
from mousesim import maze as mazes  # noqa: E402
from mousesim.runner import Mission, MissionConfig, RunConfig, load_config  # noqa: E402

SHARED = Path(__file__).resolve().parent.parent.parent / "shared" / "mazes"


def closed_loop_ratio(maze) -> tuple[float, float, float]:
    """Closed-loop wall time per simulated second, raw mj_step's, and their ratio."""
    seconds = 20.0
    config = MissionConfig(run=RunConfig(time_limit_s=seconds))
    closed = median_time(lambda: Mission(maze, config, seed=1).run(), 5)
    mission = Mission(maze, config, seed=1)
    model, data = mission.sim.model, mission.sim.data
    data.ctrl[:] = 2.0  # volts: driving, as in the closed loop (a resting mouse is cheaper)
    steps = round(seconds / model.opt.timestep)
    raw = median_time(lambda: mujoco.mj_step(model, data, steps), 5)
    return closed / seconds, raw / seconds, raw / closed


RECORDING_REPEATS = 7


def recording_overhead(maze) -> dict[str, tuple[float, float]]:
    """Wall and CPU time (the recorder's own threads included) of the same run without
    and with the recorder (default rate), the two interleaved so that the machine's
    load drifts alike for both: medians by clock."""
    from viz.recorder import Recorder

    config = MissionConfig(run=RunConfig(time_limit_s=60.0))
    times = {"wall": ([], []), "cpu": ([], [])}
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "run.rrd"
        for _ in range(RECORDING_REPEATS):
            for recorded, observer in ((0, lambda: None), (1, lambda: Recorder(path))):
                wall, cpu = time.perf_counter(), time.process_time()
                Mission(maze, config, seed=1, observer=observer()).run()
                times["wall"][recorded].append(time.perf_counter() - wall)
                times["cpu"][recorded].append(time.process_time() - cpu)
    return {clock: (statistics.median(plain), statistics.median(with_rrd))
            for clock, (plain, with_rrd) in times.items()}


def world_cost(maze, repeats: int = 3) -> tuple[float, float]:
    """Wall time per simulated second of the mission in the ideal and the contest world,
    interleaved (the contest runs may end early: the figure is per simulated second)."""
    seconds = 30.0
    times = {"ideal": [], "contest": []}
    for _ in range(repeats):
        for name in times:
            config = dataclasses.replace(load_config(None, name),
                                         run=RunConfig(time_limit_s=seconds))
            mission = Mission(maze, config, seed=0)
            start = time.perf_counter()
            mission.run()
            times[name].append((time.perf_counter() - start) / mission.sim.time_s)
    return statistics.median(times["ideal"]), statistics.median(times["contest"])


def main() -> None:
    no_options(__doc__)
    maze16 = mazes.load(SHARED / "classic" / "AAMC15Maze.txt")
    maze32 = mazes.load(SHARED / "halfsize" / "japan2019hef.txt")
    cost = {16: world_cost(maze16), 32: world_cost(maze32)}
    closed_s, raw_s, ratio = closed_loop_ratio(maze16)
    mission = median_time(lambda: Mission(maze16, seed=0).run(), 3)
    recorded = recording_overhead(maze16)

    floods = {}
    for size in (16, 32):
        m = mazegen.generate(1, size)
        walls = WallMap(size, size)
        for cell in m.cells():
            for d in range(4):
                walls.set_wall(cell, d, m.has_wall(cell, d))
        floods[size] = median_time(lambda w=walls, g=m.goals: w.flood(g, optimistic=True), 51)
    build = {size: median_time(lambda s=size: world.build(mazegen.generate(1, s)), 21)
             for size in (16, 32)}

    with tempfile.TemporaryDirectory() as folder:
        files = []
        for seed in range(8):
            path = Path(folder) / f"m{seed}.txt"
            mazes.save(mazegen.generate(seed, 8, 8), path)
            files.append(path)
        throughput = {
            jobs: len(files) / median_time(lambda j=jobs: batch.run_batch(files, jobs=j), 1)
            for jobs in (1, os.cpu_count() or 1)}

    jobs_n = max(throughput)
    lines = [
        "## Throughput (`python benchmarks/bench_throughput.py`)", "",
        f"Machine: {machine()}. Medians in one process.", "",
        "| measure | value |", "|---|---|",
        f"| closed loop (firmware + sensors + physics) per simulated second | "
        f"{closed_s * 1e3:.0f} ms ({1 / closed_s:.1f}x real time) |",
        f"| raw `mj_step` on the same model per simulated second | {raw_s * 1e3:.0f} ms |",
        f"| closed loop / raw `mj_step` throughput | {ratio:.2f} (aim: 0.5 or more) |",
        f"| 16x16 mission (AAMC15Maze, proven), wall time on one core | {mission:.1f} s "
        "(aim: 15 s or less) |",
        *[f"| 60 s of the same mission without / with the Rerun recorder (50 Hz), "
          f"{clock} time, interleaved | {plain:.2f} s / {with_rrd:.2f} s: "
          f"{100 * (with_rrd / plain - 1):+.0f}% (aim: 25% or less) |"
          for clock, (plain, with_rrd) in recorded.items()],
        f"| optimistic floodfill, 16x16 / 32x32 | {floods[16] * 1e3:.2f} ms / "
        f"{floods[32] * 1e3:.2f} ms |",
        f"| world build, 16x16 / 32x32 | {build[16] * 1e3:.1f} ms / {build[32] * 1e3:.1f} ms |",
        f"| batch of 8 generated 8x8 missions, 1 process | {throughput[1] * 60:.1f} missions/min |",
        f"| the same, {jobs_n} processes | {throughput[jobs_n] * 60:.1f} missions/min "
        f"({throughput[jobs_n] / throughput[1]:.2f}x) |",
        *(f"| `--world contest` against `ideal` per simulated second, {name} | "
          f"{cost[size][1] * 1e3:.1f} ms / {cost[size][0] * 1e3:.1f} ms: "
          f"{cost[size][1] / cost[size][0]:.2f}x (aim: 1.3x or less) |"
          for size, name in ((16, "AAMC15Maze (16x16)"), (32, "japan2019hef (32x32)"))),
    ]
    write_section("throughput", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
