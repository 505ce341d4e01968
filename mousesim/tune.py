"""Tuning the firmware's parameters with Optuna.

A study is tuned on a fixed set of mazes and imperfection seeds: every trial
runs one mission per (maze, seed), mazes in the order given, each seed in turn.

Objectives (``objectives``), each over those missions:

- ``score`` (the default, maximized): the mean of :func:`mission_score`. A failed
  mission scores -1000; a successful one ``1000 - speedrun time - explore time /
  10 - 20 * touches`` (simulated seconds). So success comes first, then speedrun
  time, then exploration time, and every touch costs as much as 20 s of speedrun.
- ``speed`` (minimized, s): the mean of ``speedrun time + explore time / 10`` over
  the missions that succeeded, with the same weights as the score; a failed
  mission counts as the time limit.
- ``robustness`` (maximized, %): the share of missions that succeed, less
  1 point per touch per mission (in the score a touch costs 20, a failure 2000
  below a perfect mission: a hundredth).

``speed`` and ``robustness`` together give a Pareto front of trade-offs
(Optuna's multi-objective TPE sampler).

What a study keeps (as user attributes, shown by optuna-dashboard):

- the study: its mazes (name and SHA-256 of each file), seeds, objectives,
  parameter space and base config. A study is only continued on the same ones:
  anything else is refused with both named (:class:`StudyMismatch`).
- each trial: every mission's score, success, touches and times
  (``MAZE/seed S``), and, for ``score``, the running mean as its intermediate
  value after every mission, which the :class:`CannotWinPruner` reads.

The first trial of a new study is the base config's own parameters (the
defaults, unless ``--config`` changes them), so a study never reports a best
worse than where it started.

Seeds: the missions run with the imperfection seeds ``0 .. seeds - 1`` (part of
the setup). ``seed`` seeds the samplers only: worker ``i`` of a ``tune`` call
draws from ``(seed, i)``, so ``tune`` calls on several machines sharing one
study give each a ``seed`` of its own and still share its setup.

Reproducibility: a study run whole by one worker is reproducible trial for
trial. One resumed after a kill, or run by several workers, is not: the sampler
starts afresh on resuming, and which worker finishes first decides what the
others' samplers see. Each trial's missions are deterministic either way.

Storage: an Optuna journal file by default (no server; several processes can
share it; a killed study resumes where it stopped). An RDB URL
(``postgresql://user:password@host/db``) lets workers on several machines share
one study; there, a worker that dies is noticed by its missing heartbeat and
its trial is run again (one killed before its first heartbeat, before its
parameters were drawn, is failed once it is older than the grace period).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import hashlib
import json
import multiprocessing
import signal
import statistics
import time
import uuid
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy
import optuna
from optuna.trial import TrialState

from . import cluster
from . import config as cfg
from . import maze as mazes
from .runner import TABLES, Mission, MissionConfig
from .signals import STOP_SIGNALS

#: The tuned parameters and their ranges. The speedrun's speeds are not among them: unset, they
#: follow each mouse's own limits (a speed in m/s would not suit both mice).
SEARCH_SPACE: dict[str, tuple[str, float, float]] = {
    "base_pwm": ("int", 50, 110),
    "turn_pwm": ("int", 35, 90),
    "search_turn_pwm": ("int", 40, 90),
    "wall_kp": ("float", 300.0, 2000.0),
    "wall_kd": ("float", 5.0, 120.0),
    "enc_kp": ("float", 0.3, 4.0),
    "enc_ki": ("float", 0.0, 10.0),
    "decel_mps2": ("float", 0.8, 3.0),
    "turn_decel_rad_s2": ("float", 20.0, 120.0),
}
FAILURE_SCORE = -1000.0
BEST_MISSION_SCORE = 1000.0
"""No mission scores more: its times and touches only subtract."""
TOUCH_SCORE = 20.0
EXPLORE_WEIGHT = 0.1
"""An explore second counts a tenth of a speedrun second."""
TOUCH_ROBUSTNESS_POINTS = 100.0 * TOUCH_SCORE / (BEST_MISSION_SCORE - FAILURE_SCORE)
"""Robustness points a touch per mission costs: 1, a touch's share of a failure in the score."""

