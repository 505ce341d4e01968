"""Across machines on real engines: a tuning study shared through a PostgreSQL server,
and batch missions on a Dask cluster, both started here on 127.0.0.1."""

import json
import os
import signal
import subprocess
import sys
import time

import optuna
import pytest
from services import dask_cluster, postgres_server, wait_for

from mousesim import batch, mazegen, tune
from mousesim import maze as mazes
from mousesim.runner import load_config

SMALL = (5, 3)
WORKER_TIMEOUT_S = 300


def _maze_files(tmp_path, seeds):
    files = []
    for seed in seeds:
        files.append(tmp_path / f"g{seed}.txt")
        mazes.save(mazegen.generate(seed, *SMALL), files[-1])
    return files


def _finished(study):
    return len(study.get_trials(deepcopy=False, states=tune.FINISHED))


def test_two_tune_workers_share_a_postgresql_study_and_survive_a_kill(tmp_path, monkeypatch):
    with postgres_server() as url:
        maze = _maze_files(tmp_path, (7,))[0]

        def worker(seed):
            return subprocess.Popen(
                [sys.executable, "-m", "mousesim", "tune", "--mazes", str(maze), "--trials", "6",
                 "--storage", url, "--study", "shared", "--seed", str(seed),
                 "--out", str(tmp_path / f"best{seed}.toml")],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

        first, second = worker(1), worker(2)
        cli_base = load_config(None)  # the workers' base: the command line's default world
        storage = tune.storage_for(url, tmp_path / "unused.journal")

        def study():
            return optuna.load_study(study_name="shared", storage=storage)

        def started():
            # every trial under way past its start (parameters drawn, so its heartbeat
            # is recorded): a worker killed between creating a trial and its first
            # heartbeat leaves a trial that Optuna's stale check never sees
            try:
                now = study()
            except KeyError:  # the study's record is not there yet
                return False
            running = [t for t in now.trials if t.state == optuna.trial.TrialState.RUNNING]
            return _finished(now) >= 2 and bool(running) and all(t.params for t in running)

        assert wait_for(started, WORKER_TIMEOUT_S)
        first.kill()  # mid-study: its trial under way is left running
        first.wait()
        out, err = second.communicate(timeout=WORKER_TIMEOUT_S)
        assert second.returncode == 0, err
        trials = study().trials
        assert _finished(study()) >= 6
        # both workers ran trials: two samplers, two sets of parameters
        assert len({tuple(sorted(t.params.items())) for t in trials}) >= 3
        running = sum(t.state == optuna.trial.TrialState.RUNNING for t in trials)
        assert running <= 1
        # resumed later by another worker: the dead one's heartbeat is stale, its trial
        # is failed and run again, and the study reaches its new count
        monkeypatch.setattr(tune, "HEARTBEAT_S", 1)
        time.sleep(3 * tune.HEARTBEAT_S + 1)
        tune.tune([maze], 8, storage=url, study_name="shared", seed=3, base=cli_base,
                  default_path=tmp_path / "unused.journal")
        trials = study().trials
        assert _finished(study()) >= 8
        assert not [t for t in trials if t.state == optuna.trial.TrialState.RUNNING]
        failed = [t for t in trials if t.state == optuna.trial.TrialState.FAIL]
        assert len(failed) == running
        # the setup is the study's: another maze set is refused here too
        other = _maze_files(tmp_path, (8,))
        with pytest.raises(tune.StudyMismatch, match="mazes g7, not g8"):
            tune.tune(other, 9, storage=url, study_name="shared", base=cli_base,
                      default_path=tmp_path / "unused.journal")


def test_a_trial_left_before_its_first_heartbeat_is_failed_on_resuming(tmp_path, monkeypatch):
    """A worker killed between making a trial and drawing its parameters leaves it
    running with no heartbeat, which Optuna's stale check never fails."""
    with postgres_server() as url:
        maze = _maze_files(tmp_path, (7,))
        base = load_config(None)

        def open_it():
            return tune.open_study(maze, storage=url, study_name="s", base=base, seeds=(0,),
                                   objectives=("score",), default_path=tmp_path / "j")[0]

        monkeypatch.setattr(tune, "HEARTBEAT_S", 1)
        study = open_it()
        abandoned = optuna.load_study(study_name="s", storage=url).ask()  # no heartbeat
        open_it()  # younger than the grace period: it may be a live worker's
        assert study.trials[abandoned.number].state == optuna.trial.TrialState.RUNNING
        time.sleep(tune.GRACE_HEARTBEATS * tune.HEARTBEAT_S + 1)
        open_it()
        assert study.trials[abandoned.number].state == optuna.trial.TrialState.FAIL


RACE_ROUNDS = 8
RACERS = 3
OPEN_AT_ONCE = """
import sys, time
from mousesim import tune
start, url = float(sys.argv[1]), sys.argv[2]
time.sleep(max(0.0, start - time.time()))
problem = tune.storage_problem(url)
if problem:
    sys.exit(problem)
tune.storage_for(url, None)
"""


def test_workers_that_open_a_new_postgresql_storage_at_once_all_open_it():
    # PostgreSQL refuses one of two CREATE TABLE IF NOT EXISTS at the same moment
    # (10 of 45 openings failed so before a refused one was opened again)
    sqlalchemy = pytest.importorskip("sqlalchemy")
    with postgres_server() as url:
        admin = sqlalchemy.create_engine(url, isolation_level="AUTOCOMMIT")
        for round_ in range(RACE_ROUNDS):
            with admin.connect() as connection:
                connection.execute(sqlalchemy.text(f"CREATE DATABASE race{round_}"))
            fresh = url.rsplit("/", 1)[0] + f"/race{round_}"
            start = time.time() + 2.0  # all have imported Optuna by then
            racers = [subprocess.Popen([sys.executable, "-c", OPEN_AT_ONCE, str(start), fresh],
                                       stderr=subprocess.PIPE, text=True)
                      for _ in range(RACERS)]
            for racer in racers:
                _, err = racer.communicate(timeout=WORKER_TIMEOUT_S)
                assert racer.returncode == 0, err
        admin.dispose()


def _rows(reports):
    return [{k: v for k, v in r.items() if k not in batch.TIMING_FIELDS} for r in reports]


def test_a_batch_on_a_dask_cluster_gives_the_rows_of_one_process(tmp_path):
    files = _maze_files(tmp_path, range(7, 13))
    local = batch.run_batch(files, jobs=1, seed=1)
    with dask_cluster(workers=2) as (address, workers):
        seen = []
        remote = batch.run_batch(files, seed=1, scheduler=address, progress=seen.append)
        assert _rows(remote) == _rows(local)
        assert sorted(r["file"] for r in seen) == sorted(map(str, files))
        # a worker killed mid-batch costs no row: its missions run on the other
        killed = []

        def kill_one(report):
            if not killed:
                os.kill(workers[0].pid, signal.SIGKILL)
                killed.append(report["file"])

        again = batch.run_batch(files, seed=1, scheduler=address, progress=kill_one)
        assert killed and _rows(again) == _rows(local)


def test_batch_on_a_cluster_from_the_command_line(tmp_path):
    files = _maze_files(tmp_path, (7, 8, 9))
    with dask_cluster(workers=2) as (address, _):
        result = subprocess.run(
            [sys.executable, "-m", "mousesim", "batch", *map(str, files), "--scheduler", address,
             "--json", str(tmp_path / "cluster.json"), "--csv", str(tmp_path / "cluster.csv")],
            capture_output=True, text=True, timeout=WORKER_TIMEOUT_S, check=False)
    assert result.returncode == 0, result.stderr
    assert "success  100.0%" in result.stdout and "runs  3" in result.stdout
    runs = json.loads((tmp_path / "cluster.json").read_text())["runs"]
    assert [r["file"] for r in runs] == list(map(str, files))  # the order of the files
    # a scheduler that does not answer: one line, exit 2
    result = subprocess.run(
        [sys.executable, "-m", "mousesim", "batch", str(files[0]), "--scheduler",
         address], capture_output=True, text=True, timeout=WORKER_TIMEOUT_S, check=False)
    assert result.returncode == 2
    assert result.stderr.startswith(f"mousesim: error: --scheduler {address}: cannot connect")
    assert "Traceback" not in result.stderr


def test_tune_workers_on_a_dask_cluster_share_the_study(tmp_path, capsys):
    from mousesim import cli

    files = _maze_files(tmp_path, (7,))
    journal, out = tmp_path / "s.journal", tmp_path / "best.toml"
    with dask_cluster(workers=2) as (address, _):
        status = cli.main(["tune", "--mazes", str(files[0]), "--trials", "5", "--jobs", "2",
                           "--scheduler", address, "--journal", str(journal), "--out", str(out)])
    assert status == 0, capsys.readouterr().err
    study = optuna.load_study(study_name="mousesim",
                              storage=tune.storage_for(str(journal), journal))
    assert _finished(study) >= 5 and out.exists()
    # the cluster's two workers ran trials at the same time, each drawing its own
    spans = [(t.datetime_start, t.datetime_complete) for t in study.trials]
    assert any(a[0] < b[1] and b[0] < a[1] for i, a in enumerate(spans) for b in spans[i + 1:])
    drawn = [tuple(sorted(t.params.items())) for t in study.trials]
    assert len(set(drawn)) == len(drawn)
