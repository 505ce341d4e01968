"""Ctrl-C, SIGTERM and SIGHUP end a run cleanly: the documented exit status, a report
that loads and a recording that verifies, at any point of the run."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import default_signals, worker_processes

from mousesim import mazegen
from mousesim.maze import save

ROOT = Path(__file__).resolve().parents[1]
RERUN = Path(sys.executable).with_name("rerun")
STARTUP_WAIT_S = 120.0


def _start(tmp_path, *args, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "mousesim", *map(str, args)], cwd=ROOT,
                            preexec_fn=default_signals,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def _run(tmp_path) -> subprocess.Popen:
    """A long mission (a bundled 32x32 contest maze) with a report and a recording."""
    return _start(tmp_path, "run", "--maze", "japan2019hef", "--json", tmp_path / "run.json",
                  "--rrd", tmp_path / "run.rrd")


def _wait_for_recording(tmp_path) -> None:
    """Until the run has begun: the recording is being written beside its name."""
    deadline = time.time() + STARTUP_WAIT_S
    while time.time() < deadline and not list(tmp_path.glob(".run.rrd.*.tmp")):
        time.sleep(0.1)


def _check_outputs(tmp_path) -> dict:
    report = json.loads((tmp_path / "run.json").read_text())
    assert report["failure"].startswith("interrupted during the")
    assert not list(tmp_path.glob(".*.tmp")), "a temporary file was left behind"
    if RERUN.exists():
        verify = subprocess.run([str(RERUN), "rrd", "verify", str(tmp_path / "run.rrd")],
                                capture_output=True, text=True, timeout=120)
        assert verify.returncode == 0, verify.stderr
    from viz.recorder import read_back

    recording = read_back(tmp_path / "run.rrd")
    assert "/mission/report" in recording["archetypes"]
    assert recording["last_sim_time_s"] == pytest.approx(report["sim_time_s"], abs=1e-6)
    return report


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143),
                                            (signal.SIGHUP, 129)])
def test_a_stop_signal_mid_run_writes_the_report_and_a_complete_recording(
        tmp_path, signum, status):
    proc = _run(tmp_path)
    _wait_for_recording(tmp_path)
    time.sleep(2.0)  # into the exploration
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1] == "mousesim: interrupted"
    assert _check_outputs(tmp_path)["sim_time_s"] > 1.0


@pytest.mark.parametrize("delay_s", [0.15, 0.4])
def test_ctrl_c_during_the_imports_or_the_setup_still_writes_both_files(tmp_path, delay_s):
    proc = _run(tmp_path)
    time.sleep(delay_s)  # Python is importing mujoco or building the world
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    if (tmp_path / "run.json").exists():  # the command line had started
        assert _check_outputs(tmp_path)["sim_time_s"] < 5.0


def test_a_second_ctrl_c_does_not_cut_the_writing_short(tmp_path):
    proc = _run(tmp_path)
    _wait_for_recording(tmp_path)
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    for _ in range(4):  # an impatient user
        time.sleep(0.03)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    _check_outputs(tmp_path)


BATCH_MAZES = 10


def _maze_folder(tmp_path, count=BATCH_MAZES) -> Path:
    folder = tmp_path / "mazes"
    folder.mkdir()
    for seed in range(count):
        save(mazegen.generate(seed, 16, 16), folder / f"g{seed}.txt")
    return folder


def test_a_batch_whose_worker_is_killed_stops_with_the_runs_it_finished(tmp_path):
    """One of two workers killed (as the kernel's out-of-memory killer would): the
    pool would start another and wait for ever for the lost mission's report. The
    batch stops, says why, and writes the runs that finished."""
    folder = _maze_folder(tmp_path)
    out = tmp_path / "batch.json"
    proc = _start(tmp_path, "batch", folder, "--jobs", 2, "--json", out)
    deadline = time.time() + STARTUP_WAIT_S
    while time.time() < deadline and len(worker_processes(proc.pid)) < 2:
        time.sleep(0.1)
    time.sleep(3.0)  # the workers are some missions in
    os.kill(worker_processes(proc.pid)[0], signal.SIGKILL)
    killed = time.time()
    _, stderr = proc.communicate(timeout=120)
    assert time.time() - killed < 10.0
    assert proc.returncode == 1, stderr
    assert "Traceback" not in stderr
    assert "a worker process ended by signal 9" in stderr, stderr
    assert f"of {BATCH_MAZES} mazes run" in stderr
    written = json.loads(out.read_text())
    assert written["summary"]["runs"] == len(written["runs"]) < BATCH_MAZES


@pytest.mark.parametrize("signum, status, to_group", [
    (signal.SIGINT, 130, False), (signal.SIGINT, 130, True), (signal.SIGTERM, 143, False),
    (signal.SIGTERM, 143, True), (signal.SIGHUP, 129, False)])
def test_an_interrupted_batch_ends_at_once_with_the_runs_it_finished(
        tmp_path, signum, status, to_group):
    folder = _maze_folder(tmp_path)
    out = tmp_path / "batch.json"
    proc = _start(tmp_path, "batch", folder, "--jobs", 2, "--json", out,
                  start_new_session=to_group)
    time.sleep(3.0)  # the workers are some missions in
    stopped = time.time()
    if to_group:  # Ctrl-C in a terminal, or a batch system, reaches parent and workers
        os.killpg(proc.pid, signum)
    else:
        proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=60)
    assert time.time() - stopped < 10.0
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr
    assert "interrupted:" in stderr and f"of {BATCH_MAZES} mazes run" in stderr
    written = json.loads(out.read_text())
    assert written["summary"]["runs"] == len(written["runs"]) < BATCH_MAZES
    assert "None" not in stdout


def _sleep_in_child() -> None:
    time.sleep(30.0)


def test_a_child_forked_before_setting_its_handlers_exits_quietly_on_sigterm(capfd):
    """A process forked from a command whose stop signals are live (the pool starting a
    worker in place of one that died, as the batch ends the pool) inherits the
    command's handler: it exits with 143 and no traceback, not as the command would."""
    import multiprocessing

    from mousesim import signals

    previous = {s: signal.getsignal(s) for s in signals.STOP_SIGNALS}
    try:
        signals.install()
        signals.go_live()
        child = multiprocessing.get_context("fork").Process(target=_sleep_in_child)
        child.start()
        time.sleep(0.5)
        os.kill(child.pid, signal.SIGTERM)
        child.join(10.0)
    finally:
        signals.install()  # the module's state as before the test; then the handlers
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    assert child.exitcode == 128 + signal.SIGTERM
    assert "Traceback" not in capfd.readouterr().err
