"""mms programs on the physical mouse: the protocol, the moves, the stats, the process."""

import json
import math
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import AAMC15
from helpers import default_signals

from mousesim import maze as mazes
from mousesim import mazegen
from mousesim.maze import EAST, NORTH, SOUTH, WEST, Maze
from mousesim.mms import MmsSession, Mouse, MouseCrashedError, run_algorithm, run_program
from mousesim.mms.stats import MmsStats

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = Path(__file__).resolve().parent / "mms_programs"
CELL = 0.18


def corridor(length: int = 4) -> Maze:
    """A 1-wide corridor north from the start, the goal at its end."""
    def walls(c, d):
        return not ((d == NORTH and c[1] < length - 1) or (d == SOUTH and c[1] > 0))
    return Maze.from_cell_walls(1, length, walls, start=(0, 0), goals=((0, length - 1),),
                                name="corridor")


def l_maze() -> Maze:
    """North two cells from the start, then east two cells to the goal."""
    open_ = {((0, 0), NORTH), ((0, 1), SOUTH), ((0, 1), NORTH), ((0, 2), SOUTH),
             ((0, 2), EAST), ((1, 2), WEST), ((1, 2), EAST), ((2, 2), WEST)}
    return Maze.from_cell_walls(3, 3, lambda c, d: (c, d) not in open_, start=(0, 0),
                                goals=((2, 2),), name="L")


def yaw_deg(session) -> float:
    return math.degrees(session.sim.truth().yaw)


@pytest.mark.parametrize("walls", ["sensed", "truth"])
def test_every_command_gets_the_response_mms_gives(walls):
    s = MmsSession(l_maze(), walls=walls)
    assert s.execute("mazeWidth") == "3" and s.execute("mazeHeight") == "3"
    # the start cell: walled west, east and south, open north
    assert [s.execute(q) for q in ("wallFront", "wallLeft", "wallRight", "wallBack")] == [
        "false", "true", "true", "true"]
    assert s.execute("wallFront 2") == "false"  # the next cell's north: open too
    # the one after, the corner: the maze file knows it; the front sensor places walls
    # only up to the far wall of the next cell
    assert s.execute("wallFront 4") == ("true" if walls == "truth" else "false")
    assert s.execute("moveForward 0") == "crash"  # N < 1
    assert s.execute("moveForwardHalf") == "ack"
    assert s.execute("moveForwardHalf 1") == "ack"
    assert s.driver.position == (1, 3)  # one cell north, in half-cells
    for command, yaw in (("turnRight", 0), ("turnLeft90", 90), ("turnRight45", 45),
                         ("turnLeft45", 90), ("turnRight90", 0), ("turnLeft", 90)):
        assert s.execute(command) == "ack"
        assert abs((yaw_deg(s) - yaw + 180) % 360 - 180) < 3.0, command
    assert s.execute("moveForward") == "ack"
    assert s.execute("wallFront") == "true" and s.execute("wallRight") == "false"
    for command in ("setWall 0 0 n", "clearWall 0 0 N", "setColor 1 1 G", "clearColor 1 1",
                    "clearAllColor", "setText 2 2 hi there", "clearText 2 2", "clearAllText"):
        assert s.execute(command) is None, command
    assert s.execute("wasReset") == "false"
    assert s.execute("getStat total-distance") == "2"
    assert s.execute("getStat best-run-turns") == "-1"  # no run has reached the goal
    assert s.execute("getStat score") == "2000"
    assert s.execute("ackReset") == "ack"
    assert s.driver.position == (1, 1) and s.execute("wallBack") == "true"
    assert s.invalid == 0


def test_invalid_commands_are_ignored_and_counted():
    s = MmsSession(corridor())
    for line in ("fooBar", "moveForward x", "wallFront 1 2", "getStat speed", "",
                 "turnRight now", "setText x 1 hi", "wallLeft -1", "\x00\xff garbage"):
        assert s.execute(line) is None, line
    assert s.invalid == 9 and s.driver.position == (1, 1)
    # well-formed but outside the maze or not a colour: nothing drawn, as in mms
    for line in ("setWall 9 9 n", "setWall 0 0 x", "setColor 0 0 Z", "setColor -1 0 r"):
        assert s.execute(line) is None
    assert not s.drawing.walls and not s.drawing.colors
    s.execute("setWall 0 1 e")
    s.execute("setText 0 2 abcdefghijklmnop\ttab")
    assert s.drawing.walls == {(0, 1, EAST), (1, 1, WEST)}  # both sides, as mms draws it
    assert s.drawing.texts[(0, 2)] == "abcdefghij"  # ten characters at most


