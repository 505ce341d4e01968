"""The search's cell moves at the cell level: each strategy's planner on every maze.

Run: python benchmarks/bench_search.py   (writes the "search" section of BENCHMARKS.md)

Every solvable shared classic and half-size maze and 50 generated 16x16 mazes,
walked by the firmware's planner with each cell's walls seen exactly on entry
(mousesim/cellsearch.py): no physics, no sensor faults, a few minutes for all of
them. Whole missions (bench_strategies.py) take the same decisions where their
sensing is right, so their explore steps come out alike; a planner rule is tried
here first.
"""

from __future__ import annotations

import multiprocessing
import os
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import SHARED, generated, machine, no_options, solvable, write_section  # noqa: E402

from controllers.strategies import STRATEGIES  # noqa: E402
from mousesim import maze as mazes  # noqa: E402
from mousesim.cellsearch import search  # noqa: E402


def walk(job: tuple[Path, str]) -> tuple[int, dict[str, int], bool] | None:
    """One maze's search: its cell moves, each leg kind's moves, a shortest speedrun;
    None when it found no way."""
    path, strategy = job
    maze = mazes.load(path)
    result = search(maze, strategy)
    if result.speedrun_cells is None:
        return None
    legs: dict[str, int] = {}
    for target, moves in result.leg_moves:
        legs[target] = legs.get(target, 0) + moves
    return result.moves, legs, result.speedrun_cells == maze.shortest_path_length()


def row(label: str, strategy: str, results: list) -> str:
    found = [r for r in results if r is not None]
    moves = [r[0] for r in found]

    def leg(target: str) -> str:
        values = [r[1].get(target, 0) for r in found]
        return f"{statistics.median(values):g}" if values else "-"

    return (f"| {label} | {strategy} | {len(results)} | {statistics.median(moves):g} "
            f"| {statistics.mean(moves):.1f} | {leg('goal')} | {leg('proof')} | {leg('start')} "
            f"| {100 * sum(r[2] for r in found) / len(results):.1f}% "
            f"| {len(results) - len(found)} |")


def main() -> None:
    no_options(__doc__)
    kinds = {"classic (solvable)": solvable(sorted((SHARED / "classic").glob("*.txt"))),
             "half-size (solvable)": solvable(sorted((SHARED / "halfsize").glob("*.txt"))),
             "generated 16x16": generated(50)}
    lines = ["## Search at the cell level (`python benchmarks/bench_search.py`)", "",
             f"Machine: {machine()}. Cell moves of the search, the return included; each "
             "leg kind's median (to the goal, the proof, home: as-raced goes to the goal "
             "and home twice, summed).", "",
             "| mazes | strategy | runs | median moves | mean moves | median to the goal "
             "| median proof | median home | shortest speedrun | no way found |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    with multiprocessing.Pool(os.cpu_count() or 1) as pool:
        for strategy in STRATEGIES:
            for label, files in kinds.items():
                results = pool.map(walk, [(f, strategy) for f in files])
                lines.append(row(label, strategy, results))
                print(lines[-1], file=sys.stderr)
    write_section("search", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
