"""The firmware's FSM, driven by scripted and kinematic readings through its telemetry:
no physics. The layers have their own files (test_profile, test_odometry,
test_sensing, test_steering, test_motion, test_planner)."""

import dataclasses
import math
import random
from pathlib import Path

import pytest
from kinematic import CELL, COUNTS_PER_REV, OUT_OF_RANGE, KinematicMouse, firmware_config, geometry

from controllers.config import CHECK_MIN_PERIODS, STALL_S, FirmwareConfig
from controllers.firmware import (
    CELEBRATE,
    DONE,
    DRIVE,
    FAILED,
    IDLE,
    RACE,
    RETURN,
    ROTATE,
    SPEEDRUN,
    WAIT,
    MouseFirmware,
)
from controllers.hal import Command, Readings
from controllers.motion import SmoothTurn, Straight
from controllers.sensing import LEFT, RIGHT, PassedCell, Votes
from controllers.wallmap import EAST, NORTH, step, wall_key
from mousesim import mazegen
from mousesim.maze import Maze


def firmware_for(maze, **changes) -> MouseFirmware:
    return MouseFirmware(firmware_config(maze, **changes))


class FaultyRangingMouse(KinematicMouse):
    """The kinematic mouse whose parts' fresh rangings :meth:`fault` may change, from a
    seeded stream."""

    def __init__(self, maze, seed: int = 0):
        super().__init__(maze)
        self.rng = random.Random(seed)

    def readings(self):
        fresh = self.t >= self._next_tof
        readings = super().readings()
        if fresh:
            self.fault(self._tof)
            readings = readings._replace(tof_mm=dict(self._tof))
        return readings

    def fault(self, tof: dict) -> None:
        raise NotImplementedError


class LossyMouse(FaultyRangingMouse):
    """Every ranging lost (reads out of range) with probability ``loss``, each sensor on
    its own."""

    def __init__(self, maze, loss: float, seed: int = 0):
        super().__init__(maze, seed)
        self.loss, self.lost = loss, 0

    def fault(self, tof: dict) -> None:
        for name, code in (("front", 8190), ("left", 255), ("right", 255)):
            if self.rng.random() < self.loss:
                tof[name] = code
                self.lost += 1


class CrosstalkMouse(FaultyRangingMouse):
    """The front part, on a ``share`` of its rangings, reads two crosstalk rangings in a
    row: short, and 35 to 50 mm apart."""

    def __init__(self, maze, share: float, seed: int = 0):
        super().__init__(maze, seed)
        self.share, self.pairs, self._second = share, 0, None

    def fault(self, tof: dict) -> None:
        if self._second is not None:
            tof["front"], self._second = self._second, None
        elif self.rng.random() < self.share:
            first = self.rng.uniform(30, 90)
            tof["front"] = round(first)
            self._second = round(first + self.rng.uniform(35, 50))
            self.pairs += 1


class SideCrosstalkMouse(FaultyRangingMouse):
    """The side parts, on a ``share`` of their rangings, read one spurious short return
    (20 to 60 mm, as near as a wall of the cell) where they see an opening."""

    def __init__(self, maze, share: float, seed: int = 0):
        super().__init__(maze, seed)
        self.share, self.spikes = share, 0

    def fault(self, tof: dict) -> None:
        for name in ("left", "right"):
            if tof[name] in OUT_OF_RANGE and self.rng.random() < self.share:
                tof[name] = round(self.rng.uniform(20, 60))
                self.spikes += 1


def fly(maze, firmware, seconds=400.0, press_after_s=0.5, mouse=None):
    """Run the firmware on the kinematic mouse; the operator presses SW41 when it waits."""
    mouse = mouse or KinematicMouse(maze)
    readings = mouse.readings()
    states, cells, waited = [], [], None
    for _ in range(round(seconds / mouse.dt)):
        command = firmware.loop(readings)
        t = firmware.telemetry()
        if not states or states[-1] != (t.state, t.sub_state):
            states.append((t.state, t.sub_state))
        if t.phase == WAIT:
            waited = waited if waited is not None else mouse.t
            if mouse.t - waited > press_after_s:
                mouse.button_until = mouse.t + 0.05
        if t.phase == RACE and (not cells or cells[-1] != mouse.cell):
            cells.append(mouse.cell)
        if t.phase in (DONE, FAILED):
            break
        readings = mouse.step(command)
    return mouse, states, cells


def test_idle_until_setup_then_drives_north():
    maze = mazegen.generate(3, 5, 5)
    firmware = firmware_for(maze)
    assert firmware.telemetry().state == IDLE
    command = firmware.loop(Readings(t_ms=0, tof_mm={"front": 300, "left": 56, "right": 56},
                                     encoders=(0, 0)))
    t = firmware.telemetry()
    assert t.state == DRIVE and t.heading == "N"
    assert command.pwm_left > 0 and command.pwm_right > 0
    assert command.oled[0] == DRIVE and command.oled[1] == "dir N" and t.oled == command.oled
    # the start cell's walls were logged: east and west walls, north open
    horizontal, vertical = t.walls
    assert vertical[1][0] is True and vertical[0][0] is True and horizontal[1][0] is False
    assert t.visited == {(0, 0)}


def test_whole_mission_on_the_kinematic_mouse():
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse, states, cells = fly(maze, firmware)
    t = firmware.telemetry()
    assert t.phase == DONE, t.message
    assert (DRIVE, "") in states and (ROTATE, "") in states
    assert (SPEEDRUN, "srDriving") in states and (SPEEDRUN, "srTurning") in states
    assert t.goal_found and t.strategy == "proven" and t.leg == 3
    # the speedrun follows a shortest path of the true maze
    assert len(cells) - 1 == maze.shortest_path_length()
    assert cells[-1] in maze.goals
    assert len(t.planned_path) - 1 == maze.shortest_path_length()
    # the believed walls of every visited cell are the true ones
    horizontal, vertical = t.walls
    for x, y in t.visited:
        assert horizontal[y][x] == maze.horizontal[y][x]
        assert horizontal[y + 1][x] == maze.horizontal[y + 1][x]
        assert vertical[x][y] == maze.vertical[x][y]
        assert vertical[x + 1][y] == maze.vertical[x + 1][y]
    # turn decisions are logged during exploration, each in a cell the mouse visited
    assert t.turn_log and all(cell in t.visited for cell, _ in t.turn_log)
    assert {turn for _, turn in t.turn_log} <= {"left", "right", "around"}


def test_speedrun_waits_for_sw41():
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    for _ in range(200_000):
        command = firmware.loop(readings)
        if firmware.telemetry().phase == WAIT:
            break
        readings = mouse.step(command)
    t = firmware.telemetry()
    assert t.phase == WAIT and t.state == IDLE
    assert "SW41" in t.message and t.heading == "N"
    for _ in range(500):  # a second without the button: still waiting, motors off
        command = firmware.loop(mouse.step(command))
        assert firmware.telemetry().state == IDLE
        assert (command.pwm_left, command.pwm_right) == (0, 0)
    mouse.button_until = mouse.t + 0.05
    firmware.loop(mouse.step(command))
    t = firmware.telemetry()
    assert t.state == SPEEDRUN and t.phase == RACE


