"""Tuning: a study keeps its setup, starts from the defaults, is reproducible on one
worker, prunes what cannot win, resumes after a kill, and writes a config that runs
what the trial ran."""

import json
import os
import signal
import statistics
import subprocess
import sys
import time

import optuna
import pytest
from helpers import worker_processes

from mousesim import cli, mazegen
from mousesim import maze as mazes
from mousesim.runner import Mission, MissionConfig, RunConfig, load_config
from mousesim.tune import (
    BEST_MISSION_SCORE,
    DEFAULTS_ATTR,
    FAILURE_SCORE,
    SEARCH_SPACE,
    CannotWinPruner,
    StudyMismatch,
    mission_result,
    mission_score,
    objective_values,
    open_study,
    parse_objectives,
    storage_for,
    tune,
)

SMALL = (5, 3)
"""The size of the tuning tests' mazes: a mission in about a second."""
SLOW = {"base_pwm": 50, "search_turn_pwm": 40, "turn_pwm": 35}
"""The slowest search the space allows: it explores a small maze in more time than the
defaults do."""


def test_score_orders_success_speed_and_touches():
    ok = {"success": True, "speedrun": {"sim_time_s": 10.0}, "explore": {"sim_time_s": 100.0},
          "touches": 0}
    slower = {**ok, "speedrun": {"sim_time_s": 12.0}}
    touched = {**ok, "touches": 1}
    assert mission_score(ok) == 1000 - 10 - 10
    assert mission_score(ok) > mission_score(slower) > mission_score(touched) > FAILURE_SCORE
    assert mission_score({"success": False}) == FAILURE_SCORE


def test_objectives_over_missions():
    ok = {"score": 980.0, "success": True, "touches": 1, "speedrun_s": 10.0, "explore_s": 50.0}
    failed = {"score": FAILURE_SCORE, "success": False, "touches": 2}
    score, speed, robustness = objective_values([ok, failed], ("score", "speed", "robustness"),
                                                time_limit_s=600.0)
    assert score == (980.0 - 1000.0) / 2
    assert speed == (10.0 + 50.0 / 10 + 600.0) / 2  # a failure counts as the time limit
    # half the missions succeed; 1.5 touches per mission at a point each
    assert robustness == pytest.approx(50.0 - 1.5)
    assert parse_objectives("speed, robustness") == ("speed", "robustness")
    for bad in ("", "speed,speed", "fast"):
        with pytest.raises(ValueError, match="one or more of score, speed, robustness"):
            parse_objectives(bad)


def _mazes(tmp_path, seeds=(7, 8)):
    files = []
    for seed in seeds:
        files.append(tmp_path / f"g{seed}.txt")
        mazes.save(mazegen.generate(seed, *SMALL), files[-1])
    return files


def _trials(journal, name="mousesim"):
    return optuna.load_study(study_name=name, storage=storage_for(str(journal), journal)).trials


def test_the_defaults_run_first_and_every_mission_is_kept(tmp_path):
    files = _mazes(tmp_path)
    journal = tmp_path / "s.journal"
    study = tune(files, 2, seeds=2, default_path=journal)
    first = study.trials[0]
    assert first.user_attrs[DEFAULTS_ATTR] is True
    defaults = MissionConfig().firmware
    assert first.params == {name: getattr(defaults, name) for name in SEARCH_SPACE}
    # its value is the mean over the mazes x seeds of the default config's missions
    scores = [mission_score(Mission(mazes.load(f), MissionConfig(), seed=s).run())
              for f in files for s in (0, 1)]
    assert first.value == pytest.approx(statistics.fmean(scores), abs=1e-9)
    assert [first.user_attrs[f"{f.stem}/seed {s}"]["score"] for f in files for s in (0, 1)] \
        == pytest.approx(scores)
    # the running mean after each mission, as the pruner reads it
    assert [first.intermediate_values[k] for k in range(4)] == pytest.approx(
        [statistics.fmean(scores[:k + 1]) for k in range(4)])
    assert study.metric_names == ["score"]
    assert study.user_attrs["seeds"] == [0, 1]
    assert [m.split(" ")[0] for m in study.user_attrs["mazes"]] == [f.stem for f in files]


