"""The command line: ``python -m mousesim COMMAND ...``.

Exit status: 0 success, 1 the run finished but failed (or a maze is illegal),
2 bad input or usage (one line on stderr naming the file and place), 130
interrupted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

from . import maze as mazes
from . import mazegen, output, signals
from .errors import InputError

SPEEDRUN_ONLY_HELP = ("skip the search: the mouse starts with the maze's walls remembered "
                      "and races at once ([run] speedrun_only)")
CONFIG_HELP = ("TOML file with [run], [sim], [sim.tof], [sim.maze], [mouse], [firmware] and "
               "[halfsize] tables (see the README)")
MAX_DRIVE_S = 3600.0
"""Longest open-loop drive: an hour of simulated time."""
MAX_RRD_RATE_HZ = 1000.0
"""The recording's rate at most: one sample per millisecond physics step."""


class UsageError(InputError):
    def __init__(self, message: str):
        super().__init__(None, None, message)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, as for any bad input
        raise UsageError(f"{message} (see '{self.prog} --help')")


def parse_size(text: str) -> tuple[int, int]:
    """``16``, ``32`` or ``WxH``."""
    try:
        if "x" in text.lower():
            w, h = (int(v) for v in text.lower().split("x"))
        else:
            w = h = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size is N or WxH, not {text!r}") from None
    if not (1 <= w <= mazes.MAX_SIZE and 1 <= h <= mazes.MAX_SIZE):
        raise argparse.ArgumentTypeError(f"size {w}x{h} is outside 1x1..32x32")
    return (w, h)


def maze_path(text: str) -> Path:
    """A maze argument: a file, or the name of a bundled maze (``mousesim maze list``)."""
    try:
        return mazes.find(text)
    except InputError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _maze_entry(path: str, maze: mazes.Maze) -> dict:
    return {
        "file": str(path),
        "size": [maze.width, maze.height],
        "start": list(maze.start),
        "goal": [list(g) for g in maze.goals],
        "shortest_path_cells": maze.shortest_path_length(),
    }


def cmd_maze_show(args) -> int:
    maze = mazes.load(args.file)
    path = maze.shortest_path()
    print(mazes.format_text(maze, path or ()), end="")
    if path is None:
        print("no path from the start to the goal")
    else:
        print(f"shortest path: {len(path) - 1} cell moves (* marks it)")
    return 0


def cmd_maze_list(args) -> int:
    for name, path in mazes.bundled().items():
        maze = mazes.load(path)
        scale = "classic" if max(maze.size) <= 16 else "half-size"
        print(f"{name:28} {maze.width}x{maze.height} {scale}, shortest path "
              f"{maze.shortest_path_length()} cell moves")
    print(f"(sources: {mazes.BUNDLED_DIR / 'README.md'})")
    return 0


def cmd_maze_info(args) -> int:
    entries = [_maze_entry(f, mazes.load(f)) for f in args.files]
    if args.json:
        print(json.dumps(entries, indent=2))
    else:
        for e in entries:
            w, h = e["size"]
            print(f"{e['file']}: {w}x{h}, start {tuple(e['start'])}, "
                  f"{len(e['goal'])} goal cells, shortest path {e['shortest_path_cells']}")
    return 0


def cmd_maze_check(args) -> int:
    illegal = 0
    for f in args.files:
        problems = mazegen.legality_problems(mazes.load(f))
        if problems:
            illegal += 1
            for p in problems:
                print(f"{f}: {p}")
        else:
            print(f"{f}: legal")
    return 1 if illegal else 0


def cmd_maze_convert(args) -> int:
    maze = mazes.load(args.input)
    output.check({"OUT": args.output}, (args.input,))
    try:
        mazes.save(maze, args.output)
    except ValueError as error:
        raise InputError(args.output, None, str(error)) from None
    return 0


def cmd_maze_generate(args) -> int:
    width, height = args.size
    config = mazegen.GeneratorConfig(loops=args.loops, straightness=args.straightness)
    try:
        maze = mazegen.generate(args.seed, width, height, config)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if args.output:
        output.check({"--output": args.output})
        try:
            mazes.save(maze, args.output)
        except ValueError as error:
            raise InputError(args.output, None, str(error)) from None
    else:
        print(mazes.format_text(maze), end="")
    return 0


