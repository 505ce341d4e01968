"""Many missions: every maze of some files and folders, in parallel processes or on a
Dask cluster.

Each run depends only on its maze, its seed and the configuration, so the
reports are the same whatever the number of worker processes or machines
(timing fields aside). On a cluster (``scheduler``) each mission is sent with its
maze file's content, so workers need mousesim installed, not the files; a worker
that dies has its missions run again on another (Dask reschedules them).
"""

from __future__ import annotations

import csv
import io
import multiprocessing
import os
import signal
import statistics
from collections.abc import Callable, Iterable
from pathlib import Path

from . import cluster
from . import maze as mazes
from .errors import InputError
from .runner import Mission, MissionConfig
from .signals import SIGNAL_EXIT_BASE, STOP_SIGNALS

TIMING_FIELDS = ("wall_time_s", "real_time_factor")


def maze_files(paths: Iterable[str | Path]) -> list[Path]:
    """The maze files named (or bundled mazes by name), and those inside the folders
    named, sorted within each folder."""
    files: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            files.extend(sorted(f for f in p.rglob("*") if f.suffix.lower() in mazes.FORMATS))
        elif p.exists():
            files.append(p)
        elif p.parent == Path(".") and p.stem in mazes.bundled():
            files.append(mazes.find(p))
        else:
            raise InputError(p, None, "no such file or folder, and no bundled maze of that name")
    return files


def _failed_row(path: str, failure: str) -> dict:
    return {"file": path, "maze": Path(path).stem, "success": False, "failure": failure}


Job = tuple  # (path, config, seed, strategy) and, on a cluster, the file's bytes


def run_one(job: Job) -> dict:
    """One mission in a worker. Any error of one maze (a file that cannot be read, a
    maze the mouse cannot be built for, a crash) is a failed row, not the batch's end."""
    path, config, seed, strategy, *content = job
    try:
        maze = mazes.loads(content[0], path) if content else mazes.load(path)
    except InputError as error:
        return _failed_row(path, f"bad maze file: {error}")
    except Exception as error:  # any fault of one file is that row's failure
        return _failed_row(path, f"bad maze file: {type(error).__name__}: {error}")
    try:
        report = Mission(maze, config, seed=seed, strategy=strategy).run()
    except Exception as error:
        return _failed_row(path, f"error: {type(error).__name__}: {error}")
    report["file"] = path
    report["shortest_path_cells"] = maze.shortest_path_length()
    return report


SIGNAL_POLL_S = 0.2
"""How often the parent looks up from waiting for a mission, so a stop signal is
handled within this."""


class WorkerLost(RuntimeError):
    """A worker process ended in the middle of the batch (killed: the kernel's
    out-of-memory killer, a signal to that process alone). The pool would start
    another and wait for ever for the mission the lost one was running; the batch
    stops instead, with the reports it has."""

    def __init__(self, exitcode: int, reports: list[dict]):
        how = f"by signal {-exitcode}" if exitcode < 0 else f"with status {exitcode}"
        super().__init__(f"a worker process ended {how} in the middle of a mission")
        self.reports = reports


def _exit_on_sigterm(signum, frame) -> None:
    """A worker's SIGTERM (the parent ending the pool, or a signal to the whole process
    group): exit by an exception, so that a lock of the pool's queues held at that
    moment is released on the way out rather than left held by a dead process."""
    raise SystemExit(SIGNAL_EXIT_BASE + signum)


def _worker_init() -> None:
    """Workers leave Ctrl-C and a closed terminal to the parent, which ends the pool by
    SIGTERM: that one ends a worker, cleanly."""
    for signum in STOP_SIGNALS:
        signal.signal(signum, _exit_on_sigterm if signum == signal.SIGTERM else signal.SIG_IGN)


def run_batch(files: list[Path], config: MissionConfig | None = None, *, seed: int = 0,
              strategy: str | None = None, jobs: int | None = None,
              progress: Callable[[dict], None] | None = None,
              scheduler: str | None = None) -> list[dict]:
    """Reports in the order of ``files``; ``progress`` sees each as it arrives (in that
    order too, but on a cluster: there, as missions finish)."""
    config = config or MissionConfig()
    work = [(str(f), config, seed, strategy) for f in files]
    if scheduler:
        return _run_on_cluster(work, scheduler, progress)
    jobs = max(1, jobs or os.cpu_count() or 1)
    reports: list[dict] = []
    if jobs == 1:
        for job in work:
            reports.append(run_one(job))
            if progress:
                progress(reports[-1])
        return reports
    pool = multiprocessing.Pool(jobs, initializer=_worker_init)
    workers = list(pool._pool)  # the pool's own list: it drops a worker that ended
    try:
        results = pool.imap(run_one, work)
        for _ in work:
            report = _next_result(results, workers)
            reports.append(report)
            if progress:
                progress(report)
        pool.close()
    except WorkerLost as lost:
        lost.reports = reports
        pool.terminate()
        raise
    except BaseException:
        pool.terminate()  # an interrupt: the runs under way are dropped, not waited for
        raise
    finally:
        pool.join()
    return reports


