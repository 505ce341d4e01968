"""Tuning and sweeps: a study's result on mazes it did not see, trials per hour, and
batch missions per minute through a local Dask cluster against worker processes.

Run: python benchmarks/bench_tune.py [--phase study|compare|throughput|dask ...]
(every phase by default; writes the "tuning" section of BENCHMARKS.md from the
phases' results in out/bench-tune-*.json, so a phase can be rerun alone).

- study: `tune` with 30 trials, 3 seeds, on 4 fixed classic mazes of ../shared/mazes
  (every 86th solvable file from the 41st), the contest world, 2 worker processes.
- compare: the defaults and the study's best on 20 other classic mazes (every 17th
  from the 6th, the tuning mazes left out), the same 3 seeds, the contest world.
- throughput: fresh studies of 8 trials on 2 of the tuning mazes (seed 0) with 1 and
  with 2 processes, alternated, two of each: trials and missions per hour, medians.
- dask: the same 12 generated 16x16 mazes (ideal world) with `--jobs 2` and through a
  local Dask cluster (a scheduler and 2 single-thread worker processes), alternated,
  two of each: missions per minute, medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import OUT, SHARED, generated, machine, solvable, write_section  # noqa: E402

from mousesim import batch, tune  # noqa: E402
from mousesim.runner import load_config  # noqa: E402

WORLD = "contest"
TRIALS, SEEDS, STUDY_JOBS = 30, 3, 2
THROUGHPUT_TRIALS, REPEATS = 8, 2
DASK_MAZES = 12
PHASES = ("study", "compare", "throughput", "dask")


def classic() -> list[Path]:
    return solvable(batch.maze_files([SHARED / "classic"]))


def tuning_mazes() -> list[Path]:
    return classic()[40::86][:4]


def other_mazes() -> list[Path]:
    chosen = set(tuning_mazes())
    return [f for f in classic()[5::17] if f not in chosen][:20]


def result_path(phase: str) -> Path:
    return OUT / f"bench-tune-{phase}.json"


def study_phase() -> dict:
    journal = OUT / "bench-tune.journal"
    journal.unlink(missing_ok=True)
    base = load_config(None, WORLD)
    start = time.perf_counter()
    study = tune.tune(tuning_mazes(), TRIALS, jobs=STUDY_JOBS, seeds=SEEDS, base=base,
                      study_name="bench", default_path=journal)
    wall = time.perf_counter() - start
    best, defaults = study.best_trial, tune.defaults_trial(study)
    (OUT / "bench-tune-best.toml").write_text(
        tune.config_toml(best, base, f"bench_tune.py: trial {best.number}"))
    missions = sum(k.endswith(tuple(f"/seed {s}" for s in range(SEEDS)))
                   for t in study.trials for k in t.user_attrs)
    return {"mazes": [f.stem for f in tuning_mazes()], "wall_s": wall, "missions": missions,
            "counts": tune.counts(study), "best": {"trial": best.number, "score": best.value,
                                                   "params": best.params},
            "defaults": defaults.value if defaults else None}


def _batch_summary(files, config) -> dict:
    reports = [r for seed in range(SEEDS)
               for r in batch.run_batch(files, config, seed=seed, jobs=2)]
    s = batch.summary(reports)
    s["touches_per_run"] = s["touches_total"] / len(reports)
    s["score"] = statistics.fmean(tune.mission_score(r) if "explore" in r
                                  else tune.FAILURE_SCORE for r in reports)
    return s


def compare_phase() -> dict:
    from mousesim.runner import load_config as load

    base = load_config(None, WORLD)
    best = load(OUT / "bench-tune-best.toml")
    files = other_mazes()
    return {"mazes": len(files), "defaults": _batch_summary(files, base),
            "best": _batch_summary(files, best)}


def _study_rate(jobs: int) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        study = tune.tune(tuning_mazes()[:2], THROUGHPUT_TRIALS, jobs=jobs,
                          base=load_config(None, WORLD), default_path=Path(folder) / "t.journal")
        hours = (time.perf_counter() - start) / 3600
        missions = sum(k.endswith("/seed 0") for t in study.trials for k in t.user_attrs)
        return tune.finished(study) / hours, missions / hours


def throughput_phase() -> dict:
    rates: dict[int, list] = {1: [], 2: []}
    for _ in range(REPEATS):
        for jobs in (1, 2):
            rates[jobs].append(_study_rate(jobs))
    return {str(jobs): {"trials_per_hour": statistics.median(r[0] for r in runs),
                        "missions_per_hour": statistics.median(r[1] for r in runs)}
            for jobs, runs in rates.items()}


def dask_phase() -> dict:
    from distributed import LocalCluster

    files = generated(DASK_MAZES)
    config = load_config(None, "ideal")
    rates: dict[str, list[float]] = {"jobs 2": [], "dask": []}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        for _ in range(REPEATS):
            for name, kwargs in (("jobs 2", {"jobs": 2}), ("dask", {"scheduler":
                                                                     cluster.scheduler_address})):
                start = time.perf_counter()
                batch.run_batch(files, config, **kwargs)
                rates[name].append(len(files) / (time.perf_counter() - start) * 60)
    return {name: statistics.median(r) for name, r in rates.items()}


def table(header: list[str], rows: list[list]) -> list[str]:
    """Markdown table lines."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(map(str, row)) + " |" for row in rows)]