def test_a_remembered_map_waits_for_sw41_and_races_the_shortest_path():
    """The walls of an earlier search, remembered: no search, IDLE at the start with
    the goal found until SW41, then the race along a shortest path of the maze."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    firmware.remember_map(maze.horizontal, maze.vertical)
    t = firmware.telemetry()
    assert t.phase == WAIT and t.state == IDLE and t.goal_found and "SW41" in t.message
    assert t.walls == (maze.horizontal, maze.vertical)
    assert len(t.visited) == maze.width * maze.height
    assert len(t.planned_path) - 1 == maze.shortest_path_length()
    mouse, states, cells = fly(maze, firmware, seconds=60.0)
    t = firmware.telemetry()
    assert t.phase == DONE, t.message
    assert states[0] == (IDLE, "") and (DRIVE, "") not in states  # it never searched
    assert (cells[0], cells[-1]) == (maze.start, cells[-1]) and cells[-1] in maze.goals
    assert len(cells) - 1 == maze.shortest_path_length()


def test_unreachable_goal_says_so_and_stays_idle():
    maze = mazegen.generate(2, 5, 5)
    # wall the goal cell in completely
    g = maze.goals[0]
    h = [list(r) for r in maze.horizontal]
    v = [list(c) for c in maze.vertical]
    h[g[1]][g[0]] = h[g[1] + 1][g[0]] = True
    v[g[0]][g[1]] = v[g[0] + 1][g[1]] = True
    sealed = maze.replace(horizontal=tuple(map(tuple, h)), vertical=tuple(map(tuple, v)))
    firmware = firmware_for(sealed)
    mouse, _, _ = fly(sealed, firmware, seconds=300)
    t = firmware.telemetry()
    assert t.phase == FAILED and t.state == IDLE and t.message == "NO PATH"
    assert "NO PATH" in firmware.oled_lines()
    assert mouse.t < 300  # it gave up, it did not wander until the time ran out
    command = firmware.loop(mouse.readings())
    assert (command.pwm_left, command.pwm_right) == (0, 0)


@pytest.mark.parametrize("strategy", ["as-raced", "revised", "proven"])
def test_strategies_complete_and_proven_is_optimal(strategy):
    maze = mazegen.generate(11, 7, 7, mazegen.GeneratorConfig(loops=0.2))
    firmware = firmware_for(maze, strategy=strategy)
    _, _, cells = fly(maze, firmware, seconds=900)
    assert firmware.telemetry().phase == DONE
    assert cells[-1] in maze.goals
    if strategy == "proven":
        assert len(cells) - 1 == maze.shortest_path_length()


def test_command_validation():
    with pytest.raises(ValueError, match="pwm_left"):
        Command(pwm_left=300)
    with pytest.raises(ValueError, match="pwm_right"):
        Command(pwm_right=1.5)


def test_config_validation():
    with pytest.raises(ValueError, match="valid: as-raced, revised, proven"):
        FirmwareConfig(strategy="wall-follower")
    with pytest.raises(ValueError, match="base_pwm"):
        FirmwareConfig(base_pwm=0)
    config = FirmwareConfig()
    assert dataclasses.replace(config, base_pwm=90).base_pwm == 90


@pytest.mark.parametrize("size", [0.19, 0.40])
def test_a_smooth_turn_that_does_not_fit_is_refused(size):
    with pytest.raises(ValueError, match="search_turn_radius_cells"):
        FirmwareConfig(search_turn_radius_cells=size)


def test_no_module_of_the_firmware_imports_the_simulator():
    import controllers

    package = Path(controllers.__file__).parent
    modules = sorted(package.rglob("*.py"))
    assert len(modules) >= 10  # every layer is looked at, not one file
    for module in modules:
        source = module.read_text()
        for name in ("mujoco", "rerun", "mousesim", "dm_control", "viz"):
            assert f"import {name}" not in source and f"from {name}" not in source, (
                module.name, name)


def test_start_in_the_goal():
    maze = Maze.from_cell_walls(1, 1, lambda c, d: True, goals=((0, 0),))
    firmware = firmware_for(maze)
    firmware.loop(Readings(t_ms=0, tof_mm={"front": 20, "left": 56, "right": 56}, encoders=(0, 0)))
    # starting in the goal: arrived at once, and the celebration spin begins
    t = firmware.telemetry()
    assert t.goal_found and t.phase == CELEBRATE and t.state == ROTATE


def test_counts_through_the_outer_wall_mean_lost_not_a_crash():
    maze = mazegen.generate(3, 5, 5)
    firmware = firmware_for(maze)
    firmware.loop(Readings(t_ms=0, tof_mm={"front": 300, "left": 56, "right": 56},
                           encoders=(0, 0)))
    firmware.odometry.cell = (0, 4)  # odometry gone wrong: it believes it is in the top row
    command = firmware.loop(Readings(t_ms=2000, tof_mm={"front": 300, "left": 56, "right": 56},
                                     encoders=(400, 400)))  # 168 mm on
    t = firmware.telemetry()
    assert t.phase == FAILED and t.message == "LOST" and "LOST" in t.oled
    assert (command.pwm_left, command.pwm_right) == (0, 0)


def test_proof_gives_way_when_the_contest_time_runs_short():
    maze = mazegen.generate(20, 10, 10, mazegen.GeneratorConfig(loops=0.3))

    def mission(contest_time_s):
        geo = dataclasses.replace(geometry(maze), contest_time_s=contest_time_s)
        firmware = MouseFirmware(firmware_config(maze, geometry=geo))
        mouse, _, cells = fly(maze, firmware, seconds=900)
        t = firmware.telemetry()
        assert t.phase == DONE and cells[-1] in maze.goals
        return t, mouse.t, cells

    t, full_time, cells = mission(600.0)
    assert not t.proof_given_up and len(cells) - 1 == maze.shortest_path_length()
    assert full_time > 30  # the proof takes long enough to be worth cutting short
    t, took, _ = mission(35.0)
    assert t.proof_given_up and took <= 35.0


def _corner_maze():
    """North one cell from the start, then the only way on is east."""
    from mousesim.maze import EAST, NORTH, SOUTH, WEST

    def walls(c, d):
        open_ = {((0, 0), NORTH), ((0, 1), SOUTH), ((0, 1), EAST), ((1, 1), WEST),
                 ((1, 1), EAST), ((2, 1), WEST)}
        return (c, d) not in open_
    return Maze.from_cell_walls(3, 2, walls, start=(0, 0), goals=((2, 1),))


@pytest.mark.parametrize("radius_cells", [0.30, 0.0])
def test_quarter_turns_while_exploring_are_smooth_unless_switched_off(radius_cells):
    maze = _corner_maze()
    firmware = firmware_for(maze, search_turn_radius_cells=radius_cells)
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    slowest_in_corner, turned_in = math.inf, None
    while not firmware.telemetry().goal_found and mouse.t < 10:
        command = firmware.loop(readings)
        readings = mouse.step(command)
        if mouse.cell == (0, 1):
            speed = (mouse.w[0] + mouse.w[1]) / 2 * 0.016
            slowest_in_corner = min(slowest_in_corner, speed)
        if mouse.cell == (1, 1) and turned_in is None:
            turned_in = (mouse.y - 1.5 * 0.18, math.degrees(mouse.yaw), mouse.t)
    assert firmware.telemetry().goal_found and turned_in is not None
    lateral, yaw, _ = turned_in
    assert firmware.telemetry().turn_log == (((0, 1), "right"),)
    if radius_cells:
        assert slowest_in_corner > 0.2  # m/s: it turns at speed
        assert abs(lateral) < 0.006 and abs(yaw) < 4.0  # on the new centre line, heading east
    else:
        assert slowest_in_corner < 0.01  # it stops and turns in place


@pytest.mark.parametrize("radius_error", [1.0, 1.04])
def test_a_stop_before_a_known_front_wall_is_placed_by_the_front_sensor(radius_error):
    """Two cells north, then a wall: it stops at the centre of the second cell to turn
    in place. With a wheel radius 4% off, the encoders alone would stop it 7 mm short;
    the front ranging taken on the way in places the stop within 2 mm anyway."""
    from mousesim.maze import EAST, NORTH, SOUTH, WEST

    def walls(c, d):
        open_ = {((0, 0), NORTH), ((0, 1), SOUTH), ((0, 1), EAST), ((1, 1), WEST)}
        return (c, d) not in open_
    maze = Maze.from_cell_walls(2, 2, walls, start=(0, 0), goals=((1, 1),))
    geo = geometry(maze)
    geo = dataclasses.replace(geo, wheel_radius_m=geo.wheel_radius_m * radius_error)
    firmware = MouseFirmware(firmware_config(maze, geometry=geo, search_turn_radius_cells=0.0))
    mouse = KinematicMouse(maze)
    readings, stopped_at = mouse.readings(), None
    while mouse.t < 10 and stopped_at is None:
        readings = mouse.step(firmware.loop(readings))
        if firmware.telemetry().state == ROTATE and mouse.cell == (0, 1):
            stopped_at = mouse.y
    assert stopped_at == pytest.approx(1.5 * 0.18, abs=0.002)


@pytest.mark.parametrize("short_mm", [0, 25])
def test_a_smooth_turn_before_a_known_wall_starts_where_the_front_rangings_put_it(short_mm):
    """Two cells north, then a wall and a smooth turn east. The rangings average over
    their window (the kinematic mouse's do, as the parts'): taken as of the window's
    middle, they start the turn within 2 mm of a turn's size before the cell's centre.
    One ranging read ``short_mm`` short (crosstalk) once the wall ahead is known, just
    before the turn: the median of the last rangings' marks does not follow it (the
    last ranging alone started the turn 7 mm early, and 4 mm late without it)."""
    from mousesim.maze import EAST, NORTH, SOUTH, WEST

    def walls(c, d):
        return (c, d) not in {((0, 0), NORTH), ((0, 1), SOUTH), ((0, 1), EAST), ((1, 1), WEST)}
    maze = Maze.from_cell_walls(2, 2, walls, start=(0, 0), goals=((1, 1),))
    config = firmware_config(maze)
    firmware, mouse = MouseFirmware(config), KinematicMouse(maze)
    readings, last_front, misread, turn_starts_y = mouse.readings(), None, False, None
    while mouse.t < 10 and turn_starts_y is None:
        readings = mouse.step(firmware.loop(readings))
        move, odo = firmware.motion.current, firmware.odometry
        fresh, last_front = readings.tof_mm["front"] != last_front, readings.tof_mm["front"]
        if (short_mm and not misread and fresh and isinstance(move, Straight)
                and move.turn_m is not None and firmware.walls.wall(odo.cell, odo.heading)):
            readings.tof_mm["front"] -= short_mm
            misread = True
        if isinstance(move, SmoothTurn):
            turn_starts_y = mouse.y
    assert misread == bool(short_mm)
    expected_y = 1.5 * CELL - config.search_turn_radius_cells * CELL
    assert turn_starts_y == pytest.approx(expected_y, abs=0.002)


def test_each_telemetry_field_is_the_state_it_names():
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    for _ in range(3000):  # six seconds in: driving, with walls, a flood and a turn log
        readings = mouse.step(firmware.loop(readings))
    t = firmware.telemetry()
    odo, planner, steering = firmware.odometry, firmware.planner, firmware.steering
    assert (t.state, t.sub_state, t.phase) == (firmware.state, firmware.sr_state, planner.phase)
    assert t.heading == "NESW"[odo.heading] and t.cell == odo.cell
    assert t.heading_rad == odo.theta and t.lateral_m == odo.lateral.offset_m
    assert t.goal_found == firmware.goal_reached and t.message == firmware.message
    assert t.walls == firmware.walls.snapshot() and t.visited == firmware.walls.visited
    assert t.flood == tuple(map(tuple, planner.flood))
    assert t.pid_wall == tuple(steering.wall_pid.terms().values())
    assert t.pid_encoder == tuple(steering.enc_pid.terms().values())
    assert t.planned_path == planner.planned_path and t.strategy == "proven"
    assert t.leg == planner.leg_index and t.proof_given_up == planner.proof_given_up
    assert t.turn_log == tuple(planner.turn_log) and t.oled == firmware.oled_lines()
    # unchanged parts are the same objects from one snapshot to the next
    again = firmware.telemetry()
    assert again.walls is t.walls and again.visited is t.visited and again.flood is t.flood


def believed_walls_are_true(telemetry, maze) -> bool:
    horizontal, vertical = telemetry.walls
    return all(horizontal[y][x] == maze.horizontal[y][x]
               and horizontal[y + 1][x] == maze.horizontal[y + 1][x]
               and vertical[x][y] == maze.vertical[x][y]
               and vertical[x + 1][y] == maze.vertical[x + 1][y] for x, y in telemetry.visited)


def test_lost_rangings_neither_open_walls_nor_fail_the_mission():
    """Every ranging lost with probability 5%: the walls are voted over many periods,
    and a misread corrected when the cell is passed, so the map ends up true."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse = LossyMouse(maze, loss=0.05, seed=1)
    _, _, cells = fly(maze, firmware, mouse=mouse)
    t = firmware.telemetry()
    assert mouse.lost > 100  # the faults were there
    assert t.phase == DONE, t.message
    assert believed_walls_are_true(t, maze)
    assert len(cells) - 1 == maze.shortest_path_length()