def _load_sim_config(path, world: str):
    """The simulator's config of a config file: its [sim], with the mouse its [mouse]
    describes."""
    from .config import from_tables, load_tables
    from .mouse import MouseDescription
    from .runner import check_mouse_config
    from .sim import SimConfig
    from .worlds import world_tables

    base, tables = world_tables(world), {"sim": SimConfig, "mouse": MouseDescription}
    if not path:
        return from_tables(base, tables)["sim"]
    loaded = load_tables(path, tables, base=base)
    sim = dataclasses.replace(loaded["sim"], mouse=loaded["mouse"])
    check_mouse_config(path, sim)
    return sim


def cmd_world_export(args) -> int:
    from . import world

    maze = mazes.load(args.maze)
    output.check({"--output": args.output}, (args.maze, args.config))
    sim = _load_sim_config(args.config, args.world)
    scale = args.scale or sim.scale
    built = world.build(maze, world.scale_by_name(scale) if scale else None, build=sim.maze,
                        seed=args.seed, mouse=sim.mouse)
    output.write(args.output, built.to_xml().encode())
    print(f"wrote {args.output}: {built.scale.name} scale, {built.model.ngeom} geoms")
    return 0


CALIBRATION_MAZE_CELLS = {"classic": 16, "halfsize": 32}
"""The maze the described mouse is built in for its constants: one of its own scale."""


def cmd_drive(args) -> int:
    from .drive import drive

    maze = mazes.load(args.maze)
    config = _load_sim_config(args.config, args.world)
    pwm = tuple(args.pwm)
    for value in pwm:
        if not -255 <= value <= 255:
            raise UsageError(f"--pwm values are -255..255, not {value}")
    if not 0 < args.seconds <= MAX_DRIVE_S:
        raise UsageError(f"--seconds must be within 0..{MAX_DRIVE_S:g}, not {args.seconds}")
    output.check({"--json": args.json, "--csv": args.csv}, (args.maze, args.config))
    result = drive(maze, pwm, args.seconds, config, seed=args.seed)
    pose = result["pose"][-1] if result["pose"] else [float("nan")] * 3
    print(f"{args.seconds:g} s at PWM {pwm[0]}/{pwm[1]}: pose x={pose[0]:.3f} m "
          f"y={pose[1]:.3f} m yaw={pose[2]:.3f} rad, encoders {result['encoders'][-1]}, "
          f"touches {result['touches_total']}; path {result['path_m']:.4f} m, turned "
          f"{result['turns']:+.3f} turns")
    if args.json:
        output.write(args.json, json.dumps(result).encode())
    if args.csv:
        from .calibrate import log_text

        output.write(args.csv, log_text(result).encode())
    return 0


def cmd_calibrate(args) -> int:
    import tomli_w

    from . import calibrate, mazegen
    from .config import read_toml
    from .runner import rolling_radius, wheel_radius_rolling
    from .sim import SimConfig, Simulator

    measured = [given[0] for given in (args.straight, args.spin) if given]
    output.check({"--output": args.output}, (*args.logs, *measured, args.mouse))
    base = _load_sim_config(args.mouse, args.world)
    tables = read_toml(args.mouse)[0] if args.mouse else {}
    size = CALIBRATION_MAZE_CELLS[base.scale or "classic"]
    sim = Simulator(mazegen.generate(0, size, size), base)
    drivetrain = sim.drivetrain()
    logs = [calibrate.read_log(path) for path in args.logs]
    rolling = calibrate.fit_rolling(_measured(args.straight, "--straight", "METRES"),
                                    _measured(args.spin, "--spin", "TURNS"),
                                    drivetrain, rolling_radius(sim))
    wheel_radius = None
    if rolling.rolling_radius_m is not None:
        wheel_radius = wheel_radius_rolling(rolling.rolling_radius_m, sim.scale)
        drivetrain = dataclasses.replace(drivetrain, wheel_radius_m=wheel_radius)
    fitted = calibrate.fit(logs, drivetrain)
    print(f"{len(logs)} logs, PWMs {', '.join(sorted({str(log.pwm[0]) for log in logs}, key=int))}")
    print(calibrate.comparison(fitted, drivetrain))
    if rolling.rolling_radius_m is not None or rolling.track_m is not None:
        print(calibrate.rolling_comparison(rolling, rolling_radius(sim), sim.track))
    model = Simulator(sim.maze, SimConfig(scale=sim.scale.name)).drivetrain()
    if advice := calibrate.firmware_advice(fitted, drivetrain, model):
        print(advice)
    text = tomli_w.dumps(calibrate.fitted_tables(fitted, tables.get("mouse", {}),
                                                 tables.get("sim", {}), rolling, wheel_radius))
    output.write(args.output, text.encode())
    print(f"wrote {args.output}: run it with --config {args.output}")
    return 0


