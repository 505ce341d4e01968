"""End-to-end missions in the physics, small enough for CI, and the run command."""

import dataclasses
import json
import math
import subprocess
import sys

import pytest

from controllers.config import FirmwareConfig, HalfSizeFirmware
from controllers.firmware import MouseFirmware
from mousesim import mazegen
from mousesim.config import ConfigError
from mousesim.report import format_summary
from mousesim.runner import (
    Mission,
    MissionConfig,
    RunConfig,
    load_config,
    wall_map_errors,
)
from mousesim.sim import Simulator

SMALL = mazegen.generate(7, 5, 5)


@pytest.fixture(scope="module")
def small_report():
    return Mission(SMALL, seed=1).run()


def test_small_mission_succeeds_with_a_shortest_speedrun(small_report):
    report = small_report
    assert report["success"], report["failure"]
    assert report["failure"] is None and report["phase"] == "done"
    assert report["touches"] == 0 and report["wall_map_errors"] == 0
    path = report["speedrun"]["path"]
    assert len(path) - 1 == SMALL.shortest_path_length()
    assert tuple(path[0]) == SMALL.start and tuple(path[-1]) in SMALL.goals
    # consecutive cells of the true path are neighbours in the true maze
    for a, b in zip(path, path[1:]):
        assert tuple(b) in SMALL.neighbours(tuple(a))
    assert report["speedrun"]["reached_goal"]
    assert 0.2 < report["speedrun"]["max_speed_mps"] < 1.6
    # from the start cell's centre to the goal's edge: half a cell short of the path's
    # cells, less what the smooth turns cut off their corners
    moves = len(path) - 1
    assert 0.85 * (moves - 0.5) * 0.18 < report["speedrun"]["distance_m"] < (moves - 0.5) * 0.18
    explore = report["explore"]
    assert explore["steps"] >= 2 * SMALL.shortest_path_length()  # there and back at least
    # every cell move is at least a cell of distance, give or take the turns' slack
    assert explore["distance_m"] > 0.8 * 0.18 * explore["steps"]
    assert report["sim_time_s"] > explore["sim_time_s"] + report["speedrun"]["sim_time_s"]
    assert report["physics_steps"] == round(report["sim_time_s"] / 0.001)


def test_report_fields(small_report):
    for field in ("maze", "size", "strategy", "seed", "success", "failure", "speedrun_only",
                  "touches", "explore",
                  "speedrun", "wall_map_errors", "sim_time_s", "wall_time_s",
                  "real_time_factor", "physics_steps", "motors"):
        assert field in small_report
    assert set(small_report["explore"]) == {"sim_time_s", "steps", "cells_visited", "distance_m"}
    assert small_report["proof_given_up"] is False
    assert set(small_report["speedrun"]) == {"sim_time_s", "path", "reached_goal",
                                             "distance_m", "max_speed_mps", "moves",
                                             "lower_bound_s"}


def test_the_speedrun_is_set_beside_its_lower_bound(small_report):
    """The path's moves as counted from its cells, and a lower bound below the run's
    time, above what the path takes at the top speed from end to end."""
    speedrun = small_report["speedrun"]
    path = [tuple(c) for c in speedrun["path"]]
    turns = sum((b[0] - a[0], b[1] - a[1]) != (c[0] - b[0], c[1] - b[1])
                for a, b, c in zip(path, path[1:], path[2:]))
    moves = speedrun["moves"]
    assert moves["right_turns"] + moves["left_turns"] == turns
    assert moves["straights"] == turns + 1 and moves["diagonals"] == 0
    top = Simulator(SMALL).point_mass().top_speed_mps
    assert (len(path) - 1.5) * 0.18 * (math.pi / 4) / top < speedrun["lower_bound_s"]
    assert speedrun["lower_bound_s"] < speedrun["sim_time_s"]
    assert "the speedrun took" in format_summary(small_report)


def test_a_speedrun_alone_races_the_remembered_walls(small_report):
    """[run] speedrun_only: no search; the operator's SW41 after its delay, the race
    along a shortest path above its lower bound, with the motors' balance not yet
    measured (a mouse's first run)."""
    config = MissionConfig(run=RunConfig(speedrun_only=True))
    report = Mission(SMALL, config, seed=1).run()
    assert report["success"], report["failure"]
    assert report["speedrun_only"] and not small_report["speedrun_only"]
    assert report["explore"] == {"sim_time_s": 0.0, "steps": 0, "cells_visited": 1,
                                 "distance_m": 0.0}
    speedrun = report["speedrun"]
    assert len(speedrun["path"]) - 1 == SMALL.shortest_path_length()
    assert speedrun["lower_bound_s"] < speedrun["sim_time_s"]
    assert report["motors"]["measured_gains"] == [1.0, 1.0]
    # before the race only the operator's wait; after it, the stop in the goal cell
    before_and_after = report["sim_time_s"] - speedrun["sim_time_s"]
    assert RunConfig().button_delay_s < before_and_after < RunConfig().button_delay_s + 1.0
    assert "skipped" in format_summary(report)


