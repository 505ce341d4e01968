"""The mission under imperfections, one at a time: what the real mouse would do.

Run: python benchmarks/bench_robustness.py [--sample quick|stated|full] [--only NAME ...]
(writes the "robustness" section of BENCHMARKS.md and out/robustness-*.json)

Each setting is the ideal world with one imperfection changed, at the level a real
maze and real parts show and at twice it (the contest world's own imperfections by
group, CONTEST_PARTS); ``seed N`` draws another set of the ideal
world's imperfections (the motors' mismatch, the parts' noise); ``contest world,
seed N`` is the ``contest``
world (mousesim/worlds.py) over ten seeds. The samples (fixed, sorted file lists):

- ``quick``: every 12th classic file, every 3rd half-size file, 10 generated;
- ``stated``: every 5th classic file, every half-size file, 20 generated;
- ``full``: every solvable shared maze and 50 generated.

It takes about (runs x median wall time) / cores; the table's wall time is the
missions' wall times summed over the workers. Each mission's report is kept as it
finishes (out/robustness-*.runs.jsonl): a run stopped part way (Ctrl-C, a kill, the
machine's time) goes on where it stopped when the same command is run again on the
same code (``--fresh`` runs everything again).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (  # noqa: E402
    BENCHMARKS,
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
from mousesim.config import from_tables  # noqa: E402
from mousesim.runner import TABLES, MissionConfig, load_config  # noqa: E402
from mousesim.sim import SimConfig  # noqa: E402
from mousesim.worlds import merged, world_tables  # noqa: E402


def _sim(**changes):
    return {"sim": changes}


def _tof(**changes):
    return {"tof": changes}


SINGLE_IMPERFECTION_WORLD = "ideal"
"""The world each single imperfection is added to."""


def _twice(tables: dict) -> dict:
    """Each imperfection of a world's ``tables`` at twice its level; the cone's ray
    count and the latency switch are not levels and stay."""
    out = {}
    for key, value in tables.items():
        if isinstance(value, dict):
            out[key] = _twice(value)
        elif isinstance(value, float):
            out[key] = 2 * value
        else:
            out[key] = value
    return out


CONTEST_X2 = merged(_twice(world_tables("contest")), {"sim": {
    "motor_mismatch": 2 * SimConfig.motor_mismatch, "tof": {"noise_scale": 2.0}}})
"""The contest world with every imperfection twice as large, the motors' mismatch and
the parts' noise (on in every world) included."""

CONTEST_PARTS: dict[str, tuple[str, ...]] = {
    "maze geometry": ("maze.wall_offset_mm", "maze.wall_angle_deg", "maze.post_offset_mm",
                      "maze.wall_thickness_mm", "maze.wall_height_mm", "maze.gap_mm",
                      "maze.floor_step_mm"),
    "maze surfaces": ("maze.floor_friction_spread", "maze.reflectance_spread"),
    "range-status failures": ("tof.status_fail_at_max", "tof.status_fail_grazing"),
    "crosstalk": ("tof.crosstalk_probability",),
    "ranging latency": ("tof.latency",),
    "battery sag": ("battery_resistance_ohm",),
    "drivetrain": ("wheel_radius_spread", "gearbox_drag_spread", "backlash_deg"),
}
"""The contest world's other imperfections (its cone and lost rangings have rows of
their own), by what they come from: each group alone in the ideal world, at the
contest level and at twice it (the latency is a switch: one row)."""


def _contest_part(keys: tuple[str, ...]) -> dict:
    """The ``[sim]`` tables of the contest world's settings ``keys`` ("table.key" for
    its sub-tables) alone."""
    contest = world_tables("contest")["sim"]
    part: dict = {}
    for key in keys:
        *tables, name = key.split(".")
        source, target = contest, part
        for table in tables:
            source, target = source[table], target.setdefault(table, {})
        target[name] = source[name]
    return {"sim": part}


def _contest_parts() -> dict[str, tuple[dict, int]]:
    settings = {}
    for name, keys in CONTEST_PARTS.items():
        part = _contest_part(keys)
        settings[name] = ({"tables": part}, 0)
        if _twice(part) != part:
            settings[f"{name} x2"] = ({"tables": _twice(part)}, 0)
    return settings