def _measured(given: list[str] | None, option: str, unit: str) -> tuple[str, float] | None:
    """A log and the figure measured with it (``option LOG.csv UNIT``), or None."""
    if given is None:
        return None
    path, figure = given
    try:
        value = float(figure)
    except ValueError:
        raise UsageError(f"{option} LOG.csv {unit}: {figure!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"{option} LOG.csv {unit}: {unit} must be above 0, not {figure}")
    return path, value


def _mission_maze(args) -> mazes.Maze:
    if args.maze and args.seed is not None:
        raise UsageError("give --maze FILE or --seed N, not both")
    if args.maze is None and args.seed is None:
        args.maze = mazes.find(mazes.DEFAULT_MAZE)
        print(f"no --maze or --seed given: the bundled {mazes.DEFAULT_MAZE} "
              "(python -m mousesim maze list shows the others)")
    if args.maze:
        return mazes.load(args.maze)
    width, height = args.size
    try:
        maze = mazegen.generate(args.seed, width, height)
    except ValueError as error:
        raise UsageError(str(error)) from None
    return maze.replace(name=f"generated-{width}x{height}-seed{args.seed}")


def _with_run_options(config, limit: float | None, speedrun_only: bool = False):
    """The mission config with ``--time-limit`` and ``--speedrun-only`` applied, when
    given."""
    changes = {} if limit is None else {"time_limit_s": limit}
    if speedrun_only:
        changes["speedrun_only"] = True
    if not changes:
        return config
    try:
        run = dataclasses.replace(config.run, **changes)
    except ValueError as error:
        raise UsageError(f"--time-limit: {error}") from None
    return dataclasses.replace(config, run=run)


def cmd_run(args) -> int:
    from .report import format_summary
    from .runner import Mission, load_config

    maze = _mission_maze(args)
    config = _with_run_options(load_config(args.config, args.world), args.time_limit,
                               args.speedrun_only)
    output.check({"--json": args.json, "--rrd": args.rrd}, (args.maze, args.config))
    spawn = args.spawn and _viewer_can_start(recording=args.rrd)
    observer = None
    if args.rrd or spawn:
        from viz.recorder import Recorder

        if not 0 < args.rrd_rate <= MAX_RRD_RATE_HZ:
            raise UsageError(f"--rrd-rate must be within 0..{MAX_RRD_RATE_HZ:g}, "
                             f"not {args.rrd_rate}")
        observer = Recorder(args.rrd, spawn=spawn, rate_hz=args.rrd_rate)
    try:
        mission = Mission(maze, config, seed=args.seed or 0, strategy=args.strategy,
                          observer=observer)
    except ValueError as error:
        raise UsageError(str(error)) from None
    interrupted = None
    with _progress_bar(config.run.time_limit_s) as progress:
        try:
            report = mission.run(progress=progress)
        except KeyboardInterrupt as stop:
            interrupted = stop
            report = stop.args[0] if stop.args else mission.report()
    return _finish_run(args.json, report, format_summary(report, args.world), interrupted)


def _viewer_can_start(recording: str | None) -> bool:
    """``--spawn`` starts the Rerun viewer, a window. Where none can open (no display, no
    viewer installed) say so in one line: with ``--rrd`` the run goes on and writes
    the file; without, there is nothing to do and it is a usage error."""
    import os
    import shutil

    missing = None
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        missing = "a display (DISPLAY and WAYLAND_DISPLAY are unset)"
    elif shutil.which("rerun") is None:
        missing = "the Rerun viewer ('rerun' is not on PATH)"
    if missing is None:
        return True
    if recording is None:
        raise UsageError(f"--spawn needs {missing}: write --rrd FILE and open it with "
                         "'rerun FILE' where there is one")
    print(f"mousesim: no live viewer: --spawn needs {missing}; writing {recording} only",
          file=sys.stderr)
    return False


def cmd_compare(args) -> int:
    from viz.compare import compare, format_reports

    if args.output is None and not args.spawn:
        raise UsageError("compare: say where to write the comparison (-o FILE.rrd) or "
                         "--spawn a viewer")
    paths = [Path(p) for p in args.recordings]
    output.check({"-o": args.output}, tuple(paths))
    if args.labels is not None and len(args.labels) != len(paths):
        raise UsageError(f"--labels: one per recording ({len(paths)}), not {len(args.labels)}")
    spawn = args.spawn and _viewer_can_start(recording=args.output)
    names, reports = compare(paths, None if args.output is None else Path(args.output),
                             labels=args.labels, spawn=spawn)
    print(format_reports(names, reports))
    if args.output:
        print(f"wrote {args.output}: open it with 'rerun {args.output}'")
    return 0


def _write_report(path: str | None, report: dict) -> None:
    if path:
        output.write(path, (json.dumps(report, indent=2) + "\n").encode())


def _finish_run(path: str | None, report: dict, summary: str,
                interrupted: BaseException | None) -> int:
    """Write the report, print its summary; the exit status of a run."""
    signals.stopping()
    _write_report(path, report)
    print(summary)
    if interrupted is not None:
        print("mousesim: interrupted", file=sys.stderr)
        return signals.exit_status(interrupted)
    return 0 if report["success"] else 1


def cmd_mms(args) -> int:
    from .mms import MmsSession, ProgramError, run_program
    from .report import format_mms_summary
    from .runner import load_config

    program = list(args.program)
    if program and program[0] == "--":
        program = program[1:]
    if not program:
        raise UsageError("no program: give it after --, e.g. -- python3 floodfill.py")
    if args.watchdog <= 0:
        raise UsageError(f"--watchdog must be positive, not {args.watchdog}")
    if args.cwd is not None and not Path(args.cwd).is_dir():
        raise UsageError(f"--cwd {args.cwd}: no such folder")
    maze = mazes.load(args.maze)
    config = _with_run_options(load_config(args.config, args.world), args.time_limit)
    output.check({"--json": args.json, "--rrd": args.rrd}, (args.maze, args.config))
    observer = None
    if args.rrd:
        from viz.recorder import MmsRecorder

        observer = MmsRecorder(args.rrd)
    session = MmsSession(maze, config, seed=args.seed, walls=args.walls, observer=observer)
    interrupted = None
    try:
        report = run_program(session, program, cwd=args.cwd, watchdog_s=args.watchdog)
    except ProgramError as error:
        report = session.report(ended=f"the program could not start: {error}",
                                program=program)
        report["failure"] = f"the program could not start: {error}"
        session.finish(report)
        _write_report(args.json, report)
        raise UsageError(str(error)) from None
    except KeyboardInterrupt as stop:
        interrupted = stop
        report = stop.args[0]
    return _finish_run(args.json, report, format_mms_summary(report), interrupted)


def cmd_batch(args) -> int:
    from tqdm import tqdm

    from . import batch
    from .runner import load_config

    files = batch.maze_files(args.paths)
    if not files:
        raise UsageError("no maze files (.txt, .num, .maz) in the paths given")
    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs must be 1 or more, not {args.jobs}")
    config = _with_run_options(load_config(args.config, args.world), args.time_limit,
                               args.speedrun_only)
    output.check({"--json": args.json, "--csv": args.csv}, (args.config, *files))
    from controllers.config import FirmwareConfig

    if args.strategy:
        try:
            FirmwareConfig(strategy=args.strategy)
        except ValueError as error:
            raise UsageError(str(error)) from None
    bar = tqdm(total=len(files), unit="maze", disable=None)
    done: list[dict] = []

    def progress(report):
        done.append(report)
        bar.set_postfix_str(f"{sum(not r['success'] for r in done)} failed", refresh=False)
        bar.update(1)

    interrupted = lost = None
    try:
        signals.go_live()
        batch.run_batch(files, config, seed=args.seed, strategy=args.strategy,
                        jobs=args.jobs, progress=progress, scheduler=args.scheduler)
    except KeyboardInterrupt as stop:
        interrupted = stop  # keep the runs that finished
    except batch.WorkerLost as error:
        lost = error  # as well
    finally:
        signals.stopping()
        bar.close()
    position = {str(f): i for i, f in reversed(list(enumerate(files)))}
    done.sort(key=lambda r: position[r["file"]])  # a cluster's arrive as they finish
    summary = batch.summary(done)
    if args.json:
        output.write(args.json, (json.dumps({"summary": summary, "runs": done},
                                                  indent=1) + "\n").encode())
    if args.csv:
        output.write(args.csv, batch.to_csv(done).encode())
    print(batch.format_summary(summary))
    if interrupted:
        print(f"mousesim: interrupted: {len(done)} of {len(files)} mazes run", file=sys.stderr)
        return signals.exit_status(interrupted)
    if lost:
        print(f"mousesim: batch stopped: {lost}; {len(done)} of {len(files)} mazes run",
              file=sys.stderr)
        return 1
    return 0 if all(r["success"] for r in done) else 1


def cmd_tune(args) -> int:
    from tqdm import tqdm

    from . import batch, tune
    from .runner import load_config

    files = batch.maze_files(args.mazes)
    if not files:
        raise UsageError("no maze files (.txt, .num, .maz) in --mazes")
    for name in ("trials", "jobs", "seeds"):
        if getattr(args, name) < 1:
            raise UsageError(f"--{name} must be 1 or more, not {getattr(args, name)}")
    try:
        objectives = tune.parse_objectives(args.objectives)
    except ValueError as error:
        raise UsageError(str(error)) from None
    base = load_config(args.config, args.world)
    journal = None if args.storage else Path(args.journal)
    if journal is not None and not journal.parent.exists():
        journal = None  # its folder is made when the study starts (out/ by default)
    output.check({"--out": args.out, "--journal": journal}, (args.config, *files))
    for f in files:
        mazes.load(f)  # a bad maze file is reported now, not in a worker
    problem = tune.storage_problem(args.storage)
    if problem:
        raise UsageError(f"--storage {args.storage}: {problem}")
    missions = len(files) * args.seeds
    bar = tqdm(total=args.trials, unit="trial", disable=None)

    def on_trial(study):
        done = tune.finished(study)
        bar.update(min(done, args.trials) - bar.n)
        best = tune.best_score(study) if len(objectives) == 1 else None
        pruned = tune.counts(study)["pruned"]
        bar.set_postfix_str(("" if best is None else f"best {best:.2f}, ")
                            + f"{pruned} pruned", refresh=True)

    def on_mission(k):
        bar.set_description(f"mission {k}/{missions}", refresh=True)

    try:
        study = tune.tune(files, args.trials, jobs=args.jobs, storage=args.storage,
                          study_name=args.study, base=base, seed=args.seed, seeds=args.seeds,
                          objectives=objectives, default_path=Path(args.journal),
                          on_trial=on_trial, on_mission=on_mission, scheduler=args.scheduler)
    except tune.StudyMismatch as error:
        raise UsageError(str(error)) from None
    except tune.WorkerLost as error:
        print(f"mousesim: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as stop:
        signals.stopping()
        print("mousesim: interrupted; the same command resumes the study", file=sys.stderr)
        return signals.exit_status(stop)
    finally:
        bar.close()
    print(_tune_summary(study, objectives, len(files), args.seeds))
    return _write_tuned(args, study, objectives, base, len(files))


def _tune_summary(study, objectives, n_mazes: int, n_seeds: int) -> str:
    from . import tune

    c = tune.counts(study)
    lines = [f"study {study.study_name!r}: {c['complete'] + c['pruned']} trials finished "
             f"({c['pruned']} pruned, {c['fail']} failed) on {n_mazes} mazes x {n_seeds} seeds"]
    errors = [t for t in study.get_trials(deepcopy=False) if tune.ERROR_ATTR in t.user_attrs]
    if errors:
        lines.append(f"  trial {errors[0].number} failed: {errors[0].user_attrs[tune.ERROR_ATTR]}")
    defaults = tune.defaults_trial(study)
    if defaults is not None:
        lines.append(f"  defaults (trial {defaults.number}): "
                     f"{tune.describe_values(defaults, objectives)}")
    front = tune.best_trials(study)
    if len(objectives) > 1:
        lines.append(f"  Pareto front ({len(front)} trials):")
    for t in front:
        label = "best (trial" if len(objectives) == 1 else "  (trial"
        lines.append(f"  {label} {t.number}): {tune.describe_values(t, objectives)}")
    return "\n".join(lines)


def _write_tuned(args, study, objectives, base, n_mazes: int) -> int:
    from . import tune

    front = tune.best_trials(study)
    if args.trial is not None:
        chosen = [t for t in study.get_trials(deepcopy=False) if t.number == args.trial]
        if not chosen or chosen[0].state != tune.TrialState.COMPLETE:
            raise UsageError(f"--trial {args.trial}: no completed trial of that number in "
                             f"study {study.study_name!r}")
        trial = chosen[0]
    elif len(objectives) > 1:
        print("write a point of the front with --trial N --out FILE")
        return 0
    elif front:
        trial = front[0]
    else:
        print("mousesim: no trial completed: nothing written", file=sys.stderr)
        return 1
    header = (f"mousesim tune: study {study.study_name!r}, trial {trial.number}: "
              f"{tune.describe_values(trial, objectives)} on {n_mazes} mazes x seeds "
              f"0..{args.seeds - 1}")
    output.write(args.out, tune.config_toml(trial, base, header).encode())
    print(f"trial {trial.number}'s config in {args.out}")
    return 0


class _progress_bar:
    """A tqdm bar over simulated time, on a terminal only."""

    def __init__(self, total_s: float):
        self.total_s = total_s

    def __enter__(self):
        from tqdm import tqdm

        self.bar = tqdm(total=round(self.total_s), unit="sim s", disable=None, leave=False,
                        bar_format="{desc} {bar} {n:.0f}/{total:.0f} sim s [{elapsed}]")
        self.done = 0.0
        return self.update

    def update(self, phase: str, sim_time_s: float) -> None:
        self.bar.set_description_str(f"{phase:>9}", refresh=False)
        self.bar.update(sim_time_s - self.done)
        self.done = sim_time_s

    def __exit__(self, *exc):
        self.bar.close()
        return False


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in 0..1, not {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in 0..1, not {value}")
    return value


def _add_world(p: argparse.ArgumentParser) -> None:
    from .worlds import DEFAULT_WORLD, WORLDS

    p.add_argument("--world", choices=list(WORLDS), default=DEFAULT_WORLD,
                   help="the imperfections the config starts from: ideal (a clean world "
                        "for debugging) or contest (the parts and the maze as a contest "
                        f"shows them; models/README.md); default {DEFAULT_WORLD}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mousesim", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    maze = commands.add_parser("maze", help="read, check, convert and generate mazes")
    maze_commands = maze.add_subparsers(dest="maze_command", required=True, parser_class=_Parser)
    p = maze_commands.add_parser("list", help="the contest mazes bundled with mousesim")
    p.set_defaults(func=cmd_maze_list)
    p = maze_commands.add_parser("show", help="print a maze and its shortest path")
    p.add_argument("file", type=maze_path)
    p.set_defaults(func=cmd_maze_show)
    p = maze_commands.add_parser("info", help="size, start, goal and shortest path of mazes")
    p.add_argument("files", nargs="+", metavar="FILE", type=maze_path)
    p.add_argument("--json", action="store_true", help="print a JSON list")
    p.set_defaults(func=cmd_maze_info)
    p = maze_commands.add_parser("check", help="say what makes mazes illegal (exit 1 if any is)")
    p.add_argument("files", nargs="+", metavar="FILE", type=maze_path)
    p.set_defaults(func=cmd_maze_check)
    p = maze_commands.add_parser("convert", help="convert between .txt, .num and .maz")
    p.add_argument("input", type=maze_path)
    p.add_argument("output")
    p.set_defaults(func=cmd_maze_convert)
    p = maze_commands.add_parser("generate", help="a seeded contest-legal maze")
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--size", type=parse_size, default=(16, 16), help="16, 32 or WxH")
    p.add_argument("--loops", type=_fraction, default=mazegen.GeneratorConfig.loops,
                   help="fraction of removable walls knocked out for loops (0..1)")
    p.add_argument("--straightness", type=_fraction,
                   default=mazegen.GeneratorConfig.straightness,
                   help="probability that corridors keep their heading (0..1)")
    p.add_argument("-o", "--output", help="file to write (.txt, .num, .maz); stdout if none")
    p.set_defaults(func=cmd_maze_generate)

    world = commands.add_parser("world", help="the MuJoCo world of a maze")
    world_commands = world.add_subparsers(dest="world_command", required=True,
                                          parser_class=_Parser)
    p = world_commands.add_parser("export", help="write the compiled world as MJCF")
    p.add_argument("--maze", required=True, type=maze_path)
    p.add_argument("--scale", choices=["classic", "halfsize"],
                   help="maze scale (default: classic up to 16x16, half-size above)")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--config", help="TOML file whose [sim.maze] table builds the maze")
    p.add_argument("--seed", type=int, default=0, help="draws the build's tolerances")
    _add_world(p)
    p.set_defaults(func=cmd_world_export)

    p = commands.add_parser("drive", help="open-loop driving at fixed PWM (system identification)")
    p.add_argument("--maze", required=True, type=maze_path)
    p.add_argument("--pwm", type=int, nargs=2, required=True, metavar=("LEFT", "RIGHT"))
    p.add_argument("--seconds", type=float, required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", help="TOML file with a [sim] table")
    p.add_argument("--json", help="write the time series here")
    p.add_argument("--csv", help="write a drive log here, as calibrate reads it")
    _add_world(p)
    p.set_defaults(func=cmd_drive)

    p = commands.add_parser(
        "calibrate", help="fit the motors to drive logs of the real mouse",
        description="Fit the motors' constant K, resistance, gearbox drag and the two "
                    "motors' factors to drive logs (CSV: t_s,pwm_left,pwm_right,"
                    "counts_left,counts_right[,supply_v]), each a straight from rest at "
                    "one PWM, at two PWMs at least (mousesim/calibrate.py says how); "
                    "with --straight and --spin, the rolling radius and the track too; "
                    "writes a config whose [mouse] and [sim] tables run the fitted mouse.")
    p.add_argument("logs", nargs="+", metavar="LOG.csv")
    p.add_argument("--mouse", help="the mouse's description, a config with [mouse] (and "
                   "[sim]) tables: its gear ratio, encoder, mass and wheels are taken as "
                   "they are (default: models/mouse.xml's)")
    p.add_argument("--straight", nargs=2, metavar=("LOG.csv", "METRES"),
                   help="a log of the mouse driven or pushed along a straight, and its "
                        "length measured along its path: fits the rolling radius")
    p.add_argument("--spin", nargs=2, metavar=("LOG.csv", "TURNS"),
                   help="a log of the mouse spun on the spot, and the turns counted: "
                        "fits the track")
    p.add_argument("-o", "--output", required=True, help="write the fitted config here")
    _add_world(p)
    p.set_defaults(func=cmd_calibrate)
    p = commands.add_parser("run", help="the whole mission: explore, return, speedrun")
    source = p.add_argument_group("maze (one of)")
    source.add_argument("--maze", type=maze_path,
                        help="a maze file (.txt, .num, .maz) or a bundled maze's name "
                             f"(default: {mazes.DEFAULT_MAZE})")
    source.add_argument("--seed", type=int, help="generate a maze with this seed (also seeds "
                        "the simulation's imperfections)")
    p.add_argument("--size", type=parse_size, default=(16, 16), help="with --seed: 16, 32 or WxH")
    p.add_argument("--strategy", help="as-raced, revised or proven (default: proven)")
    p.add_argument("--config", help=CONFIG_HELP)
    p.add_argument("--json", help="write the run report here")
    p.add_argument("--time-limit", type=float, help="simulated seconds (default 600)")
    p.add_argument("--speedrun-only", action="store_true", help=SPEEDRUN_ONLY_HELP)
    p.add_argument("--rrd", help="write a Rerun recording of the run here")
    p.add_argument("--spawn", action="store_true", help="stream to a live Rerun viewer")
    p.add_argument("--rrd-rate", type=float, default=50.0,
                   help="poses and plots per simulated second in the recording (default 50)")
    _add_world(p)
    p.set_defaults(func=cmd_run, holds_signals=True)

    p = commands.add_parser(
        "compare", help="two recordings as one: plots overlaid, maps side by side",
        description="Put two recordings of runs (written by run --rrd) into one: each "
                    "run's entities under its label, the speed, pose error, PWM and ToF "
                    "plots of both overlaid on one timeline, the maps side by side, the "
                    "speed profiles on one plot; the reports printed side by side.")
    p.add_argument("recordings", nargs=2, metavar="RUN.rrd")
    p.add_argument("-o", "--output", help="write the comparison here (a .rrd file)")
    p.add_argument("--labels", type=lambda text: text.split(","), metavar="A,B",
                   help="the runs' names in the comparison (default: the files' names)")
    p.add_argument("--spawn", action="store_true", help="show it in a live Rerun viewer")
    p.set_defaults(func=cmd_compare)

    p = commands.add_parser(
        "mms", help="run a program written for mms (any language) on the physical mouse",
        description="Run PROGRAM, an algorithm written for mackorone/mms, on the simulated "
                    "mouse: its commands are answered by the mouse's sensors and motion in "
                    "MuJoCo. Exit status 0 when the mouse reached the goal, 1 when not.")
    p.add_argument("--maze", required=True, type=maze_path,
                   help="a maze file (.txt, .num, .maz) or a bundled maze's name")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulation's imperfections")
    p.add_argument("--config", help=CONFIG_HELP)
    p.add_argument("--walls", choices=("sensed", "truth"), default="sensed",
                   help="answer wall queries from the mouse's ToF sensors (default) or "
                        "from the maze file")
    p.add_argument("--json", help="write the run report here")
    p.add_argument("--rrd", help="write a Rerun recording of the run here")
    p.add_argument("--time-limit", type=float, help="simulated seconds (default 600)")
    p.add_argument("--cwd", help="folder to start the program in")
    p.add_argument("--watchdog", type=float, default=60.0,
                   help="wall-clock seconds the program may go without a command (default 60)")
    p.add_argument("program", nargs=argparse.REMAINDER, metavar="-- PROGRAM [ARGS...]")
    _add_world(p)
    p.set_defaults(func=cmd_mms, holds_signals=True)

    p = commands.add_parser("batch", help="missions on every maze of files and folders")
    p.add_argument("paths", nargs="+", metavar="PATH")
    p.add_argument("--strategy", help="as-raced, revised or proven (default: proven)")
    p.add_argument("--jobs", type=int, help="worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the missions on this Dask cluster instead (pip install "
                        "'mousesim[cluster]'); --jobs is not used then")
    p.add_argument("--seed", type=int, default=0, help="seed of every run's imperfections")
    p.add_argument("--config", help=CONFIG_HELP)
    p.add_argument("--time-limit", type=float, help="simulated seconds per run (default 600)")
    p.add_argument("--speedrun-only", action="store_true", help=SPEEDRUN_ONLY_HELP)
    p.add_argument("--json", help="write the summary and every run report here")
    p.add_argument("--csv", help="write one row per run here")
    _add_world(p)
    p.set_defaults(func=cmd_batch, holds_signals=True)

    p = commands.add_parser("tune", help="tune the firmware's parameters with Optuna")
    p.add_argument("--mazes", nargs="+", required=True, metavar="PATH")
    p.add_argument("--trials", type=int, required=True, help="completed trials to reach")
    p.add_argument("--jobs", type=int, default=1, help="worker processes sharing the study")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the --jobs workers as tasks on this Dask cluster (its machines "
                        "must all reach the storage)")
    p.add_argument("--storage", help="an RDB URL (postgresql://...) or a journal file path "
                   "(default: --journal)")
    p.add_argument("--journal", default="out/tune.journal", help="the default journal file")
    p.add_argument("--study", default="mousesim", help="study name")
    p.add_argument("--config", help="base TOML config the trials start from")
    p.add_argument("--seed", type=int, default=0,
                   help="the samplers' seed (default 0; give each machine sharing a study "
                        "its own)")
    p.add_argument("--seeds", type=int, default=1,
                   help="score each trial over the imperfection seeds 0 .. N-1 (default 1)")
    p.add_argument("--objectives", default="score",
                   help="score (default), or several of score, speed, robustness "
                        "(e.g. speed,robustness: a Pareto front)")
    p.add_argument("--trial", type=int, help="write this trial's config, not the best's")
    p.add_argument("--out", default="best.toml",
                   help="where to write the best (or --trial's) config, whole")
    _add_world(p)
    p.set_defaults(func=cmd_tune)
    return parser


def main(argv: list[str] | None = None) -> int:
    """The command line; the exit status. SIGINT, SIGTERM and SIGHUP stop a command
    cleanly (see :mod:`mousesim.signals`) when it runs in the main thread.

    Called with ``argv`` (in-process, by a script or a test) it puts the previous
    signal handlers back when done; as the program (no ``argv``) it keeps its own to
    the end, so a late Ctrl-C cannot kill it while it exits."""
    import signal
    import threading

    handlers = None
    if threading.current_thread() is threading.main_thread():
        handlers = {s: signal.getsignal(s) for s in signals.STOP_SIGNALS}
        signals.install()
    try:
        return _main(argv)
    finally:
        if handlers:
            for signum, handler in handlers.items():
                # as the program: ignored to the end, since Python's own exit would put
                # back the default action, and a late Ctrl-C would kill the process
                signal.signal(signum, handler if argv is not None else signal.SIG_IGN)


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "holds_signals", False):
            signals.go_live()
        status = args.func(args)
        if signals.pending() is not None:  # arrived after the work, before its end
            signals.go_live()
        return status
    except InputError as error:
        signals.stopping()
        print(f"mousesim: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as stop:
        signals.stopping()
        print("mousesim: interrupted", file=sys.stderr)
        return signals.exit_status(stop)
    except BrokenPipeError:
        return 0