def _next_result(results, workers: list) -> dict:
    """The next report from the pool, waited for in short steps. A signal to the whole
    process group may be taken by one of the pool's threads rather than the main one:
    its handler runs when the main thread next runs Python, which, blocked for a result
    from workers that the same signal killed, would be never. Between the steps, a
    worker that has ended (none does before the pool is closed) is :class:`WorkerLost`."""
    while True:
        try:
            return results.next(timeout=SIGNAL_POLL_S)
        except multiprocessing.TimeoutError:
            ended = next((w for w in workers if w.exitcode is not None), None)
            if ended is not None:
                raise WorkerLost(ended.exitcode, []) from None


def _with_content(job: Job) -> Job:
    """The job with its maze file's bytes, for a worker that may not see the file (one
    that cannot be read here is left to the worker to report)."""
    try:
        return (*job, Path(job[0]).read_bytes())
    except OSError:
        return job


def _run_on_cluster(work: list[Job], scheduler: str,
                    progress: Callable[[dict], None] | None) -> list[dict]:
    client = cluster.connect(scheduler)
    from distributed import as_completed

    with client:
        futures = client.map(run_one, [_with_content(job) for job in work], pure=False)
        position = {future.key: i for i, future in enumerate(futures)}
        reports: list[dict | None] = [None] * len(work)
        try:
            for future in as_completed(futures):
                i = position[future.key]
                try:
                    reports[i] = future.result()
                except Exception as error:  # its workers died too often (KilledWorker)
                    reports[i] = _failed_row(work[i][0], f"cluster: {type(error).__name__}: "
                                                         f"{error}")
                if progress:
                    progress(reports[i])
        except BaseException:
            client.cancel(futures)  # an interrupt: the missions under way are dropped
            raise
    return reports


def _median(values: list) -> float | None:
    values = [v for v in values if v is not None]
    return round(statistics.median(values), 3) if values else None


def summary(reports: list[dict]) -> dict:
    """Success rate, touches, medians of exploration steps and speedrun time, and more."""
    runs = [r for r in reports if "explore" in r]
    n = len(reports)
    succeeded = [r for r in runs if r["success"]]
    optimal = [r for r in succeeded
               if r.get("shortest_path_cells") is not None
               and len(r["speedrun"]["path"]) - 1 == r["shortest_path_cells"]]
    return {
        "runs": n,
        "success_rate": round(len(succeeded) / n, 4) if n else None,
        "no_touch_rate": round(sum(r["touches"] == 0 for r in runs) / n, 4) if n else None,
        "wall_map_exact_rate": (round(sum(r["wall_map_errors"] == 0 for r in runs) / n, 4)
                                if n else None),
        "speedrun_shortest_rate": round(len(optimal) / len(succeeded), 4) if succeeded else None,
        "touches_total": sum(r["touches"] for r in runs),
        "proofs_given_up": sum(bool(r.get("proof_given_up")) for r in runs),
        "median_explore_steps": _median([r["explore"]["steps"] for r in succeeded]),
        "median_explore_time_s": _median([r["explore"]["sim_time_s"] for r in succeeded]),
        "median_speedrun_time_s": _median([r["speedrun"]["sim_time_s"] for r in succeeded]),
        "median_speedrun_vs_bound": _median([
            r["speedrun"]["sim_time_s"] / r["speedrun"]["lower_bound_s"] for r in succeeded
            if r["speedrun"].get("lower_bound_s")]),
        "median_wall_time_s": _median([r.get("wall_time_s") for r in runs]),
    }


CSV_FIELDS = ("file", "maze", "size", "strategy", "seed", "success", "failure", "touches",
              "explore_sim_time_s", "explore_steps", "explore_cells_visited",
              "explore_distance_m", "speedrun_sim_time_s", "speedrun_cells",
              "speedrun_reached_goal", "speedrun_max_speed_mps", "speedrun_lower_bound_s",
              "shortest_path_cells",
              "proof_given_up", "wall_map_errors", "sim_time_s", "wall_time_s", "real_time_factor",
              "physics_steps")


def to_csv(reports: list[dict]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, CSV_FIELDS, extrasaction="ignore")
    writer.writeheader()
    for r in reports:
        row = dict(r)
        row["size"] = "x".join(map(str, r.get("size", [])))
        for part in ("explore", "speedrun"):
            for key, value in (r.get(part) or {}).items():
                row[f"{part}_{key}"] = value
        if "speedrun" in r:
            row["speedrun_cells"] = max(len(r["speedrun"]["path"]) - 1, 0)
        writer.writerow(row)
    return out.getvalue()


def pct(rate: float | None) -> str:
    """A rate as a percentage with one decimal, "-" where there is none."""
    return "-" if rate is None else f"{100 * rate:.1f}%"


def _value(value) -> str:
    """A median, "-" where no run gave one."""
    return "-" if value is None else f"{value:g}"


def format_summary(s: dict) -> str:
    rows = [
        ("runs", str(s["runs"])),
        ("success", pct(s["success_rate"])),
        ("no touch", pct(s["no_touch_rate"])),
        ("exact wall map", pct(s["wall_map_exact_rate"])),
        ("shortest speedrun", pct(s["speedrun_shortest_rate"])),
        ("touches", str(s["touches_total"])),
        ("median explore", f"{_value(s['median_explore_steps'])} cell moves, "
                           f"{_value(s['median_explore_time_s'])} s"),
        ("median speedrun", f"{_value(s['median_speedrun_time_s'])} s, "
                            f"{_value(s.get('median_speedrun_vs_bound'))}x its lower bound"),
        ("median wall time", f"{_value(s['median_wall_time_s'])} s per run"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:>{width}}  {v}" for k, v in rows)