def test_a_wall_misread_on_the_way_in_is_corrected_when_the_cell_is_passed():
    maze = mazegen.generate(0, 6, 6)
    # the mouse drives north through cell (1, 3), between walls west and east
    cell, west = (1, 3), 3
    assert maze.vertical[1][3] and maze.vertical[2][3]
    firmware = firmware_for(maze)
    original = firmware._log_walls

    def misreading(readings, at_centre, sense_m=None):
        original(readings, at_centre, sense_m)
        if firmware.odometry.cell == cell:
            firmware.walls.set_wall(cell, west, False)  # an opening, on the way in

    firmware._log_walls = misreading
    fly(maze, firmware, seconds=2.6)
    t = firmware.telemetry()
    assert cell in t.visited and t.heading == "N"
    # passed from end to end: the whole pass saw the wall again
    assert firmware.walls.wall(cell, west) is True
    assert firmware.walls_corrected == 1


def _misread_at_sense_points(firmware, maze, misread):
    """Each sense point's reading of the walls, with ``misread(cell, direction, turn,
    present, periods)`` returning what the sensing says instead (or None: as read)."""
    original = firmware.sensing.cell_walls
    changed = []

    def reading(readings, at_centre, sense_m=None):
        walls = original(readings, at_centre, sense_m)
        if at_centre:
            return walls
        cell, heading = firmware.odometry.cell, firmware.odometry.heading
        out = []
        for turn, present, periods in walls:
            instead = misread(cell, (heading + turn) % 4, turn, present, periods)
            if instead is not None and instead != (present, periods):
                changed.append((cell, (heading + turn) % 4))
                present, periods = instead
            out.append((turn, present, periods))
        return out

    firmware.sensing.cell_walls = reading
    return changed


def _short_pass(firmware, cell, heading, wall_votes: int, periods: int, retracted: int = 0):
    """The pass of ``cell`` (entered facing ``heading``) cut short by a turn: its left
    side's votes, ``wall_votes`` of ``periods`` seeing a wall."""
    left, right = Votes(), Votes()
    for i in range(periods):
        left.add(i < wall_votes)
        right.add(False)
    left.retracted = retracted
    firmware.sensing.passed = PassedCell({LEFT: left, RIGHT: right}, 0.0, crossed=True)
    firmware._passing = (cell, heading)
    firmware._check_passed_walls(ended=True)