def test_a_study_made_on_other_mazes_seeds_or_config_is_refused(tmp_path):
    files = _mazes(tmp_path)
    journal = tmp_path / "s.journal"
    tune(files, 1, default_path=journal)
    cases = [
        ({"files": files[:1]}, "mazes g7, g8, not g7"),
        ({"seeds": (0, 1)}, "seeds 0, not 0, 1"),
        ({"base": MissionConfig(run=RunConfig(time_limit_s=300.0))},
         r"another base config \(it differs in \[run\]\)"),
        ({"objectives": ("speed", "robustness")}, "objectives score, not speed, robustness"),
    ]
    for change, message in cases:
        kwargs = {"files": files, "storage": None, "study_name": "mousesim",
                  "base": MissionConfig(), "seeds": (0,), "objectives": ("score",),
                  "default_path": journal, **change}
        with pytest.raises(StudyMismatch, match=message + ".*--study NAME"):
            open_study(**kwargs)
    # a maze file of the same name with other walls is another maze
    mazes.save(mazegen.generate(99, *SMALL), files[0])
    with pytest.raises(StudyMismatch, match="mazes of the same names with other contents"):
        open_study(files, storage=None, study_name="mousesim", base=MissionConfig(),
                   seeds=(0,), objectives=("score",), default_path=journal)
    # another name is another study
    open_study(files, storage=None, study_name="other", base=MissionConfig(), seeds=(0,),
               objectives=("score",), default_path=journal)


def test_a_study_on_one_worker_is_reproducible(tmp_path):
    files = _mazes(tmp_path, seeds=(7,))

    def trials(name):
        study = tune(files, 3, seed=3, default_path=tmp_path / f"{name}.journal")
        return [(t.state, t.params, t.values, t.intermediate_values) for t in study.trials]

    first, second = trials("a"), trials("b")
    assert len(first) >= 3 and first == second
    # the sampler's seed matters: another draws other parameters
    other = tune(files, 3, seed=4, default_path=tmp_path / "c.journal")
    assert [t.params for t in other.trials[1:]] != [p for _, p, _, _ in first[1:]]


def _succeeds(maze, config) -> bool:
    return Mission(maze, config, seed=0).run()["success"]


def test_a_trial_that_fails_its_first_mission_is_pruned_there(tmp_path):
    first = _mazes(tmp_path, seeds=(7,))[0]
    files = [first]
    for copy in ("b", "c"):  # the same maze again: the defaults succeed on all three
        files.append(tmp_path / f"g7{copy}.txt")
        files[-1].write_bytes(first.read_bytes())
    maze = mazes.load(first)
    # a time limit that the defaults keep and the slow search does not (the firmware
    # plans with the contest's time, so the limit is found by trying)
    for limit in range(20, 40, 2):
        base = MissionConfig(run=RunConfig(time_limit_s=float(limit)))
        if _succeeds(maze, base) and not _succeeds(maze, base.with_firmware(**SLOW)):
            break
    else:
        pytest.fail("no time limit between the default and the slow search")
    journal = tmp_path / "s.journal"
    study, _ = open_study(files, storage=None, study_name="p", base=base, seeds=(0,),
                          objectives=("score",), default_path=journal)
    defaults = {name: getattr(base.firmware, name) for name in SEARCH_SPACE}
    study.enqueue_trial({**defaults, **SLOW})
    tune(files, 2, study_name="p", base=base, default_path=journal)
    trials = _trials(journal, "p")
    assert trials[0].state == optuna.trial.TrialState.COMPLETE
    assert all(trials[0].user_attrs[f"{f.stem}/seed 0"]["success"] for f in files)
    slow_trial = trials[1]
    assert slow_trial.params["base_pwm"] == SLOW["base_pwm"]
    assert slow_trial.state == optuna.trial.TrialState.PRUNED
    assert list(slow_trial.intermediate_values) == [0]  # one mission of three
    assert slow_trial.user_attrs["g7/seed 0"]["success"] is False
    assert "g7b/seed 0" not in slow_trial.user_attrs