OBJECTIVES = {"score": "maximize", "speed": "minimize", "robustness": "maximize"}
OBJECTIVE_UNITS = {"score": "", "speed": "s", "robustness": "%"}
DEFAULTS_ATTR = "defaults"
"""User attribute of the trial that runs the base config's own parameters."""
ERROR_ATTR = "error"
"""User attribute of a trial that failed: the error."""
FINISHED = (TrialState.COMPLETE, TrialState.PRUNED)
"""Trials that count toward ``trials``: a pruned trial ran until it could not win."""
HEARTBEAT_S = 10
"""RDB storage: a worker's heartbeat, and (times GRACE_HEARTBEATS) when a silent worker
is dead."""
GRACE_HEARTBEATS = 3
MAX_CONFIG_CHARS = 120
"""How much of a base config a mismatch message quotes."""
POLL_S = 1.0
"""How often the parent reads the study to show the progress of several workers."""
WORKER_STOP_S = 30.0
"""How long a worker stopped by SIGTERM has to record its trial as failed and end."""
WORKER_STOPPED_STATUS = 3
"""The exit status of a worker stopped by SIGTERM (not an error)."""
SCHEMA_RACE_TRIES = 5
SCHEMA_RACE_PAUSE_S = 0.2
"""Workers that open a new RDB storage at once race to create its tables: PostgreSQL's
CREATE TABLE IF NOT EXISTS is not atomic, and the loser's is refused as a duplicate.
It opens the storage again (the tables are there then), this often, this far apart."""


def mission_score(report: dict) -> float:
    if not report["success"]:
        return FAILURE_SCORE
    return (BEST_MISSION_SCORE - report["speedrun"]["sim_time_s"]
            - EXPLORE_WEIGHT * report["explore"]["sim_time_s"] - TOUCH_SCORE * report["touches"])


def mission_result(report: dict) -> dict:
    """What a trial keeps of one mission (a user attribute)."""
    result = {"score": mission_score(report), "success": bool(report["success"]),
              "touches": int(report["touches"])}
    if report["success"]:
        result["speedrun_s"] = report["speedrun"]["sim_time_s"]
        result["explore_s"] = report["explore"]["sim_time_s"]
    else:
        result["failure"] = report.get("failure", "")
    return result


def objective_values(results: Sequence[dict], objectives: Sequence[str],
                     time_limit_s: float) -> list[float]:
    """The study's objectives over the missions of one trial (the module's docstring)."""
    n = len(results)
    values = {
        "score": statistics.fmean(r["score"] for r in results),
        "speed": statistics.fmean(
            r["speedrun_s"] + EXPLORE_WEIGHT * r["explore_s"] if r["success"] else time_limit_s
            for r in results),
        "robustness": 100.0 * sum(r["success"] for r in results) / n
                      - TOUCH_ROBUSTNESS_POINTS * sum(r["touches"] for r in results) / n,
    }
    return [values[name] for name in objectives]


def parse_objectives(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in OBJECTIVES]
    if not names or unknown or len(set(names)) != len(names):
        raise ValueError(f"--objectives {text!r}: give one or more of {', '.join(OBJECTIVES)}, "
                         "each once (e.g. speed,robustness)")
    return names


def suggest(trial: optuna.Trial) -> dict:
    params = {}
    for name, (kind, low, high) in SEARCH_SPACE.items():
        if kind == "int":
            params[name] = trial.suggest_int(name, int(low), int(high))
        else:
            params[name] = trial.suggest_float(name, low, high)
    return params


def _parts(config: MissionConfig) -> dict:
    """``{table name: dataclass}`` of a mission config, as the config module writes them."""
    return {name: getattr(config, name) for name in TABLES}