def test_a_side_decided_on_little_gives_way_to_a_short_pass():
    """Out of a turn just before the sense point, a lost side ranging: the side is
    believed open on no votes (uk2009q, contest world, seed 2), and the turn that
    follows cuts the pass to 8 periods, all of a wall. Weak evidence gives way to such a
    pass; a side decided on the way in on many votes does not (CHECK_MIN_PERIODS)."""
    maze = mazegen.generate(7, 6, 6)
    cell, north, west = (1, 3), 0, 3
    for weak in (True, False):
        firmware = firmware_for(maze)
        firmware.walls.set_wall(cell, west, False)
        if weak:
            firmware._weak_openings[wall_key(cell, west)] = 0
        _short_pass(firmware, cell, north, wall_votes=8, periods=8)
        assert firmware.walls.wall(cell, west) is weak
    # two lost rangings of a wall in a row, where the straight's only wall ranging was
    # before the posts were clear: open on next to no votes, and the turn's pass sees
    # the wall on 9 of 20 periods (gen16-019, contest world, seed 1). That closes an
    # opening believed on so little, as it would on the way in (SIDE_WALL_SHARE)
    for wall_votes, closed in ((9, True), (4, False)):
        firmware = firmware_for(maze)
        firmware.walls.set_wall(cell, west, False)
        firmware._weak_openings[wall_key(cell, west)] = 1
        _short_pass(firmware, cell, north, wall_votes=wall_votes, periods=20)
        assert firmware.walls.wall(cell, west) is closed, wall_votes
    # the one ranging clear of the posts before the sense point lost, the side guessed
    # open on none, and a turn leaves the pass one wall ranging of 2 periods (japan2010hef,
    # contest world, seed 3): that closes a guess, not an opening seen on 3 periods
    for entry_periods, closed in ((0, True), (3, False)):
        firmware = firmware_for(maze)
        firmware.walls.set_wall(cell, west, False)
        firmware._weak_openings[wall_key(cell, west)] = entry_periods
        _short_pass(firmware, cell, north, wall_votes=2, periods=2)
        assert firmware.walls.wall(cell, west) is closed, entry_periods
    # a wall decided on votes a spurious ranging made, taken back since: the same
    firmware = firmware_for(maze)
    firmware.walls.set_wall(cell, west, True)
    _short_pass(firmware, cell, north, wall_votes=0, periods=11, retracted=13)
    assert firmware.walls.wall(cell, west) is False
    firmware = firmware_for(maze)
    firmware.walls.set_wall(cell, west, True)
    _short_pass(firmware, cell, north, wall_votes=0, periods=11)
    assert firmware.walls.wall(cell, west) is True


def test_a_side_guessed_open_and_not_seen_in_its_pass_is_unknown_again():
    """The one ranging before the sense point lost, the side guessed open on no votes,
    and a turn begun right there leaves the pass no period of it either (japan2011hes,
    contest world, seed 5: a wall guessed open, never looked at again, and the speedrun
    raced into it). Nothing was seen: the side is unknown again, so that the cell is
    looked at on a revisit and the speedrun's path (through walls seen open) avoids it
    until then. An opening seen on the way in stays open."""
    maze = mazegen.generate(7, 6, 6)
    cell, north, west = (1, 3), 0, 3
    for entry_periods, after in ((0, None), (3, False)):
        firmware = firmware_for(maze)
        for direction in range(4):  # every side known, the west one guessed open
            firmware.walls.set_wall(cell, direction, direction != west)
        firmware.walls.visit(cell)
        firmware._weak_openings[wall_key(cell, west)] = entry_periods
        _short_pass(firmware, cell, north, wall_votes=0, periods=0)
        assert firmware.walls.wall(cell, west) is after, entry_periods
        assert firmware.walls.known(cell) is (after is not None)
        assert wall_key(cell, west) not in firmware._weak_openings


def test_a_wall_ahead_believed_on_one_ranging_is_opened_by_one_that_sees_past_it():
    """A crosstalk return among lost front rangings: a wall ahead believed on one
    ranging's word (doubtful) at every sense point where there is none. The next fresh
    ranging that reaches beyond it opens it again."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    changed = _misread_at_sense_points(
        firmware, maze, lambda cell, d, turn, present, periods:
        (True, 1) if turn == 0 and not maze.has_wall(cell, d) else None)
    _, _, cells = fly(maze, firmware)
    t = firmware.telemetry()
    assert len(changed) >= 5
    assert t.phase == DONE, t.message
    assert believed_walls_are_true(t, maze)
    assert firmware.walls_corrected >= len(set(changed))


def test_a_side_wall_misread_where_the_mouse_stops_or_turns_is_corrected_there():
    """Every side opening is misread as a wall on the way in (the post's edge, or the
    wall of the cell before, in the first rangings): the cells passed from end to end
    are corrected by the pass, and those the mouse stops or turns in by the part of the
    pass it made, before it decides, so the search ends with the true map."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    original = firmware._log_walls
    misread: set[tuple[tuple[int, int], int]] = set()

    def misreading(readings, at_centre, sense_m=None):
        original(readings, at_centre, sense_m)
        cell, heading = firmware.odometry.cell, firmware.odometry.heading
        for side in (1, 3):
            d = (heading + side) % 4
            if not at_centre and not maze.has_wall(cell, d):
                firmware.walls.set_wall(cell, d, True)
                misread.add((cell, d))

    firmware._log_walls = misreading
    passes_cut_short = []
    check = firmware._check_passed_walls

    def counting(ended=False):
        passed = firmware.sensing.passed
        if ended and passed is not None and not passed.done:
            passes_cut_short.append(firmware._passing)
        check(ended)

    firmware._check_passed_walls = counting
    _, _, cells = fly(maze, firmware)
    t = firmware.telemetry()
    assert t.phase == DONE, t.message
    assert len(misread) >= 5 and len(passes_cut_short) >= 5
    assert believed_walls_are_true(t, maze)
    assert firmware.walls_corrected >= len(misread)
    assert len(cells) - 1 == maze.shortest_path_length()


@pytest.mark.parametrize("entry_periods, closed", [(10, True), (13, False)])
def test_a_side_opening_seen_for_less_than_a_ranging_gives_way_to_a_short_pass(
        entry_periods, closed):
    """A left wall decided open on the way in from ``entry_periods`` control periods of
    votes, then seen on 20 of the 24 periods of the pass the mouse made before turning
    away (AAMCUCLAMM2018, contest world, seed 2: 10 periods of a lost ranging, and a
    pass cut short by a right turn). Less than a side ranging period (a lost ranging
    reads out of range for as long) is weak evidence, and the short pass closes it; an
    opening seen for a ranging period or more gives way only to a pass of
    CHECK_MIN_PERIODS."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    odo = firmware.odometry
    odo.cell, odo.heading = (0, 1), EAST
    firmware.sensing.cell_walls = lambda readings, at_centre, sense_m=None: [
        (0, False, 30), (3, False, entry_periods), (1, True, 30)]
    firmware._log_walls(Readings(t_ms=0, tof_mm={}, encoders=(0, 0)), at_centre=False)
    assert firmware.walls.wall((0, 1), NORTH) is False
    wall, opening = Votes(), Votes()
    for period in range(24):
        wall.add(period % 6 != 0)  # 20 of 24: the wall, and a lost ranging's periods
        opening.add(False)
    firmware.sensing.passed = PassedCell({LEFT: wall, RIGHT: opening}, 0.0, crossed=True)
    firmware._passing = ((0, 1), EAST)
    firmware._check_passed_walls(ended=True)
    assert firmware.walls.wall((0, 1), NORTH) is closed


def test_a_pass_closes_an_opening_only_on_a_majority_and_opens_a_wall_only_on_few():
    """Every pass's side votes are rewritten: an opening's first two fifths see a wall
    (the post or the wall of the cell before, lingering in the cone and the ranging's
    window: japan2021hef in the contest world, 13 of 43 periods), a wall's pass has a
    third of its periods lost (only three fifths see it), and one wall is misread as
    open on the way in. The openings stay open, the misread wall is closed by its
    pass, and the search ends with the true map."""
    maze = mazegen.generate(0, 6, 6)
    cell, west = (1, 3), 3  # driven through northwards, between walls west and east
    assert maze.vertical[1][3] and maze.vertical[2][3]
    firmware = firmware_for(maze)
    log, check = firmware._log_walls, firmware._check_passed_walls
    misread = []

    def misreading(readings, at_centre, sense_m=None):
        log(readings, at_centre, sense_m)
        if firmware.odometry.cell == cell and not misread:
            firmware.walls.set_wall(cell, west, False)
            misread.append(cell)

    rewritten = {True: 0, False: 0}

    def lingering(ended=False):
        passed, passing = firmware.sensing.passed, firmware._passing
        if passed is not None and passing is not None and (passed.done or ended):
            for side, votes in passed.votes.items():
                wall = maze.has_wall(passing[0], (passing[1] + side) % 4)
                votes.seen = math.ceil((0.6 if wall else 0.4) * votes.periods)
                rewritten[wall] += votes.periods >= CHECK_MIN_PERIODS
        check(ended)

    firmware._log_walls, firmware._check_passed_walls = misreading, lingering
    _, _, cells = fly(maze, firmware)
    t = firmware.telemetry()
    assert misread and rewritten[True] >= 5 and rewritten[False] >= 5
    assert t.phase == DONE, t.message
    assert firmware.walls.wall(cell, west) is True and firmware.walls_corrected >= 1
    assert believed_walls_are_true(t, maze)
    assert len(cells) - 1 == maze.shortest_path_length()


def test_a_front_wall_misread_as_open_is_seen_in_time_and_the_mouse_stops():
    """Each interior front wall is misread as open at the sense point, the first time:
    the front rangings that follow put a wall at the end of the cell, so the mouse
    believes it, stops at the centre and decides again (the kinematic mouse would
    drive through the wall otherwise: it has no collisions)."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    original = firmware._log_walls
    misread = set()

    def misreading(readings, at_centre, sense_m=None):
        original(readings, at_centre, sense_m)
        cell, heading = firmware.odometry.cell, firmware.odometry.heading
        if (not at_centre and maze.has_wall(cell, heading) and cell not in misread
                and firmware.walls.contains(step(cell, heading))):
            firmware.walls.set_wall(cell, heading, False)
            misread.add(cell)

    firmware._log_walls = misreading
    _, _, cells = fly(maze, firmware)
    t = firmware.telemetry()
    assert len(misread) >= 3
    assert t.phase == DONE, t.message
    assert firmware.walls_corrected >= 1  # (a misread the mouse never faced again stays)
    assert len(cells) - 1 == maze.shortest_path_length()


