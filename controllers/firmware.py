"""The mouse firmware, section by section as the design describes it.

``setup()`` initializes the maze memory; every ``loop()`` then runs, in the
design's order:

1. Check SW41: pressed while IDLE, back at the start with the goal found,
   starts the SPEEDRUN.
2. Update wall tracking: on entering a cell (decided by the forward encoder
   counts) log its walls if it was unvisited, check whether it is a goal cell,
   and decide the next move by floodfill.
3. Update the PIDs: the wall-centering PID from the side ToF sensors, then the
   encoder PID on the count difference.
4. Motor control by FSM state: IDLE, DRIVE, ROTATE, SPEEDRUN (with its own
   srTurning and srDriving). A turn is in place (spinLeft/spinRight) where the
   mouse must stop anyway; a quarter turn on the way, exploring or racing, is a
   smooth one at speed (ROTATE or srTurning while it lasts).
5. Update the OLED: state, cardinal direction, goal found.

It sees only :class:`~controllers.hal.Readings` and returns a
:class:`~controllers.hal.Command`; distances are metres inside, millimetres
only where the readings arrive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .hal import PWM_MAX, Command, Readings, Telemetry
from .pid import PID
from .strategies import DEFAULT_STRATEGY, Leg, legs, unproven_cells
from .wallmap import HEADING_NAMES, UNREACHABLE, Cell, WallMap, step

IDLE, DRIVE, ROTATE, SPEEDRUN = "IDLE", "DRIVE", "ROTATE", "SPEEDRUN"
SR_TURNING, SR_DRIVING = "srTurning", "srDriving"

# Mission phases, as the firmware sees its own progress.
EXPLORE, CELEBRATE, RETURN, WAIT, RACE, DONE, FAILED = (
    "explore", "celebrate", "return", "wait", "speedrun", "done", "failed")


@dataclass(frozen=True, kw_only=True)
class Geometry:
    """What the builder hard-codes: the contest's maze and the mouse's own dimensions."""

    maze_width: int = 16
    maze_height: int = 16
    start: tuple[int, int] = (0, 0)
    start_heading: int = 0
    """0 north, 1 east, 2 south, 3 west."""
    goals: tuple[tuple[int, int], ...] = ((7, 7), (7, 8), (8, 7), (8, 8))
    cell_m: float = 0.180
    wall_thickness_m: float = 0.012
    contest_time_s: float = 600.0
    """The contest's time for the whole mission: a proof gives way to the return and
    the speedrun when they would no longer fit."""
    wheel_radius_m: float = 0.016
    """Rolling radius as calibrated on a measured straight (a loaded tyre rolls a
    little smaller than it measures)."""
    track_m: float = 0.074
    counts_per_wheel_rev: float = 240.0
    front_sensor_x_m: float = 0.060
    """Front ToF ahead of the wheel axle."""
    side_sensor_x_m: float = 0.034
    side_sensor_y_m: float = 0.028
    """Side ToF sensors off the centre line."""


@dataclass(frozen=True, kw_only=True)
class FirmwareConfig:
    """Tunable firmware parameters. PWM in analogWrite counts, distances in metres."""

    strategy: str = DEFAULT_STRATEGY
    """Exploration strategy: as-raced, revised or proven."""
    base_pwm: int = 70
    """DRIVE base PWM (about 0.4 m/s search speed)."""
    speedrun_pwm: int = 110
    """SPEEDRUN base PWM: higher, below where the tyres slip at the chosen ramp."""
    turn_pwm: int = 55
    """Peak PWM of an in-place turn."""
    min_pwm: int = 22
    """Smallest PWM that still moves the mouse (the gearbox dead band)."""
    accel_pwm_per_s: float = 600.0
    """DRIVE ramp from standstill, PWM per second."""
    speedrun_accel_pwm_per_s: float = 450.0
    """SPEEDRUN ramp: slow enough to keep the wheels from slipping."""
    decel_mps2: float = 1.5
    """Deceleration before a stop (m/s²), gentle enough that braking does not skid."""
    turn_decel_rad_s2: float = 40.0
    """Angular deceleration at the end of a turn (rad/s²)."""
    pwm_per_wheel_rad_s: float = 2.6
    """Motor calibration: PWM per rad/s of steady wheel speed (above min_pwm)."""
    speed_kp: float = 4.0
    """PWM per rad/s of wheel speed below or above the braking curve."""
    brake_pwm: float = 35.0
    """Largest PWM below the back-EMF when braking, so that the tyres keep their grip."""
    wall_kp: float = 900.0
    """Wall-centering PID: PWM per metre of lateral offset."""
    wall_ki: float = 0.0
    wall_kd: float = 40.0
    """PWM per metre/second of lateral drift."""
    wall_limit_pwm: float = 25.0
    heading_trust: float = 0.02
    """Share of the encoder heading's error taken out per side ranging while centred
    between two walls."""
    wall_pid_speed_mps: float = 0.4
    """Speed the wall PID gains are for (in a 180 mm cell; half that in a half-size maze)."""
    enc_kp: float = 1.5
    """Encoder PID: PWM per count of left/right difference."""
    enc_ki: float = 4.0
    enc_kd: float = 0.02
    enc_limit_pwm: float = 25.0
    turn_balance_kp: float = 1.0
    """PWM per count of difference between the wheels in a turn."""
    max_steer_deg: float = 8.0
    """Largest heading error the wall-centering PID may steer into: beyond it a large
    offset after a turn would swing the mouse into the opposite wall."""
    sense_offset_cells: float = 0.14
    """How far past a cell boundary (in cells) the walls of the new cell are read."""
    front_reliable_mm: int = 40
    """Closest front reading trusted to correct a stop: the VL53L0X scatters below ~30 mm."""
    search_turn_radius_cells: float = 0.30
    """Size (in cells) of the smooth quarter turns (exploring, returning and racing):
    each starts this far before the cell centre and ends this far past it; 0 stops at
    the centre and turns in place instead. The curvature eases in and out, so the
    tightest radius is about 0.8 of this. The turn must start after the sense point;
    a smaller turn keeps the inner wheel further from the corner post."""
    search_turn_pwm: int = 70
    """Base PWM of a smooth turn, at most the DRIVE base: the heading has to follow the
    turn's curvature through the motors' lag."""
    celebration_s: float = 5.0
    celebration_pwm: int = 40
    geometry: Geometry = field(default_factory=Geometry)

    def __post_init__(self) -> None:
        legs(self.strategy)  # a ValueError that names the valid strategies
        for name in ("base_pwm", "speedrun_pwm", "turn_pwm", "min_pwm", "celebration_pwm",
                     "search_turn_pwm"):
            value = getattr(self, name)
            if not 0 < value <= PWM_MAX:
                raise ValueError(f"{name} must be within 1..255, not {value}")
        if self.min_pwm >= min(self.base_pwm, self.turn_pwm, self.search_turn_pwm):
            raise ValueError("min_pwm must be below base_pwm, turn_pwm and search_turn_pwm")
        for name in ("accel_pwm_per_s", "speedrun_accel_pwm_per_s", "decel_mps2",
                     "turn_decel_rad_s2", "pwm_per_wheel_rad_s", "max_steer_deg"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive")
        if not 0 <= self.sense_offset_cells < 0.5:
            raise ValueError("sense_offset_cells must be within 0..0.5")
        size = self.search_turn_radius_cells * self.geometry.cell_m
        if size and not (self.geometry.track_m / 2 < 1 / ArcProfile(size).peak_curvature
                         and size <= (0.5 - self.sense_offset_cells) * self.geometry.cell_m):
            raise ValueError("search_turn_radius_cells must be 0, or large enough that the "
                             "inner wheel keeps rolling forwards and within "
                             "0.5 - sense_offset_cells")


@dataclass
class _Straight:
    """A straight move from the segment start: stop at ``stop_m`` or keep going."""

    ref: tuple[int, int]
    t0: float
    max_pwm: int
    accel: float
    stop_m: float | None
    next_cell_m: float
    """Distance at which the next cell boundary (plus the sense offset) is crossed."""
    front_ranging: tuple[int, float] | None = None
    """The last fresh front reading (mm) on this straight in the range trusted to place
    a stop, and the distance travelled when it was taken."""
    arc_m: float | None = None
    """Distance at which a smooth quarter turn (``arc_turn``) takes over from the straight."""
    arc_turn: int = 0


@dataclass
class _Spin:
    ref: tuple[int, int]
    t0: float
    direction: int
    """+1 anticlockwise (left), -1 clockwise (right)."""
    target_counts: float | None
    """Counts per wheel to turn; None while a celebration spin runs open-ended."""
    max_pwm: int
    celebration: bool = False


class ArcProfile:
    """A smooth quarter turn that ends ``size_m`` ahead and ``size_m`` aside of where it
    starts: the curvature ramps up over the first ``EASE`` of the way, holds, and
    ramps down over the last, so that the wheels' speeds change without a step."""

    EASE = 0.25

    def __init__(self, size_m: float):
        lo, hi = 1e-3, 1e4  # peak curvature (1/m): bisect on the forward displacement
        for _ in range(50):
            self._set(math.sqrt(lo * hi))
            steps = 200
            ds = self.length_m / steps
            forward = sum(math.cos(self.angle((i + 0.5) * ds)) * ds for i in range(steps))
            lo, hi = (self.peak_curvature, hi) if forward > size_m else (lo, self.peak_curvature)

    def _set(self, peak_curvature: float) -> None:
        self.peak_curvature = peak_curvature
        self.length_m = math.pi / 2 / peak_curvature / (1 - self.EASE)
        self.ease_m = self.EASE * self.length_m

    def curvature(self, s: float) -> float:
        """Curvature (1/m) after ``s`` metres."""
        if not 0 <= s <= self.length_m:
            return 0.0
        return self.peak_curvature * min(1.0, s / self.ease_m, (self.length_m - s) / self.ease_m)

    def angle(self, s: float) -> float:
        """Heading change (rad) after ``s`` metres: the curvature's integral."""
        k, length, ease = self.peak_curvature, self.length_m, self.ease_m
        s = max(0.0, min(length, s))
        if s <= ease:
            return k * s * s / (2 * ease)
        if s <= length - ease:
            return k * ease / 2 + k * (s - ease)
        return math.pi / 2 - k * (length - s) ** 2 / (2 * ease)