def config_tables(config: MissionConfig) -> dict:
    """The config as TOML tables (plain dicts), every value set."""
    return cfg.tables_of(_parts(config))


def file_digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclasses.dataclass(frozen=True)
class StudySetup:
    """What a study's scores depend on: they compare only on the same setup."""

    mazes: tuple[tuple[str, str], ...]
    """(name, SHA-256 of the file) of each maze, in the order they run."""
    seeds: tuple[int, ...]
    objectives: tuple[str, ...]
    base: dict
    """The base config's TOML tables."""
    space: dict = dataclasses.field(default_factory=lambda: dict(SEARCH_SPACE))

    @classmethod
    def of(cls, files: Sequence[Path], seeds: Sequence[int], objectives: Sequence[str],
           base: MissionConfig) -> StudySetup:
        return cls(mazes=tuple((Path(f).stem, file_digest(f)) for f in files),
                   seeds=tuple(seeds), objectives=tuple(objectives), base=config_tables(base))

    def attrs(self) -> dict:
        """As JSON values (lists for tuples), the form a storage gives them back in."""
        return json.loads(json.dumps({
            "mazes": [f"{name} sha256:{digest}" for name, digest in self.mazes],
            "seeds": self.seeds, "objectives": self.objectives,
            "space": self.space, "base_config": self.base}))

    @property
    def missions(self) -> int:
        return len(self.mazes) * len(self.seeds)


class StudyMismatch(ValueError):
    """A study exists under this name with another setup."""


def _describe(key: str, value) -> str:
    """A setup entry in a line: maze names, seeds, objectives, ranges or config tables."""
    if value is None:
        return "none recorded"
    if key == "mazes":
        return ", ".join(v.split(" ")[0] for v in value)
    if key == "space":
        return ", ".join(f"{k} {v[1]}..{v[2]}" for k, v in value.items())
    if key == "base_config":
        return json.dumps(value, sort_keys=True)[:MAX_CONFIG_CHARS] + " ..."
    return ", ".join(map(str, value))


def _difference(key: str, stored, wanted) -> str:
    if key == "mazes" and stored and _describe(key, stored) == _describe(key, wanted):
        return "mazes of the same names with other contents"
    if key == "base_config" and stored:
        tables = sorted({t for t in (*stored, *wanted) if stored.get(t) != wanted.get(t)})
        return f"another base config (it differs in {', '.join(f'[{t}]' for t in tables)})"
    return f"{key.replace('_', ' ')} {_describe(key, stored)}, not {_describe(key, wanted)}"


def check_setup(study: optuna.Study, setup: StudySetup) -> None:
    """Record the setup of a new study; refuse to continue one made with another."""
    wanted, stored = setup.attrs(), study.user_attrs
    # a study with trials and no setup was made before setups were recorded; one whose
    # setup is being recorded by another worker right now has part of it, and no trials
    recorded = [key for key in wanted if key in stored] or (list(wanted) if study.trials
                                                            else [])
    for key in recorded:
        if stored.get(key) != wanted[key]:
            difference = _difference(key, stored.get(key), wanted[key])
            raise StudyMismatch(
                f"study {study.study_name!r} was made with {difference}: its scores do not "
                "compare with this setup's. Use --study NAME for a new study (or another "
                "--journal)")
    for key in wanted:
        if key not in recorded:
            study.set_user_attr(key, wanted[key])