def test_the_pruner_stops_only_a_trial_that_cannot_win():
    study = optuna.create_study(direction="maximize", pruner=CannotWinPruner(missions=4))
    study.add_trial(optuna.trial.create_trial(value=900.0))

    def objective(missions):
        def run(trial):
            for step in range(len(missions)):
                trial.report(statistics.fmean(missions[:step + 1]), step)
                if trial.should_prune():
                    raise optuna.TrialPruned()
            return statistics.fmean(missions)
        return run

    # after 700, three perfect missions would make 925, above 900: it goes on (to 917.5)
    study.optimize(objective([700.0, 990.0, 990.0, 990.0]), n_trials=1)
    assert study.trials[-1].state == optuna.trial.TrialState.COMPLETE
    # a failure: even three perfect missions leave (−1000 + 3000) / 4 = 500 < best
    study.optimize(objective([FAILURE_SCORE, 990.0, 990.0, 990.0]), n_trials=1)
    assert study.trials[-1].state == optuna.trial.TrialState.PRUNED
    assert list(study.trials[-1].intermediate_values) == [0]
    # a trial that ran every mission completes, even below the best: nothing to save
    study.optimize(objective([900.0, 900.0, 900.0, 900.0]), n_trials=1)
    assert study.trials[-1].state == optuna.trial.TrialState.COMPLETE
    # after 980, 880 and 800 a perfect last mission makes 915, below 917.5
    study.optimize(objective([980.0, 880.0, 800.0, BEST_MISSION_SCORE]), n_trials=1)
    assert study.trials[-1].state == optuna.trial.TrialState.PRUNED
    assert list(study.trials[-1].intermediate_values) == [0, 1, 2]


def test_the_written_config_runs_what_the_best_trial_ran(tmp_path, capsys):
    files = _mazes(tmp_path)
    out, journal = tmp_path / "best.toml", tmp_path / "s.journal"
    status = cli.main(["tune", "--mazes", *map(str, files), "--trials", "3", "--seeds", "2",
                       "--journal", str(journal), "--out", str(out), "--world", "contest"])
    assert status == 0
    printed = capsys.readouterr().out
    best = optuna.load_study(study_name="mousesim", storage=storage_for(str(journal), journal))
    best = best.best_trial
    assert f"best (trial {best.number}): score {best.value:.2f}" in printed
    scores = []
    for f in files:  # seed 0 with `run`, seed 1 with `batch --seed 1`
        report = tmp_path / f"{f.stem}-0.json"
        cli.main(["run", "--maze", str(f), "--config", str(out), "--json", str(report)])
        scores.append(mission_result(json.loads(report.read_text()))["score"])
        report = tmp_path / f"{f.stem}-1.json"
        cli.main(["batch", str(f), "--seed", "1", "--config", str(out), "--json", str(report)])
        scores.append(mission_result(json.loads(report.read_text())["runs"][0])["score"])
    assert statistics.fmean(scores) == pytest.approx(best.value, abs=1e-9)


def test_a_multi_objective_study_prints_its_front_and_writes_a_point(tmp_path, capsys):
    files = _mazes(tmp_path, seeds=(7,))
    journal, out = tmp_path / "s.journal", tmp_path / "point.toml"
    args = ["tune", "--mazes", str(files[0]), "--trials", "3", "--journal", str(journal),
            "--objectives", "speed,robustness", "--out", str(out)]
    assert cli.main(args) == 0
    printed = capsys.readouterr().out
    assert "Pareto front" in printed and not out.exists()
    study = optuna.load_study(study_name="mousesim", storage=storage_for(str(journal), journal))
    assert study.metric_names == ["speed", "robustness"]
    for t in study.best_trials:
        assert f"(trial {t.number}): speed {t.values[0]:.2f} s" in printed
    point = study.best_trials[0]
    assert cli.main([*args, "--trial", str(point.number)]) == 0
    written = load_config(out).firmware
    assert all(getattr(written, k) == v for k, v in point.params.items())
    assert cli.main([*args, "--trial", "99"]) == 2
    assert "--trial 99: no completed trial" in capsys.readouterr().err


