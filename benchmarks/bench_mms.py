"""mms programs on the physical mouse: the floodfill of examples/ on every contest maze.

Run: python benchmarks/bench_mms.py [--every N] [--jobs J]   (writes the "mms" section of
BENCHMARKS.md)

``examples/mms_floodfill.py`` (an mms-style floodfill, one cell per ``moveForward``)
runs through ``python -m mousesim mms`` machinery with sensed walls on every solvable
classic maze of ../shared/mazes; success is reaching the centre. The protocol's
cost: the wall time per simulated second of an mms run against the built-in
firmware's mission on the same maze, and per cell moved.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, write_section  # noqa: E402

from mousesim import maze as mazes  # noqa: E402
from mousesim.batch import pct  # noqa: E402
from mousesim.mms import MmsSession, run_program  # noqa: E402
from mousesim.runner import Mission  # noqa: E402

SHARED = ROOT.parent / "shared" / "mazes"
FLOODFILL = [sys.executable, str(ROOT / "examples" / "mms_floodfill.py")]


def run_one(path: str) -> dict:
    maze = mazes.load(path)
    report = run_program(MmsSession(maze, seed=0), FLOODFILL, echo_stderr=False)
    report["file"] = path
    return report


def protocol_cost(maze_path: Path) -> dict:
    """Wall time per simulated second and per cell moved: mms floodfill against the
    built-in mission on the same maze (median of three each)."""
    maze = mazes.load(maze_path)
    mms_runs, builtin_runs = [], []
    for _ in range(3):
        mms_runs.append(run_program(MmsSession(maze, seed=0), FLOODFILL, echo_stderr=False))
        builtin_runs.append(Mission(maze, seed=0).run())
    mms_per_s = statistics.median(r["wall_time_s"] / r["sim_time_s"] for r in mms_runs)
    builtin_per_s = statistics.median(r["wall_time_s"] / r["sim_time_s"] for r in builtin_runs)
    mms_per_cell = statistics.median(r["wall_time_s"] / r["stats"]["total-distance"]
                                     for r in mms_runs)
    builtin_cells = [r["explore"]["steps"] + len(r["speedrun"]["path"]) - 1
                     for r in builtin_runs]
    builtin_per_cell = statistics.median(r["wall_time_s"] / n
                                         for r, n in zip(builtin_runs, builtin_cells))
    return {"mms_per_s": mms_per_s, "builtin_per_s": builtin_per_s,
            "mms_per_cell": mms_per_cell, "builtin_per_cell": builtin_per_cell}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=int, default=1, help="every Nth maze (default all)")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    files = []
    for path in sorted((SHARED / "classic").glob("*.txt"))[::args.every]:
        if mazes.load(path).shortest_path_length() is not None:
            files.append(str(path))
    start = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as pool, \
            tqdm(total=len(files), unit="maze", disable=None) as bar:
        reports = []
        for report in pool.map(run_one, files):
            reports.append(report)
            if not report["success"] or report["touches"]:
                tqdm.write(f"{Path(report['file']).name}: {report['failure'] or ''} "
                           f"touches {report['touches']}", file=sys.stderr)
            bar.update()
    took = time.perf_counter() - start
    n = len(reports)
    success = sum(r["success"] for r in reports) / n
    no_touch = sum(r["touches"] == 0 for r in reports) / n
    no_crash = sum(r["crashes"] == 0 for r in reports) / n
    exact = sum(r["sensed_wall_errors"] == 0 for r in reports) / n
    med = statistics.median
    failures = [f"{Path(r['file']).name}: {r['failure']}, {r['touches']} touches"
                for r in reports if not r["success"]]
    touched = [f"{Path(r['file']).name} ({r['touches']})" for r in reports
               if r["success"] and r["touches"]]
    cost = protocol_cost(SHARED / "classic" / "AAMC15Maze.txt")
    sample = "" if args.every == 1 else f" (every {args.every}th)"
    ratio_s = cost["mms_per_s"] / cost["builtin_per_s"]
    ratio_cell = cost["mms_per_cell"] / cost["builtin_per_cell"]
    row = (f"| classic (solvable) | {n} | {pct(success)} | {pct(no_touch)} | {pct(no_crash)} "
           f"| {pct(exact)} | {med(r['stats']['total-distance'] for r in reports):g} "
           f"| {med(r['sim_time_s'] for r in reports):.1f} "
           f"| {med(r['wall_time_s'] for r in reports):.1f} |")
    body = "\n".join([
        "## mms programs on the physical mouse (`python benchmarks/bench_mms.py`)",
        "",
        f"Machine: {machine()}; seed 0; `examples/mms_floodfill.py` (one cell per "
        f"`moveForward`) with sensed walls on {n} solvable classic mazes{sample}, "
        f"{args.jobs} processes, {took / 60:.1f} min in all.",
        "",
        "| mazes | runs | reached the centre | no touch | no crash | sensed walls exact "
        "| median cells moved | median simulated time (s) | median wall time (s) |",
        "|---|---|---|---|---|---|---|---|---|",
        row,
        "",
        f"Failures: {'; '.join(failures) if failures else 'none'}. Touches in runs that "
        f"reached the centre: {', '.join(touched) if touched else 'none'}.",
        "",
        f"Protocol cost on AAMC15Maze (medians of three): {cost['mms_per_s'] * 1000:.1f} ms "
        f"of wall time per simulated second for the mms run against "
        f"{cost['builtin_per_s'] * 1000:.1f} ms for the built-in mission ({ratio_s:.2f}x, "
        f"aim 1.5x or less); per cell moved {cost['mms_per_cell'] * 1000:.0f} ms against "
        f"{cost['builtin_per_cell'] * 1000:.0f} ms ({ratio_cell:.2f}x: the mms floodfill "
        "stops in every cell, the built-in firmware drives through).",
    ])
    write_section("mms", body)
    print(body)


if __name__ == "__main__":
    main()