class CannotWinPruner(optuna.pruners.BasePruner):
    """Stops a trial that can no longer beat the best finished one.

    After each mission the trial reports its running mean score. If every mission
    left scored :data:`BEST_MISSION_SCORE`, the trial would end at
    ``(mean * done + BEST * left) / missions``; when even that is below the best
    finished trial's score the trial is clearly losing (a failed mission, -1000,
    does it at once) and is pruned. A pruned trial could never have been the best:
    pruning saves its missions and discards nothing better. A trial that has run
    every mission completes.
    """

    def __init__(self, missions: int):
        self.missions = missions

    def prune(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> bool:
        step = trial.last_step
        best = best_score(study)
        if step is None or best is None or step + 1 >= self.missions:
            return False  # nothing run yet, nothing to beat, or nothing left to save
        done = step + 1
        bound = (trial.intermediate_values[step] * done
                 + BEST_MISSION_SCORE * (self.missions - done)) / self.missions
        return bound < best


def best_score(study: optuna.Study) -> float | None:
    values = [t.value for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
    return max(values) if values else None


def run_trial(trial: optuna.Trial, maze_list: Sequence[mazes.Maze], setup: StudySetup,
              base: MissionConfig, on_mission: Callable[[int], None] | None = None):
    """The trial's objective values, each mission kept as a user attribute (and an
    error, which fails the trial, as ``error``)."""
    try:
        return _run_missions(trial, maze_list, setup, base, on_mission)
    except Exception as error:
        trial.set_user_attr(ERROR_ATTR, f"{type(error).__name__}: {error}")
        raise


def _run_missions(trial, maze_list, setup, base, on_mission):
    config = tuned_config(trial, base, suggest(trial))
    single_score = setup.objectives == ("score",)
    results = []
    for maze, (name, _digest) in zip(maze_list, setup.mazes):
        for seed in setup.seeds:
            results.append(mission_result(Mission(maze, config, seed=seed).run()))
            trial.set_user_attr(f"{name}/seed {seed}", results[-1])
            if on_mission:
                on_mission(len(results))
            if single_score:  # Optuna prunes single-objective studies only
                trial.report(statistics.fmean(r["score"] for r in results), len(results) - 1)
                if trial.should_prune():
                    raise optuna.TrialPruned(f"cannot win after {len(results)} missions")
    values = objective_values(results, setup.objectives, base.run.time_limit_s)
    return values[0] if single_score else values


def is_rdb(url: str | None) -> bool:
    """The storage is a database server's (a URL), not a journal file."""
    return bool(url and "://" in url)


def storage_for(url: str | None, default_path: Path) -> optuna.storages.BaseStorage:
    """A journal file (path or ``journal:PATH``) or an RDB storage with a heartbeat."""
    if is_rdb(url):
        with warnings.catch_warnings():  # the heartbeat is experimental in Optuna
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            retry = optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=1)
            return _rdb_storage(url, heartbeat_interval=HEARTBEAT_S,
                                grace_period=GRACE_HEARTBEATS * HEARTBEAT_S,
                                heartbeat_stale_trial_callback=retry)
    path = Path(url.removeprefix("journal:")) if url else default_path
    path.parent.mkdir(parents=True, exist_ok=True)
    backend = optuna.storages.journal.JournalFileBackend(str(path))
    return optuna.storages.journal.JournalStorage(backend)


def _rdb_storage(url: str, **options) -> optuna.storages.RDBStorage:
    """``RDBStorage(url, **options)``, opened again if another worker was making its
    tables at the same moment (:data:`SCHEMA_RACE_TRIES`)."""
    import sqlalchemy.exc  # Optuna's own dependency, needed by RDB storages only

    for _ in range(SCHEMA_RACE_TRIES - 1):
        try:
            return optuna.storages.RDBStorage(url, **options)
        except (sqlalchemy.exc.IntegrityError, sqlalchemy.exc.ProgrammingError):
            time.sleep(SCHEMA_RACE_PAUSE_S)
    return optuna.storages.RDBStorage(url, **options)


def storage_problem(url: str | None) -> str | None:
    """Why the study's storage cannot be opened, or None (an RDB URL is connected to)."""
    if not is_rdb(url):
        return None
    try:
        _rdb_storage(url)
    except ImportError:
        return "no database driver for it (PostgreSQL: pip install 'mousesim[postgres]')"
    except Exception as error:  # a bad URL, a server that does not answer
        return f"{type(error).__name__}: {str(error).splitlines()[0]}"
    return None


def _sampler(seed: int, worker: int) -> optuna.samplers.BaseSampler:
    # TPE is Optuna's multi-objective sampler too (MOTPE); NSGA-II would spend a short
    # study on its first generation (50 random trials by default)
    state = numpy.random.SeedSequence([seed, worker]).generate_state(1)[0]
    return optuna.samplers.TPESampler(seed=int(state))


@dataclasses.dataclass(frozen=True)
class Job:
    """One worker's share of a study."""

    storage: str | None
    default_path: Path
    study_name: str
    files: tuple[str, ...]
    maze_data: tuple[bytes, ...]
    """Each file's content: a worker on another machine need not see the files."""
    trials: int
    base: MissionConfig
    setup: StudySetup
    sampler_seed: int
    worker: int


def finished(study: optuna.Study) -> int:
    return len(study.get_trials(deepcopy=False, states=FINISHED))


def _load(job: Job) -> optuna.Study:
    return optuna.load_study(
        study_name=job.study_name, storage=storage_for(job.storage, job.default_path),
        sampler=_sampler(job.sampler_seed, job.worker),
        pruner=CannotWinPruner(job.setup.missions))


def work(job: Job, on_trial: Callable[[optuna.Study], None] | None = None,
         on_mission: Callable[[int], None] | None = None,
         should_stop: Callable[[], bool] | None = None) -> None:
    """Run trials until the study has ``trials`` finished ones, or ``should_stop`` says so
    after a trial (a worker's body)."""
    # a failed trial keeps its error (ERROR_ATTR), which the summary reports
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = _load(job)
    maze_list = [mazes.loads(data, f) for f, data in zip(job.files, job.maze_data)]
    stop = optuna.study.MaxTrialsCallback(job.trials, states=FINISHED)
    callbacks = [stop] + ([lambda s, _t: on_trial(s)] if on_trial else [])
    if should_stop:
        callbacks.append(lambda s, _t: s.stop() if should_stop() else None)
    # a trial that raises is recorded as failed, and the study goes on
    study.optimize(lambda t: run_trial(t, maze_list, job.setup, job.base, on_mission),
                   callbacks=callbacks, n_trials=job.trials, catch=(Exception,))


def open_study(files: Sequence[Path], *, storage: str | None, study_name: str,
               base: MissionConfig, seeds: Sequence[int], objectives: Sequence[str],
               default_path: Path) -> tuple[optuna.Study, StudySetup]:
    """The study (made, or continued when its setup is the same), defaults enqueued."""
    setup = StudySetup.of(files, seeds, objectives, base)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name=study_name, storage=storage_for(storage, default_path), load_if_exists=True,
        directions=[OBJECTIVES[name] for name in objectives])
    check_setup(study, setup)  # objectives included, so the directions are the study's
    if is_rdb(storage):  # a journal has no heartbeat: a dead worker is told by no one
        fail_abandoned_trials(study)
    with warnings.catch_warnings():  # an experimental API: the dashboard reads it
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study.set_metric_names(list(objectives))
    if not study.trials:
        defaults = {name: getattr(base.firmware, name) for name in SEARCH_SPACE}
        study.enqueue_trial(defaults, user_attrs={DEFAULTS_ATTR: True}, skip_if_exists=True)
    return study, setup