SETTINGS: dict[str, tuple[dict, int]] = {
    # name: (changes to [sim] / [sim.tof], seed)
    "defaults": ({}, 0),
    "dropout 2%": (_tof(dropout_probability=0.02), 0),
    "dropout 4% (2x)": (_tof(dropout_probability=0.04), 0),
    "noise x2": (_tof(noise_scale=2.0), 0),
    "noise x4 (2x)": (_tof(noise_scale=4.0), 0),
    "25-degree cone (5 rays)": (_tof(rays=5), 0),
    "motors +4/-4%": (_sim(motor_factors=(1.04, 0.96)), 0),
    "motors -4/+4%": (_sim(motor_factors=(0.96, 1.04)), 0),
    "motors +6/-6%": (_sim(motor_factors=(1.06, 0.94)), 0),
    "motors -6/+6%": (_sim(motor_factors=(0.94, 1.06)), 0),
    "battery 7.0 V": (_sim(battery_voltage=7.0), 0),
    "battery 8.4 V": (_sim(battery_voltage=8.4), 0),
    "tyre friction 0.8": (_sim(tyre_friction=0.8), 0),
    "seed 2": ({}, 2),
    "seed 3": ({}, 3),
    **_contest_parts(),
    **{f"contest world, seed {seed}": ({"world": "contest"}, seed) for seed in range(10)},
    "contest world x2, seed 0": ({"tables": CONTEST_X2}, 0),
}


def config_for(changes: dict) -> MissionConfig:
    if "tables" in changes:
        base = MissionConfig(**from_tables(changes["tables"], TABLES))
    else:
        base = load_config(None, changes.get("world", SINGLE_IMPERFECTION_WORLD))
    sim_changes = dict(changes.get("sim", {}))
    tof = dataclasses.replace(base.sim.tof, **changes.get("tof", {}))
    return dataclasses.replace(base, sim=dataclasses.replace(base.sim, tof=tof, **sim_changes))


def run_setting(name: str, changes: dict, seed: int, files: list[Path], jobs: int,
                fresh: bool = False) -> str:
    """One setting's missions (those kept from an earlier, stopped run of the same code
    skipped unless ``fresh``), their reports in out/, and its table row."""
    slug = name.split(" (")[0].replace(" ", "-").replace("/", "")
    reports = run_kept(files, config_for(changes), seed, jobs, f"robustness-{slug}", name,
                       fresh=fresh)
    write_atomic(OUT / f"robustness-{slug}.json", json.dumps(reports, indent=1))
    s = batch.summary(reports)
    minutes = sum(r.get("wall_time_s") or 0 for r in reports) / jobs / 60
    row = (f"| {name} | {s['runs']} | {pct(s['success_rate'])} | {pct(s['no_touch_rate'])} "
           f"| {pct(s['wall_map_exact_rate'])} | {pct(s['speedrun_shortest_rate'])} "
           f"| {s['median_explore_time_s']} | {s['median_speedrun_time_s']} "
           f"| {failure_reasons(reports)} | {minutes:.1f} |")
    print(row, file=sys.stderr)
    return row


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sample", choices=SAMPLES, default="stated")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="settings to run")
    parser.add_argument("--jobs", type=int, help="worker processes (default: all cores)")
    parser.add_argument("--fresh", action="store_true",
                        help="run every mission again, not only those not kept from before")
    args = parser.parse_args()
    OUT.mkdir(exist_ok=True)
    files = maze_sample(args.sample)
    settings = {k: v for k, v in SETTINGS.items() if not args.only or k in args.only}
    lines = [f"## Robustness (`python benchmarks/bench_robustness.py --sample {args.sample}`)",
             "", f"Machine: {machine()}. {len(files)} mazes per setting (sample "
             f"{args.sample}); times are simulated seconds.", "",
             "| setting | runs | success | no touch | exact wall map | shortest speedrun "
             "| median explore (s) | median speedrun (s) | failures | wall time (min) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    jobs = max(1, args.jobs or os.cpu_count() or 1)
    try:
        for name, (changes, seed) in settings.items():
            lines.append(run_setting(name, changes, seed, files, jobs, fresh=args.fresh))
            # each row lands as its setting ends; the rows of the others stay as they were
            write_section(f"robustness-{args.sample}", "\n".join(_merged(lines, args.sample)))
    except KeyboardInterrupt:
        sys.exit(f"\ninterrupted: the missions that finished are kept in {OUT}/*.runs.jsonl;"
                 " run the same command again to go on")
    print("\n".join(_merged(lines, args.sample)))


def _merged(lines: list[str], sample_name: str) -> list[str]:
    """``lines`` (a section's header and new rows) with the rows of the settings not run
    now kept from BENCHMARKS.md, in the order of SETTINGS."""
    text = BENCHMARKS.read_text() if BENCHMARKS.exists() else ""
    start, end = f"<!-- robustness-{sample_name} -->", f"<!-- /robustness-{sample_name} -->"
    old = text.split(start)[1].split(end)[0] if start in text and end in text else ""
    rows = {}
    for line in (*old.splitlines(), *lines):
        name = line.split("|")[1].strip() if line.startswith("| ") else None
        if name in SETTINGS:
            rows[name] = line
    header = [line for line in lines if not (line.startswith("| ")
                                              and line.split("|")[1].strip() in SETTINGS)]
    return header + [rows[name] for name in SETTINGS if name in rows]


if __name__ == "__main__":
    main()