@pytest.mark.parametrize("walls", ["sensed", "truth"])
def test_a_move_into_a_wall_stops_short_and_crashes_without_a_touch(walls):
    s = MmsSession(corridor(3), walls=walls)
    assert s.execute("moveForward 5") == "crash"
    truth = s.sim.truth()
    assert truth.y == pytest.approx(2.5 * CELL, abs=0.01)  # the last cell before the wall
    assert s.sim.touches == 0 and s.crashes == 1
    assert s.driver.position == (1, 5)
    assert s.execute("moveForward") == "crash"  # the wall is right ahead: no move at all
    assert s.sim.truth().y == pytest.approx(truth.y, abs=0.003)


def test_a_straight_run_of_several_cells_is_one_run_at_speed():
    s = MmsSession(corridor(6), walls="sensed")
    assert s.execute("moveForward 5") == "ack"
    assert s.sim.truth().y == pytest.approx(5.5 * CELL, abs=0.005)
    assert s.max_speed > 0.3  # m/s: not five stops
    assert s.reached_goal


def test_stats_follow_mms_rules_against_an_independent_count():
    s = MmsSession(l_maze(), walls="truth")
    for line in ("moveForward 2", "turnRight", "moveForwardHalf", "moveForwardHalf 3",
                 "turnLeft", "turnRight"):
        s.execute(line)
    # by hand: distances 2 + 0.5 + 1.5 = 4 cells, effective 2 + 0.5 + 1.5 (none beyond 2);
    # three turns; the run from the start reached the goal (2, 2) with all of it
    stats = s.stats.as_dict()
    assert stats["total-distance"] == 4 and stats["total-turns"] == 3
    assert stats["total-effective-distance"] == 4.0
    assert stats["best-run-distance"] == 4 and stats["best-run-turns"] == 1
    assert stats["score"] == pytest.approx(1 + 4.0 + 0.1 * (3 + 4.0))
    assert s.reached_goal


def test_long_straights_count_half_beyond_two_cells_and_a_reset_costs_fifteen():
    stats = MmsStats()
    stats.start_run()
    stats.add_distance(5)  # 2 + 3 halves
    assert stats.total_effective_distance == 3.5
    stats.penalty = 15.0
    stats.end_unfinished_run()
    stats.start_run()
    assert stats.current_run_effective_distance == 15.0
    assert stats.stat("total-effective-distance") == "18.5"


def test_the_python_api_runs_an_algorithm_in_process():
    def north_then_crash(mouse: Mouse):
        assert mouse.maze_width() == 1 and not mouse.wall_front()
        mouse.move_forward(2)
        mouse.set_color(0, 2, "r")
        mouse.move_forward(5)  # into the end wall: MouseCrashedError

    report = run_algorithm(north_then_crash, corridor(4))
    assert report["reached_goal"] and report["crashes"] == 1 and report["touches"] == 0
    assert "crash" in report["ended"]
    assert report["stats"]["total-distance"] == 7


def test_the_crash_error_is_raised():
    with pytest.raises(MouseCrashedError):
        Mouse(MmsSession(corridor(2))).move_forward(3)


def test_a_python_program_drives_the_mouse_over_its_pipes():
    session = MmsSession(mazegen.generate(7, 5, 5), walls="sensed")
    report = run_program(session, [sys.executable, str(PROGRAMS / "left_wall.py"), "12"],
                         echo_stderr=False)
    assert report["ended"] == "the program exited" and report["exit_code"] == 0
    assert report["stats"]["total-distance"] == 12 and report["crashes"] == 0
    assert report["touches"] == 0 and report["sensed_wall_errors"] == 0


def test_a_c_program_drives_the_mouse_the_same_way(tmp_path):
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler on this machine")
    binary = tmp_path / "left_wall"
    subprocess.run([compiler, "-O1", "-o", str(binary), str(PROGRAMS / "left_wall.c")],
                   check=True)
    maze = mazegen.generate(7, 5, 5)
    in_c = run_program(MmsSession(maze), [str(binary), "12"], echo_stderr=False)
    in_python = run_program(MmsSession(maze), [sys.executable, str(PROGRAMS / "left_wall.py"),
                                               "12"], echo_stderr=False)
    assert in_c["exit_code"] == 0 and in_c["stats"] == in_python["stats"]
    assert in_c["sim_time_s"] == in_python["sim_time_s"]  # the same moves, bit for bit


def test_the_floodfill_example_reaches_the_centre_of_a_contest_maze():
    maze = mazes.load(AAMC15)
    report = run_program(MmsSession(maze, walls="sensed"),
                         [sys.executable, str(ROOT / "examples" / "mms_floodfill.py")],
                         echo_stderr=False)
    assert report["success"] and report["reached_goal"]
    assert report["touches"] == 0 and report["crashes"] == 0
    assert report["sensed_wall_errors"] == 0
    # it went one cell at a time: as many moveForward commands as cells
    assert report["stats"]["total-distance"] >= maze.shortest_path_length()


def program(tmp_path, source: str) -> list[str]:
    path = tmp_path / "program.py"
    path.write_text(source)
    return [sys.executable, str(path)]


