"""Tuning the firmware's parameters with Optuna.

The score of one parameter set, averaged over the mazes (higher is better):

- a failed mission scores -1000;
- a successful one scores ``1000 - speedrun time - explore time / 10 - 20 * touches``
  (simulated seconds).

So success comes first, then speedrun time, then exploration time, and every
touch costs as much as 20 s of speedrun.

Storage: an Optuna journal file by default (no server; several processes can
share it; a killed study resumes where it stopped). An RDB URL
(``postgresql://user:password@host/db``) lets workers on several machines
share one study.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from collections.abc import Callable
from pathlib import Path

import optuna

from controllers.config import FirmwareConfig

from . import maze as mazes
from .runner import Mission, MissionConfig

#: The tuned parameters and their ranges.
SEARCH_SPACE: dict[str, tuple[str, float, float]] = {
    "base_pwm": ("int", 50, 110),
    "speedrun_pwm": ("int", 80, 170),
    "turn_pwm": ("int", 35, 90),
    "search_turn_pwm": ("int", 40, 90),
    "wall_kp": ("float", 300.0, 2000.0),
    "wall_kd": ("float", 5.0, 120.0),
    "enc_kp": ("float", 0.3, 4.0),
    "enc_ki": ("float", 0.0, 10.0),
    "decel_mps2": ("float", 0.8, 3.0),
    "turn_decel_rad_s2": ("float", 20.0, 120.0),
    "speedrun_accel_pwm_per_s": ("float", 200.0, 900.0),
}
FAILURE_SCORE = -1000.0


def mission_score(report: dict) -> float:
    if not report["success"]:
        return FAILURE_SCORE
    return (1000.0 - report["speedrun"]["sim_time_s"] - report["explore"]["sim_time_s"] / 10
            - 20.0 * report["touches"])


def suggest(trial: optuna.Trial) -> dict:
    params = {}
    for name, (kind, low, high) in SEARCH_SPACE.items():
        if kind == "int":
            params[name] = trial.suggest_int(name, int(low), int(high))
        else:
            params[name] = trial.suggest_float(name, low, high)
    return params


def evaluate(params: dict, maze_list: list[mazes.Maze], base: MissionConfig,
             seed: int = 0) -> float:
    config = base.with_firmware(**params)
    scores = [mission_score(Mission(m, config, seed=seed).run()) for m in maze_list]
    return sum(scores) / len(scores)


def storage_for(url: str | None, default_path: Path) -> optuna.storages.BaseStorage | str:
    """A journal file (path or ``journal:PATH``) or an RDB URL as Optuna takes it."""
    if url and "://" in url:
        return url
    path = Path(url.removeprefix("journal:")) if url else default_path
    path.parent.mkdir(parents=True, exist_ok=True)
    backend = optuna.storages.journal.JournalFileBackend(str(path))
    return optuna.storages.journal.JournalStorage(backend)


def storage_problem(url: str | None) -> str | None:
    """Why the study's storage cannot be opened, or None (an RDB URL is connected to)."""
    if not (url and "://" in url):
        return None
    try:
        optuna.storages.RDBStorage(url)
    except Exception as error:  # a bad URL, a missing driver, a server that does not answer
        return f"{type(error).__name__}: {str(error).splitlines()[0]}"
    return None


def _worker(args) -> None:
    storage_url, default_path, study_name, files, trials, base, seed = args
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name=study_name, storage=storage_for(storage_url, default_path))
    maze_list = [mazes.load(f) for f in files]
    stop = optuna.study.MaxTrialsCallback(trials, states=(optuna.trial.TrialState.COMPLETE,))
    # a trial that raises is recorded as failed, and the study goes on
    study.optimize(lambda t: evaluate(suggest(t), maze_list, base, seed), callbacks=[stop],
                   n_trials=trials, catch=(Exception,))


def completed(study: optuna.Study) -> int:
    return sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)


def tune(files: list[Path], trials: int, *, jobs: int = 1, storage: str | None = None,
         study_name: str = "mousesim", base: MissionConfig | None = None, seed: int = 0,
         default_path: Path = Path("out/tune.journal"),
         on_progress: Callable[[int], None] | None = None) -> optuna.Study:
    """Run (or resume) the study until it has ``trials`` completed trials."""
    base = base or MissionConfig()
    study = optuna.create_study(study_name=study_name, direction="maximize",
                                storage=storage_for(storage, default_path), load_if_exists=True,
                                sampler=optuna.samplers.TPESampler(seed=seed))
    work = [(storage, default_path, study_name, [str(f) for f in files], trials, base, seed)]
    if completed(study) < trials:
        if jobs <= 1:
            _worker(work[0])
        else:
            with multiprocessing.get_context("spawn").Pool(jobs) as pool:
                pool.map(_worker, work * jobs)
    study = optuna.load_study(study_name=study_name, storage=storage_for(storage, default_path))
    if on_progress:
        on_progress(completed(study))
    return study


def best_config(study: optuna.Study, base: FirmwareConfig | None = None) -> FirmwareConfig:
    """The best trial's parameters as a FirmwareConfig."""
    return dataclasses.replace(base or FirmwareConfig(), **study.best_params)