def test_two_front_rangings_that_place_the_wall_apart_are_not_a_wall_ahead():
    """A tenth of the front rangings start a pair of crosstalk rangings, each short
    of a wall, 35 to 50 mm apart: no wall is ever believed that is not there, and the
    mission ends with the true map. Two rangings of one wall (the front misread test
    above) are still believed."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse = CrosstalkMouse(maze, share=0.1)
    phantoms = []
    believe = firmware._believe_inferred_wall

    def counting(cell, direction):
        if not maze.has_wall(cell, direction):
            phantoms.append((cell, direction))
        believe(cell, direction)

    firmware._believe_inferred_wall = counting
    _, _, cells = fly(maze, firmware, mouse=mouse)
    t = firmware.telemetry()
    assert mouse.pairs >= 20
    assert not phantoms
    assert t.phase == DONE, t.message
    assert believed_walls_are_true(t, maze)
    assert len(cells) - 1 == maze.shortest_path_length()


def test_side_crosstalk_in_an_opening_leaves_no_wall():
    """A tenth of the side rangings of an opening read one spurious short return: the
    ranging after it, of the opening again, takes its votes back (a wall believed on
    them gives way to the pass), so the mission ends with the true map. Two spurious
    returns in a row (one ranging of an opening in a hundred) are a wall to it still:
    over twenty-four seeded streams at least twenty missions end with the true map and
    a shortest speedrun, and every one ends, reported."""
    maze = mazegen.generate(7, 6, 6)
    true_maps = 0
    for seed in range(24):
        firmware = firmware_for(maze)
        mouse = SideCrosstalkMouse(maze, share=0.1, seed=seed)
        _, _, cells = fly(maze, firmware, mouse=mouse)
        t = firmware.telemetry()
        assert mouse.spikes >= 50 and firmware.sensing.spikes_retracted >= 5  # (most: no votes)
        assert t.phase in (DONE, FAILED) and t.message
        true_maps += (t.phase == DONE and believed_walls_are_true(t, maze)
                      and len(cells) - 1 == maze.shortest_path_length())
    assert true_maps >= 20


class BlindAheadMouse(KinematicMouse):
    """The kinematic mouse with a dead front sensor (always out of range) that cannot
    drive through a wall: its nose stops where the real chassis would touch, the wheels
    held (stalled) while it pushes on."""

    NOSE_M = 0.060 + 0.006  # the chassis front and the wall's half thickness

    def __init__(self, maze):
        super().__init__(maze)
        self.blocked_s = 0.0

    def step(self, command):
        before = (self.x, self.y, list(self.angle), list(self.w))
        readings = super().step(command)
        heading = round(self.yaw / (math.pi / 2)) % 4  # 0 east, 1 north, 2 west, 3 south
        direction = (1, 0, 3, 2)[heading]  # the maze's: 0 north, 1 east, 2 south, 3 west
        cx, cy = (math.floor(v / CELL) for v in (self.x, self.y))
        nose = [self.x + self.NOSE_M * math.cos(self.yaw),
                self.y + self.NOSE_M * math.sin(self.yaw)]
        boundary = {0: (cy + 1) * CELL, 1: (cx + 1) * CELL, 2: cy * CELL, 3: cx * CELL}[direction]
        past = {0: nose[1] - boundary, 1: nose[0] - boundary,
                2: boundary - nose[1], 3: boundary - nose[0]}[direction]
        if past > 0 and self.maze.has_wall((cx, cy), direction):
            self.x, self.y, self.angle, self.w = before[0], before[1], before[2], [0.0, 0.0]
            self.blocked_s += self.dt
            readings = self.readings()
        return readings

    def readings(self):
        readings = super().readings()
        return readings._replace(tof_mm={**readings.tof_mm, "front": 8190})


class WedgedInATurnMouse(KinematicMouse):
    """The kinematic mouse that, the first time it is half-way through a turn, wedges
    (a corner against a wall or a post): held still, the wheels stalled, while it
    drives on; backing off frees it."""

    def __init__(self, maze):
        super().__init__(maze)
        self.blocked_s = 0.0
        self.freed = False

    def step(self, command):
        before = (self.x, self.y, self.yaw, list(self.angle))
        readings = super().step(command)
        off_cardinal = abs(math.remainder(self.yaw, math.pi / 2))
        if command.pwm_left < 0 and command.pwm_right < 0:
            self.freed = self.freed or self.blocked_s > 0
        elif not self.freed and math.radians(30) < off_cardinal:
            self.x, self.y, self.yaw, self.angle = before
            self.w = [0.0, 0.0]
            self.blocked_s += self.dt
            readings = self.readings()
        return readings


def test_wedged_in_a_turn_the_mouse_backs_off_and_decides_again():
    """A turn that cannot go on (the encoders still, the motors driving) is given up: the
    mouse backs off and decides again from the cell's centre, instead of pushing until
    the time limit, and the mission still races a shortest path."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse = WedgedInATurnMouse(maze)
    _, _, cells = fly(maze, firmware, mouse=mouse)
    t = firmware.telemetry()
    assert mouse.freed and firmware.turn_stalls == 1
    # the watch starts at the counts' last move, a few periods before the wedge
    assert 0.8 * STALL_S < mouse.blocked_s < 2 * STALL_S  # it does not push on
    assert t.phase == DONE, t.message
    assert len(cells) - 1 == maze.shortest_path_length()


class HeldSpinningMouse(KinematicMouse):
    """The kinematic mouse that a wall holds once it has spun ``held_at_rad``
    anticlockwise of the heading it started on (a corner off the centre of the open
    goal meets a wall): held still, the wheels stalled, while it spins on that way;
    free to spin back. From ``held_back_at_rad`` on the way back it is held that way
    too (wedged)."""

    def __init__(self, maze, held_at_rad, held_back_at_rad=None):
        super().__init__(maze)
        self.start_yaw, self.held_at, self.held_back_at = self.yaw, held_at_rad, held_back_at_rad
        self.blocked_s, self.most_rad, self.held_from_s = 0.0, 0.0, None

    def step(self, command):
        before = (self.x, self.y, self.yaw, list(self.angle))
        readings = super().step(command)
        turned, was = self.yaw - self.start_yaw, before[2] - self.start_yaw
        self.most_rad = max(self.most_rad, turned)
        back_held = (self.held_back_at is not None and self.most_rad >= self.held_at
                     and turned < was and turned < self.held_back_at)
        if (turned > was and turned > self.held_at) or back_held:
            self.x, self.y, self.yaw, self.angle = before
            self.w = [0.0, 0.0]
            self.blocked_s += self.dt
            self.held_from_s = self.held_from_s or self.t
            readings = self.readings()
        return readings


