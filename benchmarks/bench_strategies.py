"""Strategies on real contest mazes and generated ones: the mission's figures.

Run: python benchmarks/bench_strategies.py [--quick] [--world NAME]
(writes the "strategies" section of BENCHMARKS.md and out/strategies-*.json)

In the default world (``contest``) unless ``--world`` names another, seed 0. Each
mission is kept as it finishes (out/*.runs.jsonl): a run stopped part way goes on
where it stopped when run again on the same code, and a mission that
bench_robustness.py ran already (the same world, seed and maze) is not run again.

- The default strategy, ``proven``, on every maze in ../shared/mazes/classic
  and ../shared/mazes/halfsize and on 50 generated 16x16 mazes.
- All three strategies on a fixed subset (every 12th classic file,
  every 6th half-size maze, 5 generated): the comparison table.
- ``--every N`` takes every Nth classic file only, for a shorter run.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (  # noqa: E402
    OUT,
    SHARED,
    generated,
    machine,
    run_kept,
    solvable,
    write_atomic,
    write_section,
)

from mousesim import batch  # noqa: E402
from mousesim import maze as mazes  # noqa: E402
from mousesim.batch import pct  # noqa: E402
from mousesim.runner import MissionConfig, load_config  # noqa: E402
from mousesim.worlds import DEFAULT_WORLD, WORLDS  # noqa: E402


def run(label: str, files, strategy: str, config: MissionConfig) -> dict:
    name = f"strategies-{label}-{strategy}"
    reports = run_kept(files, config, 0, os.cpu_count() or 1, name, f"{label} {strategy}",
                       strategy=strategy)
    write_atomic(OUT / f"{name}.json", json.dumps(reports, indent=1))
    return batch.summary(reports)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="a few mazes only, to try it out")
    parser.add_argument("--every", type=int, default=1,
                        help="every Nth classic maze only (default: all of them)")
    parser.add_argument("--world", choices=list(WORLDS), default=DEFAULT_WORLD,
                        help=f"the world's imperfections (default {DEFAULT_WORLD})")
    args = parser.parse_args()
    try:
        tables(args)
    except KeyboardInterrupt:
        sys.exit(f"\ninterrupted: the missions that finished are kept in {OUT}/*.runs.jsonl;"
                 " run the same command again to go on")


def tables(args) -> None:
    config = load_config(None, args.world)
    OUT.mkdir(exist_ok=True)
    classic = sorted((SHARED / "classic").glob("*.txt"))[::args.every]
    half = sorted((SHARED / "halfsize").glob("*.txt"))
    gen = generated(50)
    if args.quick:
        classic, half, gen = classic[:4], half[:2], gen[:2]

    flag = f" --every {args.every}" if args.every > 1 else ""
    flag += f" --world {args.world}" if args.world != DEFAULT_WORLD else ""
    lines = [f"## Strategies (`python benchmarks/bench_strategies.py{flag}`)", "",
             f"Machine: {machine()}; the {args.world} world, seed 0 for every run; times are"
             " simulated seconds.", ""]
    every = f", one file in {args.every}" if args.every > 1 else ""
    full = {f"classic (solvable{every})": solvable(classic), "half-size (solvable)": solvable(half),
            "generated 16x16": gen}
    lines += ["### Default strategy (`proven`) on every maze", "",
              "| mazes | runs | success | no touch | exact wall map | shortest speedrun "
              "| median explore steps | median explore time (s) | median speedrun (s) "
              "| median speedrun / lower bound | median wall time (s) | proofs given up |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    all_rows = []
    for label, files in full.items():
        s = run(label.split()[0].replace("-", ""), files, "proven", config)
        all_rows.append(s)
        lines.append(f"| {label} | {s['runs']} | {pct(s['success_rate'])} | "
                     f"{pct(s['no_touch_rate'])} | {pct(s['wall_map_exact_rate'])} | "
                     f"{pct(s['speedrun_shortest_rate'])} | {s['median_explore_steps']} | "
                     f"{s['median_explore_time_s']} | {s['median_speedrun_time_s']} | "
                     f"{s['median_speedrun_vs_bound']} | "
                     f"{s['median_wall_time_s']} | {s['proofs_given_up']} |")
    unsolvable = [f for f in classic if mazes.load(f).shortest_path_length() is None]
    if unsolvable:
        reports = batch.run_batch(unsolvable, config)
        lines += ["", "Unsolvable mazes: " + "; ".join(
            f"{Path(r['file']).name}: {r['failure']} at {r.get('sim_time_s')} s"
            for r in reports)]

    every_12th = sorted((SHARED / "classic").glob("*.txt"))[::12]
    subset = solvable(every_12th) + solvable(half[::6]) + gen[:5]
    if args.quick:
        subset = subset[:3]
    lines += ["", f"### Strategies compared ({len(subset)} mazes: every 12th classic file, "
              "every 6th half-size, 5 generated)", "",
              "| strategy | success | median explore steps | median explore time (s) "
              "| median speedrun (s) | shortest speedrun | touches |",
              "|---|---|---|---|---|---|---|"]
    for strategy in ("as-raced", "revised", "proven"):
        s = run("subset", subset, strategy, config)
        lines.append(f"| {strategy} | {pct(s['success_rate'])} | {s['median_explore_steps']} | "
                     f"{s['median_explore_time_s']} | {s['median_speedrun_time_s']} | "
                     f"{pct(s['speedrun_shortest_rate'])} | {s['touches_total']} |")
    write_section("strategies", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