def test_same_seed_same_run():
    maze = mazegen.generate(8, 5, 5)
    a = Mission(maze, MissionConfig(run=RunConfig(time_limit_s=20)), seed=3).run()
    b = Mission(maze, MissionConfig(run=RunConfig(time_limit_s=20)), seed=3).run()
    for key in ("wall_time_s", "real_time_factor"):
        a.pop(key), b.pop(key)
    assert a == b


def test_time_limit_stops_the_run_and_says_where():
    report = Mission(SMALL, MissionConfig(run=RunConfig(time_limit_s=3)), seed=1).run()
    assert not report["success"]
    assert report["failure"] == "time limit of 3 s reached during the explore"
    assert report["sim_time_s"] == pytest.approx(3.0, abs=0.003)


def test_wall_map_errors_counts_each_wrong_wall_once():
    maze = mazegen.generate(1, 5, 5)
    belief = ([list(r) for r in maze.horizontal], [list(c) for c in maze.vertical])
    assert wall_map_errors(belief, maze, {(1, 1), (1, 2)}) == 0
    belief[0][2][1] = not maze.horizontal[2][1]  # the wall between (1, 1) and (1, 2)
    assert wall_map_errors(belief, maze, {(1, 1), (1, 2)}) == 1
    belief[0][2][1] = None
    assert wall_map_errors(belief, maze, {(1, 1)}) == 0


def test_config_file_changes_the_run(tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text("[firmware]\nbase_pwm = 110\n[run]\ntime_limit_s = 1.5\n")
    config = load_config(path, "ideal")
    assert config.firmware.base_pwm == 110 and config.run.time_limit_s == 1.5
    # in the first straight, before the first decision: the faster search covers more
    slow = Mission(SMALL, MissionConfig(run=RunConfig(time_limit_s=1.5)), seed=1).run()
    fast = Mission(SMALL, config, seed=1).run()
    assert fast["explore"]["distance_m"] > slow["explore"]["distance_m"]


def test_the_half_size_mouse_has_its_own_speeds(tmp_path):
    path = tmp_path / "both.toml"
    path.write_text("[firmware]\nbase_pwm = 60\nwall_kp = 700.0\n[halfsize]\nbase_pwm = 90\n")
    config = load_config(path)
    classic, half = config.firmware_for("classic"), config.firmware_for("halfsize")
    assert (classic.base_pwm, half.base_pwm) == (60, 90)
    assert half.wall_kp == classic.wall_kp == 700.0  # [firmware] sets the rest for both
    assert half.turn_pwm == HalfSizeFirmware().turn_pwm != FirmwareConfig().turn_pwm
    both = config.with_firmware(turn_pwm=50, strategy="revised")
    assert both.firmware_for("halfsize").turn_pwm == both.firmware_for("classic").turn_pwm == 50
    assert both.firmware_for("halfsize").strategy == "revised"
    half_maze = mazegen.generate(2, 17, 17)  # above 16x16: a half-size maze
    mission = Mission(half_maze, config, seed=0)
    assert mission.sim.scale.name == "halfsize" and mission.firmware.config.base_pwm == 90


def test_each_mouse_has_its_own_speedrun_turns(tmp_path):
    """``speedrun_turn_lateral_mps2`` of [firmware] is the classic mouse's; the
    half-size mouse's turns are half the size and take [halfsize]'s (unset: the
    search's turn speed). A value out of range names its file and line."""
    path = tmp_path / "turns.toml"
    path.write_text("[firmware]\nspeedrun_turn_lateral_mps2 = 5.0\n")
    config = load_config(path)
    assert config.firmware_for("classic").speedrun_turn_lateral_mps2 == 5.0
    assert config.firmware_for("halfsize").speedrun_turn_lateral_mps2 is None
    path.write_text("[firmware]\nspeedrun_turn_lateral_mps2 = 5.0\n"
                    "[halfsize]\nspeedrun_turn_lateral_mps2 = 2.5\n")
    assert load_config(path).firmware_for("halfsize").speedrun_turn_lateral_mps2 == 2.5
    path.write_text("[firmware]\nbase_pwm = 70\n[halfsize]\nspeedrun_turn_lateral_mps2 = -1.0\n")
    with pytest.raises(ConfigError, match=r"turns.toml: line 4: .*speedrun_turn_lateral_mps2"):
        load_config(path)


def cli(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "mousesim", *map(str, args)],
                          capture_output=True, text=True, timeout=600, check=False, **kwargs)


