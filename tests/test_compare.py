"""Two recordings as one (``mousesim compare``): read back, each run's entities under
its label, the series renamed and the second run's lighter, the reports side by side."""

import subprocess
import sys
from pathlib import Path

import pytest

from mousesim import mazegen
from mousesim.runner import Mission, MissionConfig, RunConfig
from viz.compare import _lighten
from viz.recorder import Recorder, read_back

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """The same maze, two seeds of the world: two runs that differ."""
    folder = tmp_path_factory.mktemp("compare")
    maze = mazegen.generate(7, 5, 5)
    config = MissionConfig(run=RunConfig(time_limit_s=8))
    reports = []
    for seed in (1, 2):
        path = folder / f"seed{seed}.rrd"
        reports.append(Mission(maze, config, seed=seed, observer=Recorder(path)).run())
    return folder, reports


def mousesim(*args):
    return subprocess.run([sys.executable, "-m", "mousesim", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)


def test_compare_keeps_both_runs_under_their_labels(two_runs):
    folder, reports = two_runs
    out = folder / "both.rrd"
    done = mousesim("compare", folder / "seed1.rrd", folder / "seed2.rrd", "-o", out)
    assert done.returncode == 0, done.stderr
    back = read_back(out)
    archetypes = back["archetypes"]
    for label in ("seed1", "seed2"):
        assert "rerun.archetypes.Scalars" in archetypes[f"/{label}/firmware/pose_error"]
        assert "rerun.archetypes.LineStrips2D" in archetypes[f"/{label}/map/believed_walls"]
    assert back["last_sim_time_s"] == pytest.approx(max(r["sim_time_s"] for r in reports),
                                                    abs=1e-6)
    # the reports side by side: a row each, a column per run
    explore = next(line for line in done.stdout.splitlines() if line.strip().startswith(
        "explore (cell moves)")).split()
    assert explore[-2:] == [str(r["explore"]["steps"]) for r in reports]


def test_the_series_are_named_for_their_run_and_the_second_is_lighter(two_runs):
    from rerun.chunk import RrdReader

    folder, _ = two_runs
    out = folder / "labelled.rrd"
    done = mousesim("compare", folder / "seed1.rrd", folder / "seed2.rrd", "-o", out,
                    "--labels", "default,tuned")
    assert done.returncode == 0, done.stderr
    names, colors = {}, {}
    for chunk in RrdReader(str(out)).stream().to_chunks():
        if chunk.entity_path.endswith("/mouse/motors/pwm") and chunk.is_static:
            batch = chunk.to_record_batch()
            if "SeriesLines:names" in batch.schema.names:
                names.setdefault(chunk.entity_path, []).append(
                    batch.column("SeriesLines:names").to_pylist()[-1])
                colors.setdefault(chunk.entity_path, []).append(
                    batch.column("SeriesLines:colors").to_pylist()[-1])
    # the last static write wins: the run's label first, B's colours lighter than A's
    assert names["/default/mouse/motors/pwm"][-1] == ["default: left (PWM)",
                                                      "default: right (PWM)"]
    assert names["/tuned/mouse/motors/pwm"][-1] == ["tuned: left (PWM)", "tuned: right (PWM)"]
    first, second = colors["/default/mouse/motors/pwm"][-1], colors["/tuned/mouse/motors/pwm"][-1]
    for a, b in zip(first, second):
        assert sum(_lighten(b, 0)) > sum(_lighten(a, 0))


def test_lighten_moves_a_colour_towards_white():
    assert _lighten(0x000000FF, 0.5) == [128, 128, 128]
    assert _lighten(0xFF8040FF, 0.0) == [255, 128, 64]
    assert _lighten(0x204060FF, 1.0) == [255, 255, 255]


def test_compare_refuses_bad_input_in_one_line(two_runs, tmp_path):
    folder, _ = two_runs
    not_rrd = tmp_path / "notes.rrd"
    not_rrd.write_text("not a recording\n")
    out = tmp_path / "out.rrd"
    done = mousesim("compare", folder / "seed1.rrd", not_rrd, "-o", out)
    assert done.returncode == 2 and "notes.rrd" in done.stderr and "Traceback" not in done.stderr
    assert not out.exists() and not list(tmp_path.glob(".out.rrd.*"))  # nothing half-written
    done = mousesim("compare", folder / "seed1.rrd", folder / "seed2.rrd")
    assert done.returncode == 2 and "-o FILE.rrd" in done.stderr
    done = mousesim("compare", folder / "seed1.rrd", folder / "seed2.rrd", "-o",
                    folder / "seed1.rrd")
    assert done.returncode == 2 and "overwrite an input" in done.stderr
