"""The speedrun alone, against the least time the mouse's physics allow on its path.

Run: python benchmarks/bench_speedrun.py [--sample quick|stated|full] [--seed N] [--jobs N]
[--config FILE.toml]
(writes the "speedrun" section of BENCHMARKS.md and out/speedrun-*.json; with
``--config``, a setting to try on top of the contest world, it prints the table and
writes out/speedrun-*-CONFIG.json only)

Every mission is ``[run] speedrun_only`` in the ``contest`` world: the firmware starts
with the maze's walls remembered, as from an earlier search kept in flash, and races
at once, so the speedrun is measured without the minutes of the search before it
(and on the whole map, not only the cells a search saw). Each speedrun's simulated
time is set beside ``mousesim.bound``'s least time for a point mass with the mouse's
top speed, motors and grip on the same path. The samples are bench_robustness.py's
(``full`` by default: every solvable shared maze and 50 generated). Missions are kept
as they finish (out/speedrun-*.runs.jsonl): a stopped run goes on where it stopped.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (  # noqa: E402
    OUT,
    SAMPLES,
    machine,
    maze_sample,
    run_kept,
    write_atomic,
    write_section,
)

from mousesim import batch  # noqa: E402
from mousesim.batch import pct  # noqa: E402
from mousesim.config import ConfigError  # noqa: E402
from mousesim.runner import load_config  # noqa: E402

WORLD = "contest"
SLOWEST_LISTED = 5
"""Mazes named under the table: those whose speedruns are furthest above their bound."""


def family(path: Path) -> str:
    """classic, half-size or generated 16x16, by the folder the maze file is in."""
    return {"classic": "classic", "halfsize": "half-size"}.get(path.parent.name,
                                                               "generated 16x16")


def over_bound(report: dict) -> float | None:
    speedrun = report["speedrun"]
    if not report["success"] or not speedrun.get("lower_bound_s"):
        return None
    return speedrun["sim_time_s"] / speedrun["lower_bound_s"]


def row(name: str, reports: list[dict], jobs: int) -> str:
    s = batch.summary(reports)
    ratios = [r for r in map(over_bound, reports) if r is not None]
    tops = [r["speedrun"]["max_speed_mps"] for r in reports if r["success"]]
    minutes = sum(r.get("wall_time_s") or 0 for r in reports) / jobs / 60
    return (f"| {name} | {s['runs']} | {pct(s['success_rate'])} | {pct(s['no_touch_rate'])} "
            f"| {pct(s['speedrun_shortest_rate'])} | {s['median_speedrun_time_s']} "
            f"| {_fmt(statistics.median(ratios) if ratios else None)} "
            f"| {_fmt(max(ratios) if ratios else None)} "
            f"| {_fmt(statistics.median(tops) if tops else None)} | {minutes:.1f} |")


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def notes(reports: list[dict]) -> list[str]:
    """The failures, and the speedruns furthest above their bound."""
    lines = []
    failed = [r for r in reports if not r["success"]]
    if failed:
        lines.append("Failures: " + "; ".join(f"{r['maze']}: {r['failure']}" for r in failed)
                     + ".")
    ranked = sorted((ratio, r["maze"], r["speedrun"]["sim_time_s"]) for r in reports
                    if (ratio := over_bound(r)) is not None)[-SLOWEST_LISTED:]
    if ranked:
        lines.append("Furthest above the bound: " + ", ".join(
            f"{maze} {took:.2f} s ({ratio:.2f}x)" for ratio, maze, took in reversed(ranked))
            + ".")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sample", choices=SAMPLES, default="full")
    parser.add_argument("--seed", type=int, default=0, help="the imperfections' seed")
    parser.add_argument("--jobs", type=int, help="worker processes (default: all cores)")
    parser.add_argument("--config", help="a TOML file on top of the contest world: the "
                        "table is printed, BENCHMARKS.md left as it is")
    args = parser.parse_args()
    OUT.mkdir(exist_ok=True)
    files = maze_sample(args.sample)
    try:
        base = load_config(args.config, WORLD)
    except ConfigError as error:
        sys.exit(f"bench_speedrun: {error}")
    config = dataclasses.replace(base, run=dataclasses.replace(base.run, speedrun_only=True))
    name = args.sample + (f"-{Path(args.config).stem}" if args.config else "")
    jobs = max(1, args.jobs or os.cpu_count() or 1)
    try:
        reports = run_kept(files, config, args.seed, jobs, f"speedrun-{name}",
                           f"speedrun alone, {name}")
    except KeyboardInterrupt:
        sys.exit(f"\ninterrupted: the missions that finished are kept in {OUT}/*.runs.jsonl;"
                 " run the same command again to go on")
    write_atomic(OUT / f"speedrun-{name}.json", json.dumps(reports, indent=1))
    by_family: dict[str, list[dict]] = {}
    for path, report in zip(files, reports):
        by_family.setdefault(family(path), []).append(report)
    command = f"python benchmarks/bench_speedrun.py --sample {args.sample}" + (
        f" --config {args.config}" if args.config else "")
    lines = [f"## Speedrun alone (`{command}`)",
             "", f"Machine: {machine()}. The {WORLD} world, seed {args.seed}, `[run] "
             "speedrun_only` (the walls remembered, no search); times are simulated "
             "seconds, the bound is mousesim.bound's point mass on the same path.", "",
             "| mazes | runs | success | no touch | shortest | median speedrun (s) "
             "| median / bound | worst / bound | median top speed (m/s) | wall time (min) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    lines += [row(name, group, jobs) for name, group in by_family.items()]
    lines += ["", *notes(reports)]
    if not args.config:
        write_section("speedrun", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