def test_run_command_exit_status_json_and_summary(tmp_path, shared_mazes):
    out = tmp_path / "report.json"
    result = cli("run", "--seed", 7, "--size", "5x5", "--json", out)
    assert result.returncode == 0, result.stderr
    report = json.loads(out.read_text())
    assert report["success"] and report["size"] == [5, 5]
    assert "SUCCESS" in result.stdout and "speedrun" in result.stdout
    assert "seed 7, world contest" in result.stdout  # the default world, named


def test_run_and_batch_race_alone_with_speedrun_only(tmp_path):
    """``--speedrun-only``: the search skipped, said so in the summary; the speedrun of
    ``run`` and ``batch`` the same mission, bit for bit."""
    out = tmp_path / "report.json"
    result = cli("run", "--seed", 7, "--size", "5x5", "--speedrun-only", "--json", out)
    assert result.returncode == 0, result.stderr
    report = json.loads(out.read_text())
    assert report["speedrun_only"] and report["explore"]["steps"] == 0
    assert "skipped: the walls remembered" in result.stdout
    maze = tmp_path / "mazes" / "m.txt"
    maze.parent.mkdir()
    assert cli("maze", "generate", "--seed", 7, "--size", "5x5", "-o", maze).returncode == 0
    result = cli("batch", maze.parent, "--seed", 7, "--speedrun-only", "--json",
                 tmp_path / "b.json")
    assert result.returncode == 0, result.stderr
    (run,) = json.loads((tmp_path / "b.json").read_text())["runs"]
    assert run["speedrun_only"] and run["speedrun"] == report["speedrun"]


def test_unsolvable_maze_fails_cleanly_inside_the_limit(tmp_path, shared_mazes):
    out = tmp_path / "report.json"
    result = cli("run", "--maze", shared_mazes / "classic" / "001.txt", "--json", out)
    assert result.returncode == 1
    report = json.loads(out.read_text())
    assert report["failure"].startswith("firmware: NO PATH")
    assert report["sim_time_s"] < 600
    assert "Traceback" not in result.stderr