def fail_abandoned_trials(study: optuna.Study) -> None:
    """Fail the trials that a worker killed between making them and their first
    heartbeat left running: Optuna's stale check sees only trials with a heartbeat.
    A live worker draws a trial's parameters at once, so one still without any after
    the grace period is dead."""
    cutoff = datetime.datetime.now() - datetime.timedelta(seconds=GRACE_HEARTBEATS * HEARTBEAT_S)
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if not trial.params and trial.datetime_start and trial.datetime_start < cutoff:
            # another worker may have failed it first
            with contextlib.suppress(optuna.exceptions.UpdateFinishedTrialError):
                study._storage.set_trial_state_values(trial._trial_id, state=TrialState.FAIL)


def tune(files: Sequence[Path], trials: int, *, jobs: int = 1, storage: str | None = None,
         study_name: str = "mousesim", base: MissionConfig | None = None, seed: int = 0,
         seeds: int = 1, objectives: Sequence[str] = ("score",),
         default_path: Path = Path("out/tune.journal"),
         on_trial: Callable[[optuna.Study], None] | None = None,
         on_mission: Callable[[int], None] | None = None,
         scheduler: str | None = None) -> optuna.Study:
    """Run (or resume) the study until it has ``trials`` finished trials.

    Missions run with the imperfection seeds ``0 .. seeds - 1``; ``seed`` seeds the
    samplers. With ``jobs`` > 1 the trials run in that many processes and ``on_trial``
    is called from here as the study grows; ``on_mission`` (the missions of the trial
    under way) only with one job. With ``scheduler`` the ``jobs`` workers are tasks on
    that Dask cluster (whose machines must all reach the storage: an RDB URL, or a
    journal on a filesystem they share). ``base`` is the config the trials change:
    ``MissionConfig()`` (the ideal world) unless given; the command line's is that of
    its ``--world``, contest by default."""
    base = base or MissionConfig()
    study, setup = open_study(files, storage=storage, study_name=study_name, base=base,
                              seeds=range(seeds), objectives=objectives,
                              default_path=default_path)
    data = tuple(Path(f).read_bytes() for f in files)
    jobs_of = [Job(storage, default_path, study_name, tuple(map(str, files)), data, trials,
                   base, setup, seed, i) for i in range(jobs)]
    if finished(study) < trials:
        if scheduler:
            _work_on_cluster(jobs_of, study, on_trial, scheduler)
        elif jobs <= 1:
            work(jobs_of[0], on_trial, on_mission)
        else:
            _work_in_processes(jobs_of, study, on_trial)
    study = _load(jobs_of[0])
    if on_trial:
        on_trial(study)
    return study