def celebrate_held(mouse, seconds=5.0):
    """The firmware of a one-cell goal maze through its celebration on ``mouse``."""
    firmware = firmware_for(mouse.maze, celebration_s=seconds)
    readings = mouse.readings()
    while mouse.t < 3 * seconds:
        command = firmware.loop(readings)
        if mouse.t > 0.1 and firmware.phase != CELEBRATE:
            break
        readings = mouse.step(command)
    return firmware


GOAL_CELL_MAZE = Maze.from_cell_walls(1, 1, lambda c, d: True, goals=((0, 0),))


def test_a_celebration_held_by_a_wall_spins_back_the_way_it_came():
    """Off the centre of the open goal, a corner of the spinning mouse meets a wall. It
    does not grind there for the rest of the celebration: the stall watch sees the
    wheels held, the spin stops and goes back as far, and the mouse leaves on the
    heading it came in on."""
    held_at = math.radians(200.0)
    mouse = HeldSpinningMouse(GOAL_CELL_MAZE, held_at)
    firmware = celebrate_held(mouse)
    assert firmware.phase != CELEBRATE and firmware.turn_stalls == 1
    assert mouse.most_rad == pytest.approx(held_at, abs=math.radians(5))
    assert 0.5 * STALL_S < mouse.blocked_s < 2 * STALL_S  # it does not push on
    assert abs(math.degrees(mouse.yaw - mouse.start_yaw)) < 2.0
    # as long back as out, a stall watch's time between: not the whole 5 s
    assert mouse.t < 2 * mouse.held_from_s + 2 * STALL_S < 5.0


def test_a_celebration_wedged_both_ways_is_a_turn_given_up():
    """Held spinning back too, the mouse is wedged: as for any turn that cannot go on,
    it backs off and decides again (here: faces the start heading and the search
    goes on), rather than pushing until the time limit."""
    mouse = HeldSpinningMouse(GOAL_CELL_MAZE, math.radians(200.0), math.radians(120.0))
    firmware = celebrate_held(mouse)
    assert firmware.phase != CELEBRATE and firmware.turn_stalls == 2
    assert mouse.blocked_s < 2 * 2 * STALL_S


def test_blocked_by_a_wall_it_cannot_see_the_mouse_backs_off_and_goes_on():
    """With its front sensor dead, the mouse believes every wall ahead open and drives
    into it: each time the stall watchdog believes the wall, backs off to the centre and
    decides again, and the mission completes instead of pushing until the time limit."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse = BlindAheadMouse(maze)
    _, _, cells = fly(maze, firmware, mouse=mouse)
    t = firmware.telemetry()
    assert firmware.stalls >= 3 and mouse.blocked_s > 3 * STALL_S
    assert t.phase == DONE, t.message
    assert mouse.blocked_s < firmware.stalls * 2 * STALL_S  # it does not push on
    assert len(cells) - 1 == maze.shortest_path_length()


class SnaggedMouse(KinematicMouse):
    """The kinematic mouse that, once ``snagged`` is set, is caught by its right side
    (a chassis corner on a post): the body and the right wheel held, the left wheel
    slipping on as its duty drives it, so that the encoders' sum goes on counting."""

    snagged = False

    def step(self, command):
        if not self.snagged:
            return super().step(command)
        pose, right = (self.x, self.y, self.yaw), self.angle[1]
        super().step(command)
        (self.x, self.y, self.yaw), self.angle[1], self.w[1] = pose, right, 0.0
        return self.readings()


def test_a_speedrun_caught_on_a_post_ends_at_once_as_a_crash():
    """Caught in the speedrun with one wheel held and the other slipping (the encoders
    still count, so their sum does not stand still): the run ends within two stall
    windows, reported as a crash, the motors off, instead of pushing on for ever."""
    maze = _corridor_maze()  # the speedrun is one long straight
    firmware = firmware_for(maze)
    mouse = SnaggedMouse(maze)
    readings, waited, snagged_at = mouse.readings(), None, None
    while mouse.t < 400 and firmware.phase != FAILED:
        command = firmware.loop(readings)
        phase = firmware.phase
        if phase == WAIT:
            waited = waited if waited is not None else mouse.t
            if mouse.t - waited > 0.5:
                mouse.button_until = mouse.t + 0.05
        move = firmware.motion.current
        if (phase == RACE and snagged_at is None and isinstance(move, Straight)
                and move.end_m - firmware.odometry.travelled(move.ref) > 1.5 * CELL
                and firmware.odometry.travelled(move.ref) > CELL):  # at speed, on a straight
            mouse.snagged, snagged_at = True, mouse.t
            left_at_snag = mouse.angle[0]
        assert phase != DONE, "the speedrun went on"
        readings = mouse.step(command)
    assert snagged_at is not None and firmware.phase == FAILED
    assert firmware.message == "CRASHED" and firmware.stalls == 1
    assert mouse.t - snagged_at < 2 * STALL_S + 0.01
    assert (mouse.angle[0] - left_at_snag) * COUNTS_PER_REV / (2 * math.pi) > 20  # slipping
    assert firmware.loop(readings)[:2] == (0, 0)  # the motors stop


def test_walls_believed_on_no_evidence_are_doubted_when_there_is_no_path():
    """The first cell entered has every wall read as there, each from the sense point's
    own reading alone (no votes), and the side sensors' pass of it says nothing more: a
    dead end behind a start open only ahead, so no path. The firmware forgets those
    walls, looks again, and completes the mission."""
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    original, check = firmware.sensing.cell_walls, firmware._check_passed_walls
    first = step(maze.start, 0)

    def misreading(readings, at_centre, sense_m=None):
        walls = original(readings, at_centre, sense_m)
        if not at_centre and firmware.odometry.cell == first and not firmware.walls_doubted:
            return [(turn, True, 1) for turn, _, _ in walls]
        return walls

    def no_second_look(ended=False):
        if firmware.walls_doubted:
            check(ended)

    firmware.sensing.cell_walls = misreading
    firmware._check_passed_walls = no_second_look
    _, _, cells = fly(maze, firmware)
    t = firmware.telemetry()
    assert firmware.walls_doubted >= 1
    assert t.phase == DONE, t.message
    assert believed_walls_are_true(t, maze)
    assert len(cells) - 1 == maze.shortest_path_length()


def test_a_wall_misread_on_a_long_look_is_doubted_when_it_closes_off_the_way():
    """The corridor's wall ahead of the third cell read as there on every ranging (no
    doubt on the evidence), once: with no path, the walls that close off the cells the
    mouse can reach are forgotten, that one among them; the mouse drives on, sees it
    open, and completes the mission. Without that doubt, the wall stands and there is
    no path."""
    maze = _corridor_maze()
    firmware = firmware_for(maze)
    original = firmware.sensing.cell_walls
    misread_in = (0, 2)

    def misreading(readings, at_centre, sense_m=None):
        walls = original(readings, at_centre, sense_m)
        if firmware.odometry.cell == misread_in and not firmware.walls_doubted:
            return [(turn, True if turn == 0 else present, CHECK_MIN_PERIODS)
                    for turn, present, _ in walls]
        return walls

    firmware.sensing.cell_walls = misreading
    _, _, cells = fly(maze, firmware, seconds=120)
    t = firmware.telemetry()
    assert firmware.walls_doubted == 1
    assert t.phase == DONE, t.message
    assert believed_walls_are_true(t, maze)
    assert len(cells) - 1 == maze.shortest_path_length()