def test_a_program_that_exits_at_once_or_writes_garbage(tmp_path):
    report = run_program(MmsSession(corridor()), program(tmp_path, "import sys; sys.exit(3)"),
                         echo_stderr=False)
    assert report["ended"] == "the program exited" and report["exit_code"] == 3
    assert not report["success"] and report["commands"] == 0
    garbage = "import sys\nfor i in range(50): sys.stdout.write('\\x07~' * 10 + str(i) + '\\n')\n"
    report = run_program(MmsSession(corridor()), program(tmp_path, garbage), echo_stderr=False)
    assert report["invalid_commands"] == 50 and report["ended"] == "the program exited"


def test_a_program_that_floods_or_hangs_is_stopped(tmp_path):
    flood = "while True: print('wallFront', flush=True)\n"
    report = run_program(MmsSession(corridor()), program(tmp_path, flood), echo_stderr=False,
                         max_commands=500)
    assert "more than 500 commands" in report["ended"]
    hang = "import time\nprint('wallFront', flush=True)\ntime.sleep(60)\n"
    start = time.perf_counter()
    report = run_program(MmsSession(corridor()), program(tmp_path, hang), echo_stderr=False,
                         watchdog_s=1.0)
    assert "sent nothing for 1 s" in report["ended"]
    assert time.perf_counter() - start < 10  # stopped, not waited for
    deaf = "import time\nfor _ in range(30000): print('wallFront', flush=True)\ntime.sleep(60)\n"
    start = time.perf_counter()
    report = run_program(MmsSession(corridor()), program(tmp_path, deaf), echo_stderr=False)
    assert "does not read its responses" in report["ended"]
    assert time.perf_counter() - start < 20
    long_line = "print('x' * 100000, flush=True)\nprint('mazeWidth', flush=True)\n"
    report = run_program(MmsSession(corridor()), program(tmp_path, long_line), echo_stderr=False)
    assert report["commands"] >= 2 and report["ended"] == "the program exited"


def test_the_command_line(tmp_path):
    maze = tmp_path / "corridor.txt"
    maze.write_text(mazes.format_text(corridor(3)))
    out = tmp_path / "run.json"
    rrd = tmp_path / "run.rrd"
    script = program(tmp_path, "import sys\nprint('moveForward 2', flush=True)\n"
                               "print(sys.stdin.readline().strip(), file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-m", "mousesim", "mms", "--maze", str(maze),
                           "--json", str(out), "--rrd", str(rrd), "--", *script],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "ack" in done.stderr  # the program's stderr passes through
    report = json.loads(out.read_text())
    assert report["success"] and report["program"] == script
    from viz.recorder import read_back

    archetypes = read_back(rrd)["archetypes"]
    assert "/mms/protocol" in archetypes and "/mms/stderr" in archetypes
    missing = subprocess.run([sys.executable, "-m", "mousesim", "mms", "--maze", str(maze),
                              "--", "no-such-program-here"],
                             capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    assert "cannot start" in missing.stderr and len(missing.stderr.splitlines()) == 1
    none = subprocess.run([sys.executable, "-m", "mousesim", "mms", "--maze", str(maze)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert none.returncode == 2 and "no program" in none.stderr
    folder = tmp_path / "a-folder.json"
    folder.mkdir()
    into_folder = subprocess.run([sys.executable, "-m", "mousesim", "mms", "--maze", str(maze),
                                  "--json", str(folder), "--", *script],
                                 capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert into_folder.returncode == 2 and "it is a folder" in into_folder.stderr
    assert "Traceback" not in into_folder.stderr and not list(folder.iterdir())


def test_the_recording_draws_the_programs_maze(tmp_path):
    from viz.recorder import MmsRecorder, read_back

    rrd = tmp_path / "run.rrd"

    def draw(mouse: Mouse):
        mouse.set_wall(0, 0, "e")
        mouse.set_color(0, 1, "G")
        mouse.set_text(0, 1, "7")
        mouse.move_forward()

    run_algorithm(draw, corridor(), observer=MmsRecorder(rrd))
    archetypes = read_back(rrd)["archetypes"]
    for entity in ("/map/program/walls", "/map/program/colors", "/map/program/text",
                   "/mms/protocol", "/world/mouse", "/map/believed_walls"):
        assert entity in archetypes, entity


def test_ctrl_c_ends_the_program_and_keeps_the_report(tmp_path):
    out, rrd = tmp_path / "run.json", tmp_path / "run.rrd"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mousesim", "mms", "--maze",
         str(AAMC15), "--json", str(out), "--rrd",
         str(rrd), "--", sys.executable, str(PROGRAMS / "left_wall.py"), "100000"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=default_signals)
    deadline = time.time() + 120
    # the session has started once the recording is being written beside its name
    while time.time() < deadline and not list(tmp_path.glob(".run.rrd.*.tmp")):
        time.sleep(0.2)
    time.sleep(2.0)  # some cells into the run
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    report = json.loads(out.read_text())
    assert report["ended"] == "interrupted" and report["stats"]["total-distance"] > 0
    assert rrd.exists()
