"""Tuning: a killed study resumes to its trial count; the TOML it writes changes a run."""

import subprocess
import sys
import time

import optuna

from mousesim import maze as mazes
from mousesim import mazegen
from mousesim.runner import Mission, load_config
from mousesim.tune import FAILURE_SCORE, mission_score, storage_for


def test_score_orders_success_speed_and_touches():
    ok = {"success": True, "speedrun": {"sim_time_s": 10.0}, "explore": {"sim_time_s": 100.0},
          "touches": 0}
    slower = {**ok, "speedrun": {"sim_time_s": 12.0}}
    touched = {**ok, "touches": 1}
    assert mission_score(ok) == 1000 - 10 - 10
    assert mission_score(ok) > mission_score(slower) > mission_score(touched) > FAILURE_SCORE
    assert mission_score({"success": False}) == FAILURE_SCORE


def test_killed_study_resumes_and_best_toml_changes_the_run(tmp_path):
    maze_file = tmp_path / "m.txt"
    mazes.save(mazegen.generate(7, 5, 5), maze_file)
    base = tmp_path / "base.toml"
    base.write_text("[run]\ntime_limit_s = 60.0\n")
    journal, out = tmp_path / "study.journal", tmp_path / "best.toml"
    command = [sys.executable, "-m", "mousesim", "tune", "--mazes", str(maze_file),
               "--trials", "4", "--journal", str(journal), "--config", str(base),
               "--out", str(out)]

    def completed():
        if not journal.exists():
            return 0
        try:
            study = optuna.load_study(study_name="mousesim",
                                      storage=storage_for(str(journal), journal))
        except KeyError:  # the journal is there, the study's record not yet
            return 0
        return sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)

    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 300
    while time.time() < deadline and completed() < 1:
        time.sleep(0.3)
    proc.kill()
    proc.wait()
    assert 1 <= completed() < 4 and not out.exists()
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr
    assert completed() == 4
    # the tuned parameters load back and change the run
    assert "[firmware]" in out.read_text()
    default = load_config(base)
    tuned = load_config(out).firmware
    # the speeds were tried on both mice, so the half-size table carries them too
    assert load_config(out).halfsize.turn_pwm == tuned.turn_pwm
    assert tuned != default.firmware
    maze = mazes.load(maze_file)
    a = Mission(maze, default, seed=0).run()
    b = Mission(maze, type(default)(run=default.run, sim=default.sim, firmware=tuned),
                seed=0).run()
    assert a["explore"]["distance_m"] != b["explore"]["distance_m"]
