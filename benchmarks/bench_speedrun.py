"""The speedrun alone, against the least time the mouse's physics allow on its path.

Run: python benchmarks/bench_speedrun.py [--sample quick|stated|full] [--seed N] [--jobs N]
[--config FILE.toml ...]
(writes the "speedrun" section of BENCHMARKS.md and out/speedrun-*.json; with
``--config``, settings to try on top of the contest world, each its own run, it prints
a table of each against the world unset, maze by maze, and writes
out/speedrun-*-CONFIG.json only; benchmarks/settings/ holds the settings tried so far)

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
    failure_reasons,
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


def speedrun_config(path: str | None):
    """The contest world with the TOML file at ``path`` on top (None: unset), each
    mission a speedrun alone."""
    base = load_config(path, WORLD)
    return dataclasses.replace(base, run=dataclasses.replace(base.run, speedrun_only=True))


def against_unset(reports: list[dict], unset: list[dict]) -> str:
    """Each maze's speedrun time over its time unset, on the mazes both race: the median
    and the range, and on how many."""
    ratios = [r["speedrun"]["sim_time_s"] / u["speedrun"]["sim_time_s"]
              for r, u in zip(reports, unset) if r["success"] and u["success"]]
    if not ratios:
        return "-"
    return (f"{statistics.median(ratios):.3f} ({min(ratios):.3f}-{max(ratios):.3f}, "
            f"{len(ratios)})")


def settings_table(command: str, files: list[Path], runs: dict, seed: int) -> list[str]:
    """Each setting's speedruns by maze family, against the world unset maze by maze."""
    lines = [f"## Speedrun settings (`{command}`)", "",
             f"Machine: {machine()}. The {WORLD} world, seed {seed}, `[run] speedrun_only`; "
             "against unset: each maze's speedrun time over its own unset, on the mazes "
             "both race (median, range, how many).", "",
             "| setting | mazes | runs | success | no touch | median speedrun (s) "
             "| against unset | median / bound | median top speed (m/s) | failures |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    families = list(dict.fromkeys(map(family, files)))
    for path, reports in runs.items():
        for name in families:
            mine = [r for f, r in zip(files, reports) if family(f) == name]
            unset = [r for f, r in zip(files, runs[None]) if family(f) == name]
            s = batch.summary(mine)
            ratios = [r for r in map(over_bound, mine) if r is not None]
            tops = [r["speedrun"]["max_speed_mps"] for r in mine if r["success"]]
            lines.append(
                f"| {Path(path).stem if path else 'unset'} | {name} | {s['runs']} "
                f"| {pct(s['success_rate'])} | {pct(s['no_touch_rate'])} "
                f"| {s['median_speedrun_time_s']} | {against_unset(mine, unset)} "
                f"| {_fmt(statistics.median(ratios) if ratios else None)} "
                f"| {_fmt(statistics.median(tops) if tops else None)} "
                f"| {failure_reasons(mine)} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sample", choices=SAMPLES, default="full")
    parser.add_argument("--seed", type=int, default=0, help="the imperfections' seed")
    parser.add_argument("--jobs", type=int, help="worker processes (default: all cores)")
    parser.add_argument("--config", action="append", default=[],
                        help="a TOML file on top of the contest world (may be given more "
                        "than once): each set against the world unset, BENCHMARKS.md "
                        "left as it is")
    args = parser.parse_args()
    OUT.mkdir(exist_ok=True)
    files = maze_sample(args.sample)
    try:
        configs = {path: speedrun_config(path) for path in [None, *args.config]}
    except ConfigError as error:
        sys.exit(f"bench_speedrun: {error}")
    jobs = max(1, args.jobs or os.cpu_count() or 1)
    runs = {}
    try:
        for path, config in configs.items():
            name = args.sample + (f"-{Path(path).stem}" if path else "")
            runs[path] = run_kept(files, config, args.seed, jobs, f"speedrun-{name}",
                                  f"speedrun alone, {name}")
            write_atomic(OUT / f"speedrun-{name}.json", json.dumps(runs[path], indent=1))
    except KeyboardInterrupt:
        sys.exit(f"\ninterrupted: the missions that finished are kept in {OUT}/*.runs.jsonl;"
                 " run the same command again to go on")
    command = f"python benchmarks/bench_speedrun.py --sample {args.sample}" + "".join(
        f" --config {path}" for path in args.config)
    if args.config:
        print("\n".join(settings_table(command, files, runs, args.seed)))
        return
    reports = runs[None]
    by_family: dict[str, list[dict]] = {}
    for path, report in zip(files, reports):
        by_family.setdefault(family(path), []).append(report)
    lines = [f"## Speedrun alone (`{command}`)",
             "", f"Machine: {machine()}. The {WORLD} world, seed {args.seed}, `[run] "
             "speedrun_only` (the walls remembered, no search); times are simulated "
             "seconds, the bound is mousesim.bound's point mass on the same path.", "",
             "| mazes | runs | success | no touch | shortest | median speedrun (s) "
             "| median / bound | worst / bound | median top speed (m/s) | wall time (min) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    lines += [row(name, group, jobs) for name, group in by_family.items()]
    lines += ["", *notes(reports)]
    write_section("speedrun", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
