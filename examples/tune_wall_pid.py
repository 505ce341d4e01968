"""A short parameter-tuning script with the Python API: the wall-centering PID.

Run: python examples/tune_wall_pid.py [N_TRIALS]

Tunes wall_kp and wall_kd on three generated 8x8 mazes with Optuna, scoring
each trial with mousesim.tune.mission_score, and prints the best values as a
[firmware] table that `python -m mousesim run --config` accepts.
"""

import sys

import optuna

from mousesim import mazegen
from mousesim.runner import Mission, MissionConfig
from mousesim.tune import mission_score

MAZES = [mazegen.generate(seed, 8, 8) for seed in range(3)]


def objective(trial: optuna.Trial) -> float:
    config = MissionConfig().with_firmware(
        wall_kp=trial.suggest_float("wall_kp", 300.0, 2000.0),
        wall_kd=trial.suggest_float("wall_kd", 5.0, 120.0),
    )
    return sum(mission_score(Mission(m, config, seed=0).run()) for m in MAZES) / len(MAZES)


if __name__ == "__main__":
    trials = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    study = optuna.create_study(direction="maximize",
                                sampler=optuna.samplers.TPESampler(seed=0))
    study.optimize(objective, n_trials=trials)
    print(f"# best score {study.best_value:.1f}")
    print("[firmware]")
    for name, value in study.best_params.items():
        print(f"{name} = {value!r}")