class WorkerLost(RuntimeError):
    """A worker process ended (killed) before the study had its trials."""


def _work_in_process(job: Job, errors) -> None:
    """A worker process's body. Ctrl-C and a closed terminal are the parent's, which
    stops the workers by SIGTERM; SIGTERM while trials run stops them as Ctrl-C would,
    so that Optuna records the trial under way as failed, not running for ever. An
    error is sent to the parent through ``errors`` (a pipe's end)."""
    for signum in STOP_SIGNALS:
        if signum != signal.SIGTERM:
            signal.signal(signum, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        work(job)
    except KeyboardInterrupt:
        raise SystemExit(WORKER_STOPPED_STATUS) from None
    except BaseException as error:
        errors.send(error)
        raise SystemExit(1) from None


def _work_in_processes(jobs: list[Job], study: optuna.Study,
                       on_trial: Callable[[optuna.Study], None] | None) -> None:
    """One spawned process per job, stopped by SIGTERM when the parent is (and killed if
    it has not ended in WORKER_STOP_S). Plain processes, not a pool: a pool stopped
    while its workers ran could wait for ever on a queue one of them held."""
    context = multiprocessing.get_context("spawn")
    pipes = [context.Pipe(duplex=False) for _ in jobs]
    workers = [context.Process(target=_work_in_process, args=(job, sender), daemon=True)
               for job, (_, sender) in zip(jobs, pipes)]
    for worker in workers:
        worker.start()

    def done() -> bool:
        deadline = time.monotonic() + POLL_S
        for worker in workers:
            worker.join(max(0.0, deadline - time.monotonic()))
        return not any(worker.is_alive() for worker in workers)

    try:
        _watch(done, study, on_trial)
    except BaseException:
        _stop(workers)
        raise
    for receiver, _ in pipes:
        if receiver.poll():
            raise receiver.recv()  # a worker's error
    lost = [worker.exitcode for worker in workers if worker.exitcode]
    if lost and finished(study) < jobs[0].trials:
        raise WorkerLost(f"a worker ended (exit status {lost[0]}) before the study had its "
                         f"{jobs[0].trials} trials ({finished(study)} finished); the same "
                         "command resumes it")


def _stop(workers: list) -> None:
    """SIGTERM each worker that runs (its trial under way is recorded as failed), then
    wait for them, killing any still there after WORKER_STOP_S."""
    for worker in workers:
        if worker.is_alive():
            worker.terminate()
    deadline = time.monotonic() + WORKER_STOP_S
    for worker in workers:
        worker.join(max(0.0, deadline - time.monotonic()))
        if worker.is_alive():
            worker.kill()
            worker.join()


def _watch(done: Callable[[], bool], study: optuna.Study,
           on_trial: Callable[[optuna.Study], None] | None) -> None:
    """Until ``done()`` (which waits a poll's time), call ``on_trial`` as the study grows."""
    seen = -1
    while not done():
        count = len(study.get_trials(deepcopy=False))
        if on_trial and count != seen:
            seen = count
            on_trial(study)


def _work_until_stopped(job: Job, stop_event: str) -> None:
    """A worker on a cluster: it stops after its trial under way once the event is set
    (Dask cannot interrupt a running task)."""
    from distributed import Event

    event = Event(stop_event)
    work(job, should_stop=event.is_set)


def _work_on_cluster(jobs: list[Job], study: optuna.Study,
                     on_trial: Callable[[optuna.Study], None] | None, scheduler: str) -> None:
    from distributed import Event

    with cluster.connect(scheduler) as client:
        stop = Event(f"mousesim-tune-stop-{uuid.uuid4().hex}")
        futures = [client.submit(_work_until_stopped, job, stop.name, pure=False)
                   for job in jobs]

        def done() -> bool:
            time.sleep(POLL_S)
            return all(f.done() for f in futures)

        try:
            _watch(done, study, on_trial)
            client.gather(futures)  # a worker's error is raised here
        except BaseException:
            stop.set()  # the workers end their trials under way, then stop
            raise


def defaults_trial(study: optuna.Study) -> optuna.trial.FrozenTrial | None:
    for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        if t.user_attrs.get(DEFAULTS_ATTR):
            return t
    return None


def best_trials(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
    """The best trial (one objective) or the Pareto front, in trial order."""
    if not study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        return []
    if len(study.directions) == 1:
        return [study.best_trial]
    return sorted(study.best_trials, key=lambda t: t.number)


def tuned_config(trial: optuna.trial.BaseTrial, base: MissionConfig,
                 params: dict | None = None) -> MissionConfig:
    """The mission config a trial runs (``params``, its parameters by default) on both
    mice; the defaults' trial runs the base config, each mouse keeping its own table."""
    if trial.user_attrs.get(DEFAULTS_ATTR):
        return base
    return base.with_firmware(**(trial.params if params is None else params))


def config_toml(trial: optuna.trial.FrozenTrial, base: MissionConfig, header: str) -> str:
    """A whole config (every table) with the trial's parameters: ``run --config`` on it
    runs what the trial ran, whatever the world."""
    tuned = tuned_config(trial, base)
    names = ", ".join(sorted(SEARCH_SPACE))
    comment = [f"# {header}", f"# tuned in [firmware] (and [halfsize] where it has them): {names}"]
    return "\n".join(comment) + "\n\n" + cfg.to_toml(_parts(tuned))


def describe_values(trial: optuna.trial.FrozenTrial, objectives: Sequence[str]) -> str:
    return ", ".join(f"{name} {value:.2f}{OBJECTIVE_UNITS[name] and ' ' + OBJECTIVE_UNITS[name]}"
                     for name, value in zip(objectives, trial.values))


def counts(study: optuna.Study) -> dict[str, int]:
    trials = study.get_trials(deepcopy=False)
    return {state.name.lower(): sum(t.state == state for t in trials)
            for state in (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL,
                          TrialState.RUNNING)}