def test_an_opening_seen_on_no_evidence_is_turned_into_from_a_stop():
    """The corner's opening decided at the sense point on no votes (as when no ranging
    fitted inside the cell): it may be a lost ranging of a wall, so the mouse stops at
    the centre and turns in place rather than turning smoothly into it."""
    maze = _corner_maze()
    slowest = {}
    for unsure in (False, True):
        firmware = firmware_for(maze, search_turn_radius_cells=0.30)
        sensing = firmware.sensing
        if unsure:
            seen = sensing.cell_walls
            sensing.cell_walls = lambda *args, seen=seen, **kw: [
                (turn, present, 0 if not present else periods)
                for turn, present, periods in seen(*args, **kw)]
        mouse = KinematicMouse(maze)
        readings, slowest[unsure] = mouse.readings(), math.inf
        while not firmware.telemetry().goal_found and mouse.t < 10:
            readings = mouse.step(firmware.loop(readings))
            if mouse.cell == (0, 1):
                speed = (mouse.w[0] + mouse.w[1]) / 2 * 0.016
                slowest[unsure] = min(slowest[unsure], speed)
        assert firmware.telemetry().goal_found
    assert slowest[False] > 0.2  # m/s: with votes it turns at speed
    assert slowest[True] < 0.01  # it stops and turns in place


def test_a_wall_read_before_a_smooth_turn_begins_calls_the_turn_off():
    """North from the start, (0, 1) has a wall east and the way on is north, then east
    and back south to the goal. Its east wall is misread open at the sense point (two
    lost rangings near the posts do that), and east is the shorter way: the mouse
    decides to turn smoothly into it. The side sensor's next reading, a wall, calls the
    turn off before it begins: the mouse stops at the centre, the wall believed, and
    goes north instead, never swinging towards the wall."""
    from mousesim.maze import EAST, NORTH, SOUTH, WEST

    def walls(c, d):
        open_ = {((0, 0), NORTH), ((0, 1), SOUTH), ((0, 1), NORTH), ((0, 2), SOUTH),
                 ((0, 2), EAST), ((1, 2), WEST), ((1, 2), EAST), ((2, 2), WEST),
                 ((2, 2), SOUTH), ((2, 1), NORTH)}
        return (c, d) not in open_
    maze = Maze.from_cell_walls(3, 3, walls, start=(0, 0), goals=((2, 1),))
    firmware = firmware_for(maze, search_turn_radius_cells=0.30)
    seen, misread = firmware.sensing.cell_walls, []

    def east_misread_open(readings, at_centre, sense_m=None):
        got = seen(readings, at_centre, sense_m)
        if not at_centre and firmware.odometry.cell == (0, 1) and not misread:
            misread.append(True)
            return [(turn, False, 10) if turn == 1 else (turn, present, periods)
                    for turn, present, periods in got]
        return got

    firmware.sensing.cell_walls = east_misread_open
    mouse = KinematicMouse(maze)
    readings, furthest_east = mouse.readings(), 0.0
    while firmware.telemetry().phase not in (DONE, FAILED) and mouse.t < 120:
        readings = mouse.step(firmware.loop(readings))
        if firmware.telemetry().phase == WAIT:
            mouse.button_until = mouse.t + 0.05
        if mouse.cell == (0, 1):
            furthest_east = max(furthest_east, mouse.x)
    t = firmware.telemetry()
    assert misread and firmware.turns_called_off == 1
    assert t.phase == DONE, t.message
    assert believed_walls_are_true(t, maze)
    assert furthest_east < 0.5 * CELL + 0.01  # on the centre line, not into the turn


def test_a_long_front_reading_at_the_stop_does_not_drive_the_mouse_on():
    """Two cells north to the goal, its far wall known. Within 8 mm of its stop the
    front part reads 25 mm long, as it may below its reliable range, where it scatters
    both ways. A ranging taken where the stop as placed puts the wall nearer than the
    reliable range does not move the stop on: the mouse stops within 10 mm of the
    goal's centre (it drove on 26 mm past it when the long readings moved the stop)."""
    from mousesim.maze import NORTH, SOUTH

    def walls(c, d):
        return (c, d) not in (((0, 0), NORTH), ((0, 1), SOUTH))
    maze = Maze.from_cell_walls(1, 2, walls, start=(0, 0), goals=((0, 1),))
    centre_y = 1.5 * CELL
    for long_mm in (0, 25):
        firmware = firmware_for(maze)
        mouse = KinematicMouse(maze)
        readings, furthest = mouse.readings(), 0.0
        while firmware.telemetry().phase != CELEBRATE and mouse.t < 20:
            readings = mouse.step(firmware.loop(readings))
            if mouse.y > centre_y - 0.008 and readings.tof_mm["front"] < 8190:
                readings.tof_mm["front"] += long_mm
            furthest = max(furthest, mouse.y)
        assert firmware.telemetry().phase == CELEBRATE
        assert furthest < centre_y + 0.010, (long_mm, furthest - centre_y)


def _straight_before_a_known_wall(cells: int):
    """A corridor of ``cells`` northwards, the mouse on its first straight with the wall
    ahead believed and the straight's stop at 0.5 m: (firmware, straight)."""
    from mousesim.maze import NORTH

    maze = Maze.from_cell_walls(1, cells, lambda c, d: d != NORTH or c[1] == cells - 1,
                                start=(0, 0), goals=((0, cells - 1),))
    firmware = firmware_for(maze)
    firmware.loop(Readings(t_ms=0, tof_mm={"front": 8190, "left": 56, "right": 56},
                           encoders=(0, 0)))
    firmware.walls.set_wall(firmware.odometry.cell, firmware.odometry.heading, True)
    straight = firmware.motion.current
    assert isinstance(straight, Straight)
    straight.stop_m = 0.5
    return firmware, straight


def test_a_front_ranging_taken_a_cell_before_does_not_place_the_stop():
    """A crosstalk ranging in the trusted window early in a straight, then the first
    ranging of the wall ahead once it is known (a half-size cell leaves room for one or
    two before the stop is placed): the stop is placed by the wall's rangings alone,
    at its reading's distance on. In a median with the early one, the stop was put 66
    mm behind a half-size mouse, which drove back into the last cell, and its map slid
    a cell (japan2024hef, contest world, seed 3: 402 wrong walls, NO PATH)."""
    firmware, straight = _straight_before_a_known_wall(cells=3)
    front_at_centre_mm = firmware.sensing.front_at_centre_mm
    straight.front_rangings = [(50, 0.02), (100, 0.30)]  # crosstalk, then the wall
    firmware._front_correction(straight, travelled=0.305)
    assert straight.stop_m == pytest.approx(0.30 + (100 - front_at_centre_mm) / 1000)
    straight.front_rangings.append((90, 0.31))  # the next: the median of the two
    firmware._front_correction(straight, travelled=0.315)
    assert straight.stop_m == pytest.approx(0.305 + (95 - front_at_centre_mm) / 1000)


def test_a_front_ranging_taken_cells_before_does_not_place_the_stop_even_alone():
    """A crosstalk ranging early in a straight is the only front ranging trusted when
    the wall ahead becomes known, three cells on (the wall beyond plausible range until
    then, the rangings since lost or untrusted): it is not of that wall, and the stop
    stays where the encoders put it. Its mark put the stop 0.24 m behind a half-size
    mouse, which drove back along the straight and was lost (japan2010hes, contest
    world, seed 9). A ranging taken since, within FRONT_MARK_SPAN_CELLS of the mouse,
    places it."""
    firmware, straight = _straight_before_a_known_wall(cells=4)
    front_at_centre_mm = firmware.sensing.front_at_centre_mm
    straight.front_rangings = [(56, 0.047)]
    firmware._front_correction(straight, travelled=0.32)
    assert straight.stop_m == 0.5
    straight.front_rangings.append((200, 0.31))
    firmware._front_correction(straight, travelled=0.32)
    assert straight.stop_m == pytest.approx(0.31 + (200 - front_at_centre_mm) / 1000)