@dataclass
class _Arc:
    """A smooth quarter turn at speed: the heading follows the distance driven."""

    ref: tuple[int, int]
    direction: int
    """+1 anticlockwise (left), -1 clockwise (right)."""
    theta0: float
    """The cardinal heading it turns from."""
    pwm: int
    """Base PWM in the turn."""
    t0: float


class MouseFirmware:
    """The firmware of the design's mouse. ``setup`` then ``loop`` each control period."""

    MOTOR_LAG_S = 0.06
    """About the time the wheels take to follow a PWM step: a smooth turn's feedforward
    looks this far ahead."""
    ARC_KD_S = 0.05
    """A smooth turn's heading-rate gain, relative to its heading gain (seconds)."""

    def __init__(self, config: FirmwareConfig | None = None):
        self.setup(config or FirmwareConfig())

    # -- setup -----------------------------------------------------------------

    def setup(self, config: FirmwareConfig) -> None:
        self.config = config
        g = self.geometry = config.geometry
        self.walls = WallMap(g.maze_width, g.maze_height)
        self.goals = tuple(tuple(c) for c in g.goals)
        self.goal_set = set(self.goals)
        self.legs = legs(config.strategy)
        self.leg_index = 0
        self.state = IDLE
        self.sr_state = ""
        self.phase = EXPLORE
        self.cell: Cell = tuple(g.start)
        self.heading = g.start_heading
        self.goal_reached = False
        self.message = ""
        self.turn_log: list[tuple[Cell, str]] = []
        self.planned_path: tuple[Cell, ...] = ()
        self.flood: list[list[int]] | None = None
        self.cell_moves = 0
        self.proof_given_up = False
        """The proof leg ended for want of time, not because the path was proven."""
        self.longest_spin_s = 1.0
        """The longest in-place turn so far (s); a guess until the first one is timed."""
        self._spins_timed = 0
        self.longest_arc_s = 0.0
        """The longest smooth turn so far (s)."""
        self.cruise_rad_s_per_pwm = 0.0
        """Wheel speed per PWM above min_pwm, measured cruising at the DRIVE base PWM
        (averaged)."""
        self._cruise_samples = 0
        self.sense_offset_m = config.sense_offset_cells * g.cell_m
        self.turn_size_m = config.search_turn_radius_cells * g.cell_m
        self.arc_profile = ArcProfile(self.turn_size_m) if self.turn_size_m else None
        self.m_per_count = 2 * math.pi * g.wheel_radius_m / g.counts_per_wheel_rev
        self.counts_per_rad = (g.track_m / 2) / self.m_per_count
        cell_mm = g.cell_m * 1000
        half_passage_mm = (g.cell_m - g.wall_thickness_m) / 2 * 1000
        self.side_nominal_mm = half_passage_mm - g.side_sensor_y_m * 1000
        self.side_wall_mm = self.side_nominal_mm + cell_mm / 2
        self.side_centering_mm = self.side_nominal_mm + cell_mm / 4
        front_at_sense_mm = (cell_mm - g.wall_thickness_m * 500
                             - (self.sense_offset_m + g.front_sensor_x_m) * 1000)
        self.front_wall_mm = front_at_sense_mm + cell_mm / 2
        self.front_at_centre_mm = half_passage_mm - g.front_sensor_x_m * 1000
        self.wall_pid = PID(config.wall_kp, config.wall_ki, config.wall_kd,
                            output_limit=config.wall_limit_pwm,
                            integral_limit=config.wall_limit_pwm / 2)
        self.enc_pid = PID(config.enc_kp, config.enc_ki, config.enc_kd,
                           output_limit=config.enc_limit_pwm,
                           integral_limit=config.enc_limit_pwm / 2)
        self.encoders = (0, 0)
        self.theta = 0.0
        """Heading (rad, anticlockwise) since the start, integrated from the encoders."""
        self.t = 0.0
        self._last_t: float | None = None
        self._first_loop = True
        self._straight: _Straight | None = None
        self._progress_history: list[tuple[float, float]] = []
        self._spin: _Spin | None = None
        self._arc: _Arc | None = None
        self._yaw_history: list[tuple[float, float]] = []
        self._after_arc = None
        """What follows the smooth turn: given its PWM, begins the next straight."""
        self._after_stop: list = []
        self._settle_since: float | None = None
        self._last_side: tuple[int, int] | None = None
        self._last_side_t = 0.0
        self._side_mode = ""
        self._wall_steer = 0.0
        self._enc_target = 0.0
        self._last_front: int | None = None
        self._front_fresh = False
        self._speedrun_runs: list[tuple[int, int]] = []
        self._lateral: float | None = None
        """Offset from the corridor's centre line (m, + left): ranged from the side walls,
        dead-reckoned from the encoders in between; None until ranged since the last turn."""
        self._lateral_travelled = 0.0
        self._lateral_unranged_m = 0.0
        """How far the mouse has driven since the lateral offset was last ranged."""
        self._ahead_m = 0.0
        """How far past the cell centre the next straight starts (set by a turn)."""
        self._celebrate_until: float | None = None

    # -- the loop ----------------------------------------------------------------

    def loop(self, readings: Readings) -> Command:
        self.t = readings.t_ms / 1000
        dt = self.t - self._last_t if self._last_t is not None else 0.002
        dt = dt if dt > 0 else 0.002
        self._last_t = self.t
        # Heading from the encoders: the count difference turns the mouse.
        d_left = readings.encoders[0] - self.encoders[0]
        d_right = readings.encoders[1] - self.encoders[1]
        self.theta = self.theta + (d_right - d_left) / 2 / self.counts_per_rad
        self.encoders = readings.encoders
        # The ToF parts update every 20 to 33 ms and hold their value in between: a
        # changed value is a fresh ranging, taken now.
        front = readings.tof_mm.get("front")
        self._front_fresh = front != self._last_front
        self._last_front = front
        if self._first_loop:
            self._first_loop = False
            self._log_walls(readings, at_centre=True)
            self._decide_at_centre()

        # 1. SW41
        if readings.button and self.state == IDLE and self.goal_reached and self.phase == WAIT:
            self._start_speedrun()

        # 2. wall tracking: a new cell by the forward encoder counts
        if self.state in (DRIVE, SPEEDRUN) and self._straight is not None:
            self._track_cells(readings)

        # 3. PIDs, 4. motors by state
        left, right = self._motors(readings, dt)

        # 5. OLED
        return Command(pwm_left=left, pwm_right=right, oled=self.oled_lines())

    def oled_lines(self) -> tuple[str, ...]:
        state = self.state if self.state != SPEEDRUN else f"{SPEEDRUN} {self.sr_state}"
        lines = (state, f"dir {HEADING_NAMES[self.heading]}",
                 "goal: found" if self.goal_reached else "goal: not yet")
        return (*lines, self.message) if self.message else lines

    # -- cells and walls -----------------------------------------------------------

    def _track_cells(self, readings: Readings) -> None:
        s = self._straight
        travelled = self._travelled(s.ref)
        front = readings.tof_mm.get("front")
        low, high = self._front_window_mm()
        if self._front_fresh and front is not None and low < front < high:
            s.front_ranging = (front, travelled)
        if self.state == DRIVE and (s.stop_m is not None or s.arc_m is not None):
            self._front_correction()
        if travelled < s.next_cell_m:
            return
        s.next_cell_m += self.geometry.cell_m
        ahead = step(self.cell, self.heading)
        if not self.walls.contains(ahead):
            # the counts say it drove through the outer wall: it is lost
            self._fail("LOST")
            return
        self.cell = ahead
        self.cell_moves += 1
        if self.state == SPEEDRUN:  # no wall logging: the path is planned
            return
        if self.cell not in self.walls.visited:
            self._log_walls(readings, at_centre=False)
        if self.cell in self.goal_set and not self.goal_reached:
            self.goal_reached = True
        self._decide_on_entry(travelled)

    def _log_walls(self, readings: Readings, at_centre: bool) -> None:
        """logCurrentWalls: the current cell's front, left and right walls from the ToF."""
        tof = readings.tof_mm
        front_limit = (self.front_at_centre_mm + self.geometry.cell_m * 500 if at_centre
                       else self.front_wall_mm)
        h = self.heading
        if "front" in tof:
            self.walls.set_wall(self.cell, h, tof["front"] < front_limit)
        if "left" in tof:
            self.walls.set_wall(self.cell, (h + 3) % 4, tof["left"] < self.side_wall_mm)
        if "right" in tof:
            self.walls.set_wall(self.cell, (h + 1) % 4, tof["right"] < self.side_wall_mm)
        if not at_centre:  # it came in from behind
            self.walls.set_wall(self.cell, (h + 2) % 4, False)
        self.walls.visited.add(self.cell)

    # -- decisions -------------------------------------------------------------------

    @property
    def leg(self) -> Leg | None:
        return self.legs[self.leg_index] if self.leg_index < len(self.legs) else None

    def _targets(self, leg: Leg) -> set[Cell]:
        if leg.target == "goal":
            return self.goal_set
        if leg.target == "start":
            return {tuple(self.geometry.start)}
        return unproven_cells(self.walls, tuple(self.geometry.start), self.goals)

    def _next_direction(self) -> int | None | str:
        """The direction to go from the current cell, ``"arrived"``, or None without a path.

        Moves on to the next leg as legs end (a proof leg ends when nothing is
        left to prove)."""
        while True:
            leg = self.leg
            if leg is None:
                return "arrived"
            self.phase = RETURN if leg.target == "start" else EXPLORE
            targets = self._targets(leg)
            if leg.target == "proof" and targets and self._out_of_time():
                self.proof_given_up = True
                targets = set()
            if leg.target == "proof" and not targets:
                self.leg_index += 1
                continue
            if self.cell in targets and leg.target != "proof":
                return "arrived"
            self.flood = self.walls.flood(targets, leg.optimistic)
            if self.flood[self.cell[0]][self.cell[1]] >= UNREACHABLE:
                return None
            return self.walls.best_direction(self.cell, self.heading, self.flood, leg.optimistic)

    def _out_of_time(self) -> bool:
        """Would the way home and a speedrun still fit in the contest's time after
        exploring one more cell? The way home at the mission's own pace so far (time
        per cell move, turns and celebration included) with a margin, the speedrun by
        its planned path, and 10 s to spare."""
        if self.cell_moves < 10:
            return False
        g = self.geometry
        start = tuple(g.start)
        home = self.walls.flood([start], False)[self.cell[0]][self.cell[1]]
        run = self.walls.path(start, g.start_heading, self.goals, optimistic=False)
        if home >= UNREACHABLE or run is None:
            return False  # no known way yet: exploring is the only way on
        per_cell = self.t / self.cell_moves
        # the speedrun's estimate errs long already; the pace home may differ from the
        # pace so far
        needed = (home + 1) * per_cell * 1.15 + self._speedrun_estimate(run) + 10.0
        return self.t + needed > g.contest_time_s

    def _speedrun_estimate(self, path: list[Cell]) -> float:
        """Seconds a speedrun along ``path`` takes: each straight run accelerating and
        braking at the speedrun's rates between rest or the turns' speed and its
        cruise speed, and the longest turn timed so far at each corner (smooth, or in
        place when the speedrun turns in place). The speeds are the ones measured
        cruising at the base PWM, scaled to the PWM."""
        cfg, g = self.config, self.geometry
        moves = [next(d for d in range(4) if step(a, d) == b) for a, b in zip(path, path[1:])]
        if not moves:
            return 0.0
        runs: list[int] = []  # cells per straight run
        for before, move in zip([None, *moves], moves):
            if move == before:
                runs[-1] += 1
            else:
                runs.append(1)
        per_pwm = (self.cruise_rad_s_per_pwm if self._cruise_samples >= 200 else
                   1 / cfg.pwm_per_wheel_rad_s) * g.wheel_radius_m  # m/s per PWM
        cruise = (cfg.speedrun_pwm - cfg.min_pwm) * per_pwm
        accel = cfg.speedrun_accel_pwm_per_s * per_pwm
        smooth = self.arc_profile is not None
        corner = (cfg.search_turn_pwm - cfg.min_pwm) * per_pwm if smooth else 0.0
        turn_s = self.longest_arc_s if smooth else self.longest_spin_s
        total = turn_s * (len(runs) - 1) + 0.1 * len(runs)  # corners, and settling
        if moves[0] != g.start_heading:
            total += self.longest_spin_s
        for i, cells in enumerate(runs):
            first, last = i == 0, i == len(runs) - 1
            distance = cells * g.cell_m - self.turn_size_m * smooth * ((not first) + (not last))
            total += _trapezoid_s(distance, 0.0 if first else corner, 0.0 if last else corner,
                                  cruise, accel, cfg.decel_mps2)
        return total

    def _decide_on_entry(self, travelled: float) -> None:
        """In a new cell while driving: carry straight on, or stop at its centre."""
        direction = self._next_direction()
        if direction == self.heading:
            return
        s = self._straight
        centre_m = travelled + self.geometry.cell_m / 2 - self.sense_offset_m
        turn = (direction - self.heading) % 4 if isinstance(direction, int) else 0
        if turn in (1, 3) and self.arc_profile:
            self._log_turn(turn)
            s.arc_m, s.arc_turn = centre_m - self.turn_size_m, turn
            self._after_arc = lambda pwm: self._begin_straight(
                self.config.base_pwm, self.config.accel_pwm_per_s, None, rolling_pwm=pwm)
            return
        s.stop_m = centre_m
        self._after_stop = [self._decide_at_centre]

    def _decide_at_centre(self) -> None:
        """Stopped at a cell centre: arrive, turn, or drive on."""
        direction = self._next_direction()
        if direction is None:
            self._fail("NO PATH")
            return
        if direction == "arrived":
            self._arrive()
            return
        self._turn_then_drive(direction)

    def _turn_then_drive(self, direction: int) -> None:
        turn = (direction - self.heading) % 4
        if turn == 0:
            self._begin_straight(self.config.base_pwm, self.config.accel_pwm_per_s, None)
            return
        self._log_turn(turn)
        self._begin_spin(turn, then=lambda: self._begin_straight(
            self.config.base_pwm, self.config.accel_pwm_per_s, None))

    def _log_turn(self, turn: int) -> None:
        if self.phase in (EXPLORE, RETURN):
            self.turn_log.append((self.cell, {1: "right", 2: "around", 3: "left"}[turn]))

    def _arrive(self) -> None:
        leg = self.leg
        if leg is None:
            self._finish_search()
            return
        self.leg_index += 1
        if leg.target == "goal":
            self.goal_reached = True
        if leg.celebrate:
            self.phase = CELEBRATE
            self._celebrate()
            return
        if leg.target == "start" and self.leg is None:
            self._finish_search()
            return
        self._decide_at_centre()

    def _celebrate(self) -> None:
        self._celebrate_until = self.t + self.config.celebration_s
        self._progress_history = []
        self._spin = _Spin(ref=self.encoders, t0=self.t, direction=1, target_counts=None,
                           max_pwm=self.config.celebration_pwm, celebration=True)
        self.state = ROTATE
        self._after_stop = [self._decide_at_centre]

    def _finish_search(self) -> None:
        """Back at the start: face the start heading, then wait IDLE for SW41."""
        turn = (self.geometry.start_heading - self.heading) % 4
        if turn:
            self._begin_spin(turn, then=self._wait_for_button)
        else:
            self._wait_for_button()

    def _wait_for_button(self) -> None:
        self.state = IDLE
        self.phase = WAIT
        self.planned_path = tuple(self.walls.path(tuple(self.geometry.start), self.heading,
                                                  self.goals, optimistic=False) or ())
        self.message = "press SW41" if self.planned_path else "NO PATH"
        if not self.planned_path:
            self._fail("NO PATH")

    def _fail(self, message: str) -> None:
        self.state = IDLE
        self.phase = FAILED
        self.message = message
        self._straight = self._spin = self._arc = None

    # -- speedrun ------------------------------------------------------------------------

    def _start_speedrun(self) -> None:
        path = self.walls.path(tuple(self.geometry.start), self.heading, self.goals,
                               optimistic=False)
        if not path:
            self._fail("NO PATH")
            return
        self.planned_path = tuple(path)
        runs: list[tuple[int, int]] = []
        for a, b in zip(path, path[1:]):
            d = next(d for d in range(4) if step(a, d) == b)
            if runs and runs[-1][0] == d:
                runs[-1] = (d, runs[-1][1] + 1)
            else:
                runs.append((d, 1))
        self._speedrun_runs = runs
        self.state = SPEEDRUN
        self.phase = RACE
        self.message = ""
        self._next_speedrun_run()

    def _next_speedrun_run(self, rolling_pwm: int | None = None) -> None:
        """The next straight run of the planned path; ``rolling_pwm`` when it follows a
        smooth turn, already facing its way."""
        if not self._speedrun_runs:
            self.state = IDLE
            self.sr_state = ""
            self.phase = DONE
            self.message = "speedrun done"
            return
        direction, cells = self._speedrun_runs.pop(0)
        turn = (direction - self.heading) % 4
        c = self.geometry.cell_m
        cfg = self.config

        def drive(rolling_pwm: int | None = None) -> None:
            self.state = SPEEDRUN
            self.sr_state = SR_DRIVING
            if self._speedrun_runs and self.arc_profile:
                # on at speed into a smooth turn before the run's last cell centre
                ahead = self._ahead_m
                self._begin_straight(cfg.speedrun_pwm, cfg.speedrun_accel_pwm_per_s, None,
                                     keep_state=True, rolling_pwm=rolling_pwm)
                s = self._straight
                s.arc_m = cells * c - ahead - self.turn_size_m
                s.arc_turn = (self._speedrun_runs[0][0] - direction) % 4
                self._after_arc = lambda pwm: self._next_speedrun_run(rolling_pwm=pwm)
                return
            # from a centre to the centre of the run's last cell, braking in time
            self._begin_straight(cfg.speedrun_pwm, cfg.speedrun_accel_pwm_per_s, cells * c,
                                 keep_state=True, rolling_pwm=rolling_pwm)
            self._after_stop = [self._next_speedrun_run]

        if turn and rolling_pwm is None:
            self.sr_state = SR_TURNING
            self._begin_spin(turn, then=drive, keep_state=True)
        else:
            drive(rolling_pwm)

    # -- motion primitives -------------------------------------------------------------

    def _travelled(self, ref: tuple[int, int]) -> float:
        counts = ((self.encoders[0] - ref[0]) + (self.encoders[1] - ref[1])) / 2
        return counts * self.m_per_count

    def _begin_straight(self, max_pwm: int, accel: float, stop_m: float | None,
                        keep_state: bool = False, rolling_pwm: int | None = None) -> None:
        """Drive straight from a cell centre (or ``_ahead_m`` past it); out of a smooth
        turn, the ramp starts at ``rolling_pwm`` instead of from rest."""
        if not keep_state:
            self.state = DRIVE
        ahead, self._ahead_m = self._ahead_m, 0.0
        first_boundary = self.geometry.cell_m / 2 + self.sense_offset_m - ahead
        if stop_m is not None:
            stop_m -= ahead
        rolling = rolling_pwm is not None
        t0 = self.t - (rolling_pwm - self.config.min_pwm) / accel if rolling else self.t
        if not rolling:
            self._progress_history = []
        self._straight = _Straight(ref=self.encoders, t0=t0, max_pwm=max_pwm, accel=accel,
                                   stop_m=stop_m, next_cell_m=first_boundary)
        self._lateral_travelled = 0.0
        self._spin = self._arc = None
        self._enc_target = self._heading_target(0)
        self.enc_pid.reset()
        self.wall_pid.reset()
        self._side_mode = ""
        self._wall_steer = 0.0

    def _heading_target(self, diff: float) -> float:
        """The encoder PID's count-difference target that faces the cardinal heading,
        given the difference ``diff`` counted so far on this straight."""
        return diff + (self._cardinal(self.heading) - self.theta) * 2 * self.counts_per_rad

    def _cardinal(self, heading: int) -> float:
        """The encoder heading (rad) that faces ``heading`` (0 north .. 3 west)."""
        quarters = (heading - self.geometry.start_heading) % 4
        turns = round((self.theta + quarters * math.pi / 2) / (2 * math.pi))
        return -quarters * math.pi / 2 + 2 * math.pi * turns

    def _begin_spin(self, turn: int, then, keep_state: bool = False) -> None:
        """Turn in place: 1 right, 2 around, 3 left (quarter turns clockwise).

        The turn ends on the cardinal heading by the encoders' reckoning, so that
        it also takes out what heading error the last move left."""
        angle = math.remainder(self._cardinal((self.heading + turn) % 4) - self.theta,
                               2 * math.pi)
        if turn == 2 and angle > 0:  # turn around clockwise, whatever the error
            angle -= 2 * math.pi
        if not keep_state:
            self.state = ROTATE
        self._ahead_m = self._ahead_after_turn(turn)
        self._straight = None
        self._progress_history = []
        self._spin = _Spin(ref=self.encoders, t0=self.t, direction=1 if angle > 0 else -1,
                           target_counts=abs(angle) * self.counts_per_rad,
                           max_pwm=self.config.turn_pwm)

        def done() -> None:
            self.heading = (self.heading + turn) % 4
            then()

        self._after_stop = [done]

    def _ahead_after_turn(self, turn: int) -> float:
        """How far ahead of the cell centre a quarter turn puts the mouse along the new
        corridor, from its last lateral offset: left of the centre line is ahead
        turning left and behind turning right."""
        left_of_line, self._lateral = self._lateral, None
        if turn == 2 or left_of_line is None:
            return 0.0
        limit = 0.2 * self.geometry.cell_m
        left_of_line = max(-limit, min(limit, left_of_line))
        return left_of_line if turn == 3 else -left_of_line

    def _range_lateral(self, offset_m: float, mode: str) -> None:
        """A fresh side ranging of the offset from the centre line. One wall seen near
        where walls begin or end is often a ranging past a post: far off the estimate
        (or, with no estimate, far off the line), it is ignored; otherwise it is
        averaged in. Both walls seen is taken as it is."""
        limit = 0.2 * self.geometry.cell_m
        if abs(offset_m) > limit:
            return
        if mode == "both" or (self._lateral is None and abs(offset_m) < limit / 2):
            self._lateral = offset_m
        elif self._lateral is not None and abs(offset_m - self._lateral) < limit / 2:
            self._lateral += 0.5 * (offset_m - self._lateral)
        else:
            return
        self._lateral_unranged_m = 0.0

    def _sensors_clear_of_posts(self, s: _Straight) -> bool:
        """Are the side sensors well inside a cell? Near a cell boundary, where a wall
        may begin or end, their beams (25 degrees wide) catch the post's edge."""
        c = self.geometry.cell_m
        boundary = s.next_cell_m - self.sense_offset_m  # of the cell ahead, from the start
        along = (self._travelled(s.ref) + self.geometry.side_sensor_x_m - boundary) % c
        return 0.15 * c < along < 0.85 * c

    def _dead_reckon_lateral(self, travelled: float) -> None:
        moved, self._lateral_travelled = travelled - self._lateral_travelled, travelled
        if self._lateral is None:
            return
        self._lateral += moved * math.sin(self.theta - self._cardinal(self.heading))
        # a degree of heading error is 3 mm per cell: beyond two cells, the estimate
        # is worth less than none
        self._lateral_unranged_m += moved
        if self._lateral_unranged_m > 2 * self.geometry.cell_m:
            self._lateral = None

    def _begin_arc(self) -> None:
        """A smooth quarter turn at speed, from ``turn_size_m`` before the cell centre on
        the old centre line to as far past it on the new one."""
        s = self._straight
        turn = s.arc_turn
        if self.state == SPEEDRUN:
            self.sr_state = SR_TURNING
        else:
            self.state = ROTATE
        self._arc = _Arc(ref=self.encoders, direction=1 if turn == 3 else -1,
                         theta0=self._cardinal(self.heading),
                         pwm=min(s.max_pwm, self.config.search_turn_pwm), t0=self.t)
        self._yaw_history = []
        self._ahead_m = self.turn_size_m + self._ahead_after_turn(turn)
        self._straight = None

    def _front_correction(self) -> None:
        """Stopping, or turning, before a known front wall: trust the front ToF while it
        is in range.

        The mark is set from the last ranging and where the mouse was when it was
        taken, so that a ranging from just before the wall became known (a half-size
        cell leaves little room after the sense point) still counts."""
        s = self._straight
        if s.front_ranging is None or self.walls.wall(self.cell, self.heading) is not True:
            return
        front, travelled_then = s.front_ranging
        centre_m = travelled_then + (front - self.front_at_centre_mm) / 1000
        if s.arc_m is not None:
            s.arc_m = centre_m - self.turn_size_m
        else:
            s.stop_m = centre_m

    def _front_window_mm(self) -> tuple[float, float]:
        """Front readings trusted to place a stop: above the VL53L0X's unreliable range,
        and of the wall of this cell or the next."""
        low = max(self.front_at_centre_mm + 10, self.config.front_reliable_mm)
        return low, self.front_at_centre_mm + self.geometry.cell_m * 600

    def _motors(self, readings: Readings, dt: float) -> tuple[int, int]:
        if self.state == IDLE:
            return 0, 0
        if self._straight is not None:
            s = self._straight
            if s.arc_m is not None and self._travelled(s.ref) >= s.arc_m:
                self._begin_arc()
            else:
                return self._drive_straight(readings, dt)
        if self._arc is not None:
            return self._drive_arc(readings, dt)
        if self._spin is not None:
            return self._drive_spin(dt)
        return 0, 0

    def _wheel_speed(self, progress_counts: float) -> float:
        """Wheel speed (rad/s) along the current motion, from the last ~8 ms of counts."""
        history = self._progress_history
        history.append((self.t, progress_counts))
        if len(history) > 5:
            history.pop(0)
        t0, p0 = history[0]
        if self.t <= t0:
            return 0.0
        counts_per_s = (progress_counts - p0) / (self.t - t0)
        return counts_per_s * 2 * math.pi / self.geometry.counts_per_wheel_rev

    def _approach(self, cap_pwm: float, remaining_rad: float, speed: float,
                  decel_rad_s2: float, end_speed: float = 0.0) -> float | None:
        """PWM that brings a wheel to rest ``remaining_rad`` (wheel radians) ahead, or
        down to ``end_speed`` (rad/s) there.

        Tracks the braking curve ``w = sqrt(w_end² + 2 a d)``: feedforward from the
        motor calibration plus speed feedback, so that the mouse brakes actively
        instead of coasting on the motors' back-EMF; corrects an overshoot backwards.
        None once stopped on the mark."""
        cfg = self.config
        tolerance = 0.0008 / self.geometry.wheel_radius_m  # 0.8 mm at the tyre
        if end_speed:
            allowed = math.sqrt(end_speed ** 2 + 2 * decel_rad_s2 * max(0.0, remaining_rad))
        elif abs(remaining_rad) <= tolerance and abs(speed) < 1.0:
            return None
        else:
            allowed = math.copysign(math.sqrt(2 * decel_rad_s2 * abs(remaining_rad)),
                                    remaining_rad)
        pwm = (math.copysign(cfg.min_pwm, allowed) + cfg.pwm_per_wheel_rad_s * allowed
               + cfg.speed_kp * (allowed - speed))
        # Brake no harder than brake_pwm below the motor's back-EMF: beyond that the
        # wheels lock, skid, and the encoders stop counting distance.
        emf = cfg.pwm_per_wheel_rad_s * speed
        if speed > 0:
            pwm = max(pwm, emf - cfg.brake_pwm)
        elif speed < 0:
            pwm = min(pwm, emf + cfg.brake_pwm)
        return max(-cap_pwm, min(cap_pwm, pwm))

    def _stopped(self) -> bool:
        """Brake until the wheels have stood still for 20 ms."""
        if self._settle_since is None or self.encoders != self._settle_counts:
            self._settle_since = self.t
            self._settle_counts = self.encoders
            return False
        return self.t - self._settle_since >= 0.02

    def _finish_motion(self) -> None:
        spin = self._spin
        if spin is not None and not spin.celebration:
            took = self.t - spin.t0
            self.longest_spin_s = max(took, self.longest_spin_s) if self._spins_timed else took
            self._spins_timed += 1
        self._straight = self._spin = self._arc = None
        self._settle_since = None
        actions, self._after_stop = self._after_stop, []
        for action in actions:
            action()

    def _drive_straight(self, readings: Readings, dt: float) -> tuple[int, int]:
        s = self._straight
        cfg = self.config
        r = self.geometry.wheel_radius_m
        travelled = self._travelled(s.ref)
        self._dead_reckon_lateral(travelled)
        speed = self._wheel_speed(travelled / self.m_per_count)
        base = min(s.max_pwm, cfg.min_pwm + s.accel * (self.t - s.t0))
        cruising = (self.state == DRIVE and s.max_pwm == cfg.base_pwm
                    and self.t - s.t0 > 2 * (cfg.base_pwm - cfg.min_pwm) / s.accel)
        if cruising and s.stop_m is None and s.arc_m is None:
            # cruising: what wheel speed the base PWM gives, for the proof's time budget
            per_pwm = speed / (cfg.base_pwm - cfg.min_pwm)
            self.cruise_rad_s_per_pwm += 0.01 * (per_pwm - self.cruise_rad_s_per_pwm)
            self._cruise_samples += 1
        if s.arc_m is not None and s.max_pwm > cfg.search_turn_pwm:
            # brake to the smooth turn's speed by where it begins
            turn_speed = (cfg.search_turn_pwm - cfg.min_pwm) / cfg.pwm_per_wheel_rad_s
            base = min(base, self._approach(base, (s.arc_m - travelled) / r, speed,
                                            cfg.decel_mps2 / r, end_speed=turn_speed))
        if s.stop_m is not None:
            approach = self._approach(base, (s.stop_m - travelled) / r, speed,
                                      cfg.decel_mps2 / r)
            if approach is None:
                if self._stopped():
                    self._finish_motion()
                return 0, 0
            base = approach
        steer = self._steering(readings, dt, s, speed * r)
        return _pwm(base - steer), _pwm(base + steer)

    def _steering(self, readings: Readings, dt: float, s: _Straight, speed_mps: float) -> float:
        """Wall-centering PID from the side ToF, then the encoder PID on the count difference.

        The wall PID's output shrinks in proportion above the search speed: a
        heading error moves the mouse sideways in proportion to its speed, so the
        same gains would overcorrect, and oscillate, on a fast speedrun straight."""
        tof = readings.tof_mm
        left, right = tof.get("left", 1 << 16), tof.get("right", 1 << 16)
        has_left, has_right = left < self.side_centering_mm, right < self.side_centering_mm
        nominal = self.side_nominal_mm
        if has_left and has_right:
            mode, offset_mm = "both", (right - left) / 2
        elif has_left:
            mode, offset_mm = "left", nominal - left
        elif has_right:
            mode, offset_mm = "right", right - nominal
        else:
            mode, offset_mm = "", 0.0
        diff = (self.encoders[1] - s.ref[1]) - (self.encoders[0] - s.ref[0])
        if mode != self._side_mode:
            self.wall_pid.reset()
            self._side_mode = mode
            self._wall_steer = 0.0
            self._last_side = None
            if not mode:
                # Walls gone: back to the cardinal heading. Holding the count difference
                # of the moment would keep whatever angle the wall PID was steering at,
                # and the mouse would drift sideways for the rest of the straight.
                self._enc_target = self._heading_target(diff)
                self.enc_pid.reset()
        if mode:
            if (left, right) != self._last_side:  # a fresh ranging: the ToF updates slowly
                since = self.t - self._last_side_t if self._last_side is not None else dt
                self._last_side = (left, right)
                self._last_side_t = self.t
                self._wall_steer = self.wall_pid.update(0.0, offset_mm / 1000, max(since, dt))
                if self._sensors_clear_of_posts(s):
                    self._range_lateral(offset_mm / 1000, mode)
                if mode == "both" and abs(offset_mm) < 0.02 * self.geometry.cell_m * 1000:
                    # centred between two walls: on average the mouse faces the
                    # corridor, so the encoder heading drifts back to it slowly
                    cardinal = self._cardinal(self.heading)
                    self.theta += self.config.heading_trust * (cardinal - self.theta)
            reference = self.config.wall_pid_speed_mps * self.geometry.cell_m / 0.180
            steer = self._wall_steer * min(1.0, reference / max(speed_mps, 1e-6))
            # steer > 0 turns left (anticlockwise): not beyond the steering limit
            error = self.theta - self._cardinal(self.heading)
            if abs(error) > math.radians(self.config.max_steer_deg) and steer * error > 0:
                return 0.0
            return steer
        return self.enc_pid.update(self._enc_target, diff, dt)

    def _drive_arc(self, readings: Readings, dt: float) -> tuple[int, int]:
        """The turn's wheel speeds as feedforward (looking ahead by the motors' lag), and
        a PD on how far the heading, and its rate, lag the profile's. Past the profile's
        end it holds the new heading until the turning has died down."""
        arc, profile, cfg = self._arc, self.arc_profile, self.config
        r = self.geometry.wheel_radius_m
        travelled = self._travelled(arc.ref)
        speed = max(0.0, self._wheel_speed(travelled / self.m_per_count)) * r
        turned = (self.theta - arc.theta0) * arc.direction
        history = self._yaw_history
        history.append((self.t, turned))
        if len(history) > 5:
            history.pop(0)
        (t0, turned0) = history[0]
        yaw_rate = (turned - turned0) / (self.t - t0) if self.t > t0 else 0.0
        lag = profile.angle(travelled) - turned
        lag_rate = speed * profile.curvature(travelled) - yaw_rate
        settled = abs(lag) < math.radians(1.5) and abs(lag_rate) < 0.5
        if travelled >= profile.length_m and (settled or travelled > 2 * profile.length_m):
            self.heading = (self.heading + (3 if arc.direction > 0 else 1)) % 4
            self._ahead_m += travelled - profile.length_m
            self.longest_arc_s = max(self.longest_arc_s, self.t - arc.t0)
            self._arc = None
            after, self._after_arc = self._after_arc, None
            after(arc.pwm)
            return self._drive_straight(readings, dt) if self._straight else (0, 0)
        curvature = profile.curvature(travelled + speed * self.MOTOR_LAG_S)
        differential = speed / r * curvature * self.geometry.track_m / 2  # wheel rad/s
        counts = 2 * self.counts_per_rad  # count difference per radian
        steer = arc.direction * (cfg.pwm_per_wheel_rad_s * differential
                                 + cfg.enc_kp * counts * lag
                                 + self.ARC_KD_S * cfg.enc_kp * counts * lag_rate)
        return _pwm(arc.pwm - steer), _pwm(arc.pwm + steer)

    def _drive_spin(self, dt: float) -> tuple[int, int]:
        spin = self._spin
        cfg = self.config
        d_left = (self.encoders[0] - spin.ref[0]) * -spin.direction
        d_right = (self.encoders[1] - spin.ref[1]) * spin.direction
        progress = (d_left + d_right) / 2
        if spin.target_counts is None:  # celebrating: spin until time, then to a whole turn
            if self.t >= self._celebrate_until:
                whole = 2 * math.pi * self.counts_per_rad
                spin.target_counts = math.ceil((progress + 0.25 * whole) / whole) * whole
            remaining_rad = 1e6
        else:
            remaining_rad = (spin.target_counts - progress) / self.counts_per_rad
        wheel_per_body = self.geometry.track_m / 2 / self.geometry.wheel_radius_m
        speed = self._wheel_speed(progress)
        peak = min(spin.max_pwm, cfg.min_pwm + cfg.accel_pwm_per_s * (self.t - spin.t0))
        base = self._approach(peak, remaining_rad * wheel_per_body, speed,
                              cfg.turn_decel_rad_s2 * wheel_per_body)
        if base is None:
            if self._stopped():
                self._finish_motion()
            return 0, 0
        balance = cfg.turn_balance_kp * (d_right - d_left)
        return (_pwm(-spin.direction * (base + balance)),
                _pwm(spin.direction * (base - balance)))

    # -- telemetry ---------------------------------------------------------------------

    def telemetry(self) -> Telemetry:
        return Telemetry(
            state=self.state,
            sub_state=self.sr_state,
            heading=HEADING_NAMES[self.heading],
            cell=self.cell,
            goal_found=self.goal_reached,
            phase=self.phase,
            walls=self.walls.snapshot(),
            flood=tuple(tuple(col) for col in self.flood) if self.flood else None,
            pid={"wall": self.wall_pid.terms(), "encoder": self.enc_pid.terms()},
            planned_path=self.planned_path,
            message=self.message,
        )


def _trapezoid_s(distance: float, v0: float, v1: float, v_max: float, accel: float,
                 decel: float) -> float:
    """Seconds to drive ``distance`` from speed ``v0`` to ``v1``, accelerating and
    braking at the given rates, no faster than ``v_max``."""
    v_max = max(v_max, v0, v1)
    d_up = (v_max ** 2 - v0 ** 2) / (2 * accel)
    d_down = (v_max ** 2 - v1 ** 2) / (2 * decel)
    cruise_s = (distance - d_up - d_down) / v_max
    if cruise_s < 0:  # too short to reach v_max: a peak in between
        v_max = math.sqrt(max(v0 ** 2, v1 ** 2, (2 * accel * decel * distance + decel * v0 ** 2
                                                  + accel * v1 ** 2) / (accel + decel)))
        cruise_s = 0.0
    return (v_max - v0) / accel + (v_max - v1) / decel + cruise_s


def _pwm(value: float) -> int:
    return int(max(-PWM_MAX, min(PWM_MAX, round(value))))