def study_lines(s: dict) -> list[str]:
    c = s["counts"]
    params = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                       for k, v in s["best"]["params"].items())
    return ["", f"### A study: {TRIALS} trials x {SEEDS} seeds on {len(s['mazes'])} classic "
                f"mazes ({', '.join(s['mazes'])}), {STUDY_JOBS} processes", "",
            f"{c['complete'] + c['pruned']} trials finished ({c['pruned']} pruned, "
            f"{c['fail']} failed), {s['missions']} missions in {s['wall_s'] / 60:.1f} min. "
            f"Score: defaults {s['defaults']:.2f}, best {s['best']['score']:.2f} "
            f"(trial {s['best']['trial']}).", "", f"Best parameters: {params}"]


def compare_lines(r: dict) -> list[str]:
    rows = [[name, m["runs"], batch.pct(m["success_rate"]), batch.pct(m["no_touch_rate"]),
             f"{m['touches_per_run']:.2f}", batch.pct(m["wall_map_exact_rate"]),
             m["median_speedrun_time_s"], m["median_explore_time_s"], f"{m['score']:.2f}"]
            for name, m in ((n, r[n]) for n in ("defaults", "best"))]
    return ["", f"### The best against the defaults on {r['mazes']} other classic mazes "
                f"x {SEEDS} seeds", "",
            *table(["config", "runs", "success", "no touch", "touches per run",
                    "exact wall map", "median speedrun (s)", "median explore (s)",
                    "mean score"], rows)]


def throughput_lines(t: dict) -> list[str]:
    rows = [[jobs, f"{v['trials_per_hour']:.0f}", f"{v['missions_per_hour']:.0f}"]
            for jobs, v in t.items()]
    ratio = {k: t["2"][k] / t["1"][k] for k in ("trials_per_hour", "missions_per_hour")}
    return ["", f"### Trials per hour ({THROUGHPUT_TRIALS}-trial studies on 2 of the tuning "
                f"mazes, seed 0; medians of {REPEATS}, alternated)", "",
            *table(["processes", "trials per hour", "missions per hour"], rows), "",
            f"2 processes against 1: {ratio['trials_per_hour']:.2f}x trials, "
            f"{ratio['missions_per_hour']:.2f}x missions"]


def dask_lines(d: dict) -> list[str]:
    rows = [["`batch --jobs 2`", f"{d['jobs 2']:.1f}"],
            ["`batch --scheduler` (a scheduler, 2 workers of 1 thread)", f"{d['dask']:.1f}"]]
    return ["", f"### Batch through a local Dask cluster ({DASK_MAZES} generated 16x16 mazes, "
                f"ideal world; medians of {REPEATS}, alternated)", "",
            *table(["how", "missions per minute"], rows), "",
            f"Dask against processes: {d['dask'] / d['jobs 2']:.2f}x"]


def write() -> None:
    lines = ["## Tuning and sweeps (`python benchmarks/bench_tune.py`)", "",
             f"Machine: {machine()}; the {WORLD} world unless stated."]
    render = {"study": study_lines, "compare": compare_lines, "throughput": throughput_lines,
              "dask": dask_lines}
    for phase in PHASES:
        if result_path(phase).exists():
            lines += render[phase](json.loads(result_path(phase).read_text()))
    write_section("tuning", "\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phase", nargs="*", choices=PHASES, default=list(PHASES),
                        help="the phases to run (none: only rewrite the section)")
    args = parser.parse_args()
    OUT.mkdir(exist_ok=True)
    run = {"study": study_phase, "compare": compare_phase, "throughput": throughput_phase,
           "dask": dask_phase}
    for phase in args.phase:
        start = time.perf_counter()
        result = run[phase]()
        result_path(phase).write_text(json.dumps(result, indent=1) + "\n")
        print(f"{phase}: {time.perf_counter() - start:.0f} s", flush=True)
        write()
    write()


if __name__ == "__main__":
    main()