def test_the_front_ranging_of_a_known_wall_ahead_takes_an_along_error_out():
    """A corridor of four cells. Back at rest in the goal, the mouse is moved 45 mm on
    (as a turn may leave it, unknown to its odometry). Driving home, the front sensor
    ranges the start cell's far wall, which it knows: the cells are moved along the
    straight to within the deadband (a tenth of a cell, 18 mm), so the start cell is
    entered where its sense point truly is, not 45 mm early."""
    from mousesim.maze import NORTH, SOUTH

    def walls(c, d):
        return not ((d == NORTH and c[1] < 3) or (d == SOUTH and c[1] > 0))
    maze = Maze.from_cell_walls(1, 4, walls, start=(0, 0), goals=((0, 3),))
    firmware = firmware_for(maze)
    mouse = KinematicMouse(maze)
    readings, moved, entered_at = mouse.readings(), False, None
    sense_offset_m = firmware.sensing.sense_offset_m
    while mouse.t < 30 and entered_at is None:
        t = firmware.telemetry()
        if t.phase == RETURN and not moved:
            mouse.y, moved = mouse.y - 0.045, True  # 45 mm on, facing south
        command = firmware.loop(readings)
        if moved and firmware.odometry.cell == (0, 0):
            entered_at = mouse.y
        readings = mouse.step(command)
    assert firmware.along_resyncs >= 1
    assert entered_at == pytest.approx(CELL - sense_offset_m, abs=0.1 * CELL + 0.004)


def _corridor_maze():
    """A corridor north from the start to the goal."""
    from mousesim.maze import EAST, NORTH, SOUTH, WEST

    return Maze.from_cell_walls(1, 6, lambda c, d: d in (EAST, WEST) or (c, d) in (
        ((0, 0), SOUTH), ((0, 5), NORTH)), start=(0, 0), goals=((0, 5),))


class HeldOnTheWayMouse(KinematicMouse):
    """The kinematic mouse held, nose at ``block_y``, the first ``holds`` times it drives
    north across it (something it cannot see: a post knocked out of line), its wheels
    stalled while it pushes on; backing off frees it."""

    NOSE_M = 0.060

    def __init__(self, maze, block_y, holds):
        super().__init__(maze)
        self.block_y, self.holds, self._held = block_y, holds, False

    def step(self, command):
        before = (self.x, self.y, self.yaw, list(self.angle))
        readings = super().step(command)
        if command.pwm_left < 0 and command.pwm_right < 0 and self._held:
            self._held, self.holds = False, self.holds - 1
        nose_y = self.y + self.NOSE_M * math.sin(self.yaw)
        nose_before = before[1] + self.NOSE_M * math.sin(before[2])
        if self.holds > 0 and nose_before <= self.block_y < nose_y:
            self.x, self.y, self.yaw, self.angle = before
            self.w, self._held = [0.0, 0.0], True
            readings = self.readings()
        return readings


@pytest.mark.parametrize("holds", [1, 1000])
def test_a_wall_inferred_from_a_stall_is_doubted_once_when_there_is_no_path(holds):
    """Held on the only way on, past the cell's centre, the stall watch believes a wall
    there: with no path, that wall is forgotten and the mouse tries again. Held once,
    the mission completes; held every time, the wall believed again is not doubted a
    second time, and the mouse stops, reporting NO PATH, rather than pushing at it
    until the time limit."""
    maze = _corridor_maze()
    firmware = firmware_for(maze)
    mouse = HeldOnTheWayMouse(maze, block_y=3 * CELL - 0.02, holds=holds)
    _, _, cells = fly(maze, firmware, seconds=120, mouse=mouse)
    assert firmware.stalls >= 1 and firmware.walls_doubted == 1
    if holds == 1:
        assert firmware.phase == DONE, firmware.message
        assert len(cells) - 1 == maze.shortest_path_length()
    else:
        assert firmware.phase == FAILED and firmware.message == "NO PATH"
        assert firmware.stalls == 2 and mouse.t < 30


@pytest.mark.parametrize("by_the_walls", [True, False])
def test_a_heading_believed_askew_is_put_right_by_the_side_walls(by_the_walls):
    """The encoder heading 3 degrees off the mouse's (a turn's slip), and the nudge on
    the centre line switched off: driving along the corridor, each cell's walls show
    the mouse's angle to them, and the believed heading comes back to the true one
    before the goal. Without the walls' slope it stays 3 degrees off."""
    maze = _corridor_maze()
    firmware = firmware_for(maze, heading_trust=0.0)
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    command = firmware.loop(readings)
    firmware.odometry.theta += math.radians(3)
    if not by_the_walls:
        firmware.steering.wall_heading.ranged = lambda *args: 0.0
    while not firmware.goal_reached and mouse.t < 10:
        readings = mouse.step(command)
        command = firmware.loop(readings)
    believed = firmware.odometry.pose()[2]
    off_deg = abs(math.degrees(math.remainder(believed - mouse.yaw, 2 * math.pi)))
    if by_the_walls:
        assert firmware.steering.wall_heading.corrections >= 3 and off_deg < 0.3
    else:
        assert off_deg == pytest.approx(3.0, abs=0.3)


class SlippingTurns(KinematicMouse):
    """Each turn leaves the mouse a little anticlockwise of what its wheels turned, the
    same way whichever way it turns (in MuJoCo's contest world the tyres slip so, a few
    hundredths of a degree a turn beyond what the walls fit)."""

    def __init__(self, maze, slip: float):
        super().__init__(maze)
        self.slip = slip
        """Radians of slip per radian turned."""

    def step(self, command):
        yaw = self.yaw
        readings = super().step(command)
        self.yaw += self.slip * abs(self.yaw - yaw)
        return readings


def staircase(size: int) -> list:
    """The cells of a staircase from (0, 0) to (size - 1, size - 1): a step north, a step
    east, and so on."""
    cells = [(0, 0)]
    while cells[-1] != (size - 1, size - 1):
        x, y = cells[-1]
        cells.append((x, y + 1) if len(cells) % 2 else (x + 1, y))
    return cells


def corridor_maze(cells: list) -> Maze:
    """One corridor through ``cells``, from the first to the goal, the last."""
    from mousesim.maze import EAST, NORTH, SOUTH, WEST

    opening = set()
    for (x0, y0), (x1, y1) in zip(cells, cells[1:]):
        there, back = {(0, 1): (NORTH, SOUTH), (1, 0): (EAST, WEST),
                       (0, -1): (SOUTH, NORTH), (-1, 0): (WEST, EAST)}[x1 - x0, y1 - y0]
        opening |= {((x0, y0), there), ((x1, y1), back)}
    return Maze.from_cell_walls(max(x for x, _ in cells) + 1, max(y for _, y in cells) + 1,
                                lambda c, d: (c, d) not in opening,
                                start=cells[0], goals=(cells[-1],))


def test_a_staircase_is_raced_on_its_walls_whatever_the_turns_leave_of_the_heading():
    """A staircase of one-cell steps, each turn slipping 0.3% of its angle anticlockwise
    whichever way it turns, more than a step's walls can fit: the speedrun drives its
    steps as the search does, steered on the walls with the front wall placing each
    turn, and keeps within 20 mm of the centre line on every step (19 mm at worst, out
    of a turn that the heading left some degrees off). Steered through the heading at
    the speedrun's ramps, as its longer straights are, it was 46 mm off on a step."""
    cells = staircase(7)
    maze = corridor_maze(cells)
    firmware = MouseFirmware(firmware_config(maze))
    mouse = SlippingTurns(maze, slip=0.003)
    readings, worst = mouse.readings(), 0.0
    steps = set(cells[2:-2])  # the first run and the last are straights of the speedrun's own
    for _ in range(round(400.0 / mouse.dt)):
        command = firmware.loop(readings)
        t = firmware.telemetry()
        if t.phase == WAIT:
            mouse.button_until = mouse.t + 0.05
        if t.phase == RACE and t.sub_state == "srDriving" and mouse.cell in steps:
            x, y = mouse.cell
            across = mouse.x - (x + 0.5) * CELL if t.heading in "NS" else mouse.y - (y + 0.5) * CELL
            worst = max(worst, abs(across))
        if t.phase in (DONE, FAILED):
            break
        readings = mouse.step(command)
    assert t.phase == DONE and mouse.cell == cells[-1]
    assert worst < 0.02