def test_killed_study_resumes_and_best_toml_changes_the_run(tmp_path):
    maze_file = tmp_path / "m.txt"
    mazes.save(mazegen.generate(7, 5, 5), maze_file)
    base = tmp_path / "base.toml"
    base.write_text("[run]\ntime_limit_s = 60.0\n")
    journal, out = tmp_path / "study.journal", tmp_path / "best.toml"
    command = [sys.executable, "-m", "mousesim", "tune", "--mazes", str(maze_file),
               "--trials", "4", "--journal", str(journal), "--config", str(base),
               "--out", str(out)]
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)

    def done():
        if not journal.exists():
            return 0
        try:
            return sum(t.state in finished for t in _trials(journal))
        except KeyError:  # the journal is there, the study's record not yet
            return 0

    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 300
    while time.time() < deadline and done() < 2:
        time.sleep(0.3)
    proc.kill()
    proc.wait()
    assert 2 <= done() < 4 and not out.exists()
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr
    assert done() == 4
    # the best trial's config loads back and runs what it ran
    assert "[firmware]" in out.read_text()
    default, tuned = load_config(base), load_config(out)
    best = optuna.load_study(study_name="mousesim",
                             storage=storage_for(str(journal), journal)).best_trial
    assert tuned.run == default.run
    if best.user_attrs.get(DEFAULTS_ATTR):  # the defaults won: the base config, unchanged
        assert tuned == default
        return
    # the speeds were tried on both mice, so the half-size table carries them too
    assert tuned.halfsize.turn_pwm == tuned.firmware.turn_pwm == best.params["turn_pwm"]
    assert tuned.firmware != default.firmware
    maze = mazes.load(maze_file)
    a = Mission(maze, default, seed=0).run()
    b = Mission(maze, tuned, seed=0).run()
    assert a["explore"]["distance_m"] != b["explore"]["distance_m"]


def _two_worker_study(tmp_path):
    """``tune --jobs 2`` of 8 trials started: (its process, command, journal, best file)."""
    files = _mazes(tmp_path)
    journal, out = tmp_path / "s.journal", tmp_path / "best.toml"
    command = [sys.executable, "-m", "mousesim", "tune", "--mazes", *map(str, files),
               "--trials", "8", "--jobs", "2", "--journal", str(journal), "--out", str(out)]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, command, journal, out


def test_a_stopped_study_on_two_processes_ends_cleanly_and_resumes(tmp_path):
    proc, command, journal, out = _two_worker_study(tmp_path)

    def started():
        try:
            return journal.exists() and any(t.state.is_finished() for t in _trials(journal))
        except KeyError:
            return False

    deadline = time.time() + 300
    while time.time() < deadline and not started():
        time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM
    assert err.strip() == "mousesim: interrupted; the same command resumes the study"
    assert not out.exists()
    # the trials cut short are failed (not left running), and do not count
    states = [t.state for t in _trials(journal)]
    assert optuna.trial.TrialState.FAIL in states
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    assert sum(t.state in finished for t in _trials(journal)) >= 8 and out.exists()


def test_a_worker_killed_mid_study_leaves_the_other_to_finish_it(tmp_path):
    """One of two workers killed (as the kernel's out-of-memory killer would): the other
    runs the study to its trials, and the command ends, the best written."""
    proc, _, journal, out = _two_worker_study(tmp_path)

    def started():
        try:
            return (len(worker_processes(proc.pid)) == 2 and journal.exists()
                    and any(t.state.is_finished() for t in _trials(journal)))
        except KeyError:
            return False

    deadline = time.time() + 300
    while time.time() < deadline and not started():
        time.sleep(0.3)
    assert started()
    os.kill(worker_processes(proc.pid)[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    assert sum(t.state in finished for t in _trials(journal)) >= 8 and out.exists()