def test_run_command_bad_input(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[firmware]\nbase_pwm = 999\n")
    result = cli("run", "--seed", 1, "--size", "5x5", "--config", bad, "--json",
                 tmp_path / "r.json")
    assert result.returncode == 2 and "bad.toml" in result.stderr and "base_pwm" in result.stderr
    assert "Traceback" not in result.stderr and not (tmp_path / "r.json").exists()
    result = cli("run", "--seed", 1, "--strategy", "random")
    assert result.returncode == 2 and "valid: as-raced, revised, proven" in result.stderr
    result = cli("run", "--maze", "no-such-maze")
    assert result.returncode == 2 and "no bundled maze of that name" in result.stderr


def test_run_with_no_maze_runs_the_bundled_default(tmp_path):
    out = tmp_path / "r.json"
    result = cli("run", "--time-limit", 2, "--json", out)
    assert "the bundled AAMC15Maze" in result.stdout
    report = json.loads(out.read_text())
    assert report["maze"] == "AAMC15Maze" and report["sim_time_s"] == pytest.approx(2.0)


def test_a_firmware_exception_is_a_failed_run_not_a_traceback(monkeypatch):
    def broken(self, readings):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(MouseFirmware, "loop", broken)
    report = Mission(mazegen.generate(3, 5, 5), seed=0).run()
    assert not report["success"]
    assert report["failure"] == "firmware error: ZeroDivisionError: division by zero"


def test_spawn_without_a_display_is_refused_before_the_run(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    result = cli("run", "--seed", 1, "--size", "5x5", "--spawn", "--json", tmp_path / "r.json")
    assert result.returncode == 2 and "--spawn needs a display" in result.stderr
    assert result.stderr.count("\n") == 1 and not (tmp_path / "r.json").exists()


def test_spawn_without_a_display_still_writes_the_recording_asked_for(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rrd = tmp_path / "r.rrd"
    result = cli("run", "--seed", 1, "--size", "5x5", "--spawn", "--rrd", rrd,
                 "--time-limit", 3)
    assert "no live viewer: --spawn needs a display" in result.stderr
    assert result.stderr.count("\n") == 1, result.stderr  # one line, no traceback
    assert rrd.stat().st_size > 0


def test_the_report_gives_the_motors_and_the_gains_the_firmware_measured(tmp_path):
    """Motors 6% apart: the firmware's gains put the left motor faster, by more than the
    factors alone (the dead band's share of each duty shrinks with the factor) and
    by less than the whole duty above the dead band would; matched motors near one."""
    path = tmp_path / "mismatch.toml"
    path.write_text("[sim]\nmotor_factors = [1.06, 0.94]\n[run]\ntime_limit_s = 30\n")
    report = Mission(SMALL, load_config(path, "ideal"), seed=1).run()
    motors = report["motors"]
    assert motors["drive_factors"] == [1.06, 0.94]
    left, right = motors["measured_gains"]
    assert left + right == pytest.approx(2.0, abs=1e-3)
    base, dead_band = FirmwareConfig().base_pwm, FirmwareConfig().min_pwm
    widest = (1.06 * base - dead_band) / (0.94 * base - dead_band)
    assert 1.06 / 0.94 < left / right < widest * 1.02
    assert "drive factors 1.060 / 0.940" in format_summary(report)
    off = tmp_path / "off.toml"
    off.write_text(path.read_text() + "[firmware]\nlearn_motor_balance = false\n")
    assert Mission(SMALL, load_config(off), seed=1).run()["motors"]["measured_gains"] == [1, 1]


@pytest.mark.parametrize("seed, start_offset_m", [(0, 0.025), (1, -0.025)])
def test_through_open_cells_the_posts_bring_the_mouse_back_towards_its_line(
        seed, start_offset_m):
    """A 3x8 floor with boundary walls only, the mouse put 25 mm off the middle column's
    centre line (as a turn's error can leave it, a post 17 mm from its side): the side
    walls a cell away are out of the wall PID's reach, and only the lone posts the side
    parts pass can show the offset. A post reads long (its edges, what lies beyond it),
    so it only ever says the mouse is at least so far off: seven cells north the mouse
    is within 16 mm of the line (without the posts it held its 25 mm)."""
    import mujoco
    from helpers import open_maze

    maze = open_maze(3, 8)
    maze = type(maze).from_cell_walls(3, 8, maze.has_wall, start=(1, 0), goals=((1, 7),))
    mission = Mission(maze, load_config(None, "contest"), seed=seed)
    sim = mission.sim
    cell = sim.scale.cell
    sim.data.qpos[0] += start_offset_m
    mujoco.mj_forward(sim.model, sim.data)
    sim._update_tof(force=True)
    offsets = {}

    class Track:
        def start(self, sim, telemetry): pass

        def step(self, sim, telemetry, readings, command):
            x, y = sim.position()
            row = math.floor(y / cell - 0.5)
            if row >= 1 and row not in offsets:
                offsets[row] = x - 1.5 * cell

        def finish(self, report): pass

    mission.observer = Track()
    mission.config = dataclasses.replace(mission.config, run=RunConfig(time_limit_s=4.0))
    mission.run()
    assert abs(offsets[1]) > 0.015  # still well off at the first cell centre past the start's
    assert abs(offsets[6]) < 0.016, offsets


def test_the_search_speed_through_known_runs_is_read_and_checked(tmp_path):
    """``search_known_speed_mps``: [firmware]'s for the classic mouse, [halfsize]'s for
    its own; a speed no faster than the search's leaves the search as it is, and a
    value out of range names its file and line."""
    path = tmp_path / "known.toml"
    path.write_text("[firmware]\nsearch_known_speed_mps = 1.0\n")
    config = load_config(path)
    classic = config.firmware_for("classic")
    assert classic.known_run_pwm() == classic.pwm_for_speed(1.0) > classic.base_pwm
    assert config.firmware_for("halfsize").known_run_pwm() is None
    path.write_text("[firmware]\nsearch_known_speed_mps = 0.05\n")
    assert load_config(path).firmware_for("classic").known_run_pwm() is None
    path.write_text("[firmware]\nbase_pwm = 70\nsearch_known_speed_mps = 0.0\n")
    with pytest.raises(ConfigError, match=r"known.toml: line 3: .*search_known_speed_mps"):
        load_config(path)
