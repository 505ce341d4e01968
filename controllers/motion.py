"""The motion layer: a queue of moves, driven to PWM each control period.

Whoever plans (the FSM while exploring, the speedrun plan, or another planner)
fills the queue with moves and reads back when it has run dry:

- :class:`Straight`: on from a cell centre, to a stop, into a smooth turn, or
  open-ended until told where to end (:meth:`Motion.stop_at`,
  :meth:`Motion.turn_at`); steered by the wall-centering and encoder PIDs;
- :class:`SmoothTurn`: a quarter turn at speed, its heading following an
  :class:`~controllers.profile.ArcProfile` of the distance driven;
- :class:`Spin`: a turn in place to a cardinal heading; :class:`Celebration` a
  timed spin that ends on a whole turn;
- :class:`BackOff`: straight back a given distance, slowly, off a wall it was
  blocked by.

A move that ends at speed hands its PWM to the next one in the same period (a
straight to its smooth turn, a smooth turn to the straight after it); a move
that ends at rest settles first. Motion also times its turns and measures the
cruise speed, for the proof's time budget (:class:`MotionStats`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from .balance import BALANCE_SETTLE_CELLS, MotorBalance
from .config import (
    ARC_HELD_FACTOR,
    ARC_KD_S,
    ARC_MAX_LENGTHS,
    ARC_SETTLED_DEG,
    ARC_SETTLED_RAD_S,
    BACK_OFF_MAX_S,
    CELEBRATION_BRAKE_TURN,
    CRUISE_AVERAGING,
    CRUISE_RAMP_FACTOR,
    FIRST_SPIN_GUESS_S,
    OPEN_ENDED_RAD,
    RATE_WINDOW_SAMPLES,
    SETTLE_S,
    STOP_TOLERANCE_M,
    STOPPED_WHEEL_RAD_S,
    FirmwareConfig,
)
from .hal import PWM_MAX, Readings
from .odometry import Odometry
from .profile import ArcProfile, BrakingCurve, RateWindow
from .sensing import WallSensing
from .steering import Steering

PWM = tuple[int, int]


@dataclass
class MotionStats:
    """What motion has measured of the mouse's pace, for the proof's time budget."""

    longest_spin_s: float = FIRST_SPIN_GUESS_S
    """The longest in-place turn so far (s); a guess until the first one is timed."""
    spins_timed: int = 0
    longest_arc_s: float = 0.0
    """The longest smooth turn so far (s)."""
    cruise_rad_s_per_pwm: float = 0.0
    """Wheel speed per PWM above speed_offset_pwm, measured cruising at the DRIVE base
    PWM."""
    cruise_samples: int = 0

    def time_spin(self, seconds: float) -> None:
        self.longest_spin_s = max(seconds, self.longest_spin_s) if self.spins_timed else seconds
        self.spins_timed += 1

    def sample_cruise(self, rad_s_per_pwm: float) -> None:
        self.cruise_rad_s_per_pwm += CRUISE_AVERAGING * (rad_s_per_pwm - self.cruise_rad_s_per_pwm)
        self.cruise_samples += 1


@dataclass
class Straight:
    """Straight on from a cell centre (or from where the last turn left the mouse)."""

    max_pwm: int
    accel: float
    """Ramp from rest, PWM per second."""
    decel_mps2: float | None = None
    """Braking into its smooth turn or to its stop (m/s²); None: the config's
    ``decel_mps2``."""
    end_m: float | None = None
    """Distance from the centre it starts at to the centre it ends at; None: on until
    told (:meth:`Motion.stop_at`, :meth:`Motion.turn_at`)."""
    into_turn: bool = False
    """At ``end_m`` the next move, a smooth turn, takes over at speed: no stop."""
    turn_pwm: int | None = None
    """The PWM that smooth turn is entered at, braked to by where it begins; None: the
    search's (``search_turn_pwm``)."""
    search: bool = True
    """A search straight (DRIVE, not SPEEDRUN): its cruise speed is measured."""
    by_heading: bool = False
    """Steered through the heading, the walls only ranging the lateral estimate (a
    speedrun straight long enough to run faster than the wall PID's gains are for:
    :meth:`Steering.update`); else by the wall PID. Either way the walls' slope fits
    the heading."""
    from_m: float = 0.0
    """How far past a cell centre it starts (half a cell from a cell boundary)."""
    ref: tuple[int, int] = (0, 0)
    t0: float = 0.0
    stop_m: float | None = None
    """Where it stops, from its start."""
    turn_m: float | None = None
    """Where the smooth turn after it takes over, from its start."""
    next_sense_m: float = 0.0
    """Distance at which the next cell boundary (plus the sense offset) is crossed."""
    front_rangings: list[tuple[int, float]] = field(default_factory=list)
    """The fresh front readings (mm) on this straight in the range trusted to place its
    end, each with the distance travelled at the middle of its ranging window (the
    part averages over it)."""
    last_front_m: float | None = None
    """The distance travelled at the last fresh front ranging: where the part's next
    ranging window began."""
    along_errors: list[float] = field(default_factory=list)
    """The latest fresh front rangings' errors along the straight beyond the deadband
    (m, + the cells lie further on), in a row."""
    driven: bool = False
    """It has driven a period. It hands over to its smooth turn only after that: the
    planner counts the cells between periods, and a straight that a long turn left the
    mouse past would otherwise end unseen, its cell never counted."""
    handover_pwm: int | None = None
    hurry_pwm: int | None = None
    """Through a known run (:meth:`Motion.hurry`): the PWM it speeds up to, above
    ``max_pwm``; None: at ``max_pwm``."""
    hurry_until_m: float = 0.0
    """Where, from its start, it is back at ``max_pwm``'s speed."""
    hurry_t0: float = 0.0

    def start(self, m: Motion, handover_pwm: int | None) -> None:
        odo, cfg = m.odometry, m.config
        ahead, m.ahead_m = m.ahead_m, 0.0
        self.next_sense_m = cfg.geometry.cell_m / 2 + m.sensing.sense_offset_m - ahead
        if self.from_m:
            self.next_sense_m -= self.from_m
        if self.end_m is not None:
            if self.into_turn:
                self.turn_m = self.end_m - ahead - m.turn_size_m
            else:
                self.stop_m = self.end_m - ahead
        rolling = handover_pwm is not None
        # out of a smooth turn, the ramp goes on from the turn's PWM
        self.t0 = odo.t - (handover_pwm - cfg.min_pwm) / self.accel if rolling else odo.t
        if not rolling:
            m.speed_window.clear()
        self.ref = odo.encoders
        odo.place_along(ahead + self.from_m)
        odo.lateral.start_straight()
        m.steering.start_straight()

    def shift_cells(self, odometry: Odometry, delta_m: float) -> None:
        """The cells lie ``delta_m`` further along the straight than the odometry put
        them: its sense points, its stop or turn and the end of its hurry move with
        them."""
        odometry.move_along(-delta_m)
        self.next_sense_m += delta_m
        if self.stop_m is not None:
            self.stop_m += delta_m
        if self.turn_m is not None:
            self.turn_m += delta_m
        if self.hurry_pwm is not None:
            self.hurry_until_m += delta_m

    def drive(self, m: Motion, readings: Readings, dt: float) -> PWM | None:
        odo, cfg = m.odometry, m.config
        r = cfg.geometry.wheel_radius_m
        travelled = odo.travelled(self.ref)
        if self.turn_m is not None and travelled >= self.turn_m and self.driven:
            self.handover_pwm = self.max_pwm
            return None
        self.driven = True
        odo.lateral.dead_reckon(travelled)
        speed = m.wheel_speed(travelled / odo.m_per_count)
        base = min(self.max_pwm, cfg.min_pwm + self.accel * (odo.t - self.t0))
        if self.hurry_pwm is not None:
            base = self._hurried(m, travelled, speed)
        cruising = (self.search and self.max_pwm == cfg.base_pwm and self.hurry_pwm is None
                    and odo.t - self.t0
                    > CRUISE_RAMP_FACTOR * (cfg.base_pwm - cfg.min_pwm) / self.accel)
        if cruising and self.stop_m is None and self.turn_m is None:
            m.stats.sample_cruise(speed / (cfg.base_pwm - cfg.speed_offset_pwm))
            m.cruising = travelled >= m.balance_settle_m
        decel, brake = cfg.decel_mps2 / r, None
        if self.decel_mps2 is not None:  # the braking torque, so the PWM below the EMF, scales
            decel, brake = self.decel_mps2 / r, cfg.brake_pwm * self.decel_mps2 / cfg.decel_mps2
        turn_pwm = cfg.search_turn_pwm if self.turn_pwm is None else self.turn_pwm
        if self.turn_m is not None and self.max_pwm > turn_pwm:
            # brake to the smooth turn's speed by where it begins
            end_speed = cfg.wheel_speed_at(turn_pwm)
            base = min(base, m.braking.pwm(base, (self.turn_m - travelled) / r, speed,
                                           decel, end_speed=end_speed, brake_pwm=brake))
        if self.stop_m is not None:
            approach = m.braking.pwm(base, (self.stop_m - travelled) / r, speed, decel,
                                     brake_pwm=brake)
            if approach is None:
                return None if m.settled() else (0, 0)
            base = approach
        encoders, ref = odo.encoders, self.ref
        diff = (encoders[1] - ref[1]) - (encoders[0] - ref[0])
        steer = m.steering.update(readings, dt, diff, speed * r, lambda: m.sensing.clear_of_posts(
            travelled, self.next_sense_m, speed * r), travelled, by_heading=self.by_heading)
        return _pwm(base - steer), _pwm(base + steer)

    def _hurried(self, m: Motion, travelled: float, speed: float) -> float:
        """The base PWM through a known run: up the speedrun's ramp from ``max_pwm``
        (or from rest, whichever is lower) to ``hurry_pwm``, braking at the speedrun's
        braking to ``max_pwm``'s speed by ``hurry_until_m``; past it, ``max_pwm``."""
        odo, cfg = m.odometry, m.config
        if travelled >= self.hurry_until_m:
            self.hurry_pwm = None
            return min(self.max_pwm, cfg.min_pwm + self.accel * (odo.t - self.t0))
        r = cfg.geometry.wheel_radius_m
        profile = cfg.speedrun_profile()
        ramp = min(self.hurry_pwm, cfg.min_pwm + self.accel * (odo.t - self.t0),
                   self.max_pwm + cfg.pwm_rate_for(profile.accel_mps2) * (odo.t - self.hurry_t0))
        end_speed = cfg.wheel_speed_at(self.max_pwm)
        return m.braking.pwm(ramp, (self.hurry_until_m - travelled) / r, speed,
                             profile.decel_mps2 / r, end_speed=end_speed,
                             brake_pwm=cfg.brake_pwm * profile.decel_mps2 / cfg.decel_mps2)


@dataclass
class SmoothTurn:
    """A smooth quarter turn at speed (``turn`` 1 right, 3 left), from ``turn_size_m``
    before a cell centre on the old centre line to as far past it on the new one."""

    turn: int
    direction: int = 0
    """+1 anticlockwise (left), -1 clockwise (right)."""
    theta0: float = 0.0
    """The cardinal heading it turns from."""
    max_pwm: int | None = None
    """Base PWM it turns at, at most; None: the search's (``search_turn_pwm``)."""
    pwm: int = 0
    """Base PWM in the turn."""
    t0: float = 0.0
    ref: tuple[int, int] = (0, 0)
    handover_pwm: int | None = None

    def start(self, m: Motion, handover_pwm: int | None) -> None:
        odo, cfg = m.odometry, m.config
        self.direction = 1 if self.turn == 3 else -1
        self.theta0 = odo.cardinal(odo.heading)
        cap = cfg.search_turn_pwm if self.max_pwm is None else self.max_pwm
        self.pwm = min(cap if handover_pwm is None else handover_pwm, cap)
        self.t0, self.ref = odo.t, odo.encoders
        m.yaw_window.clear()
        m.ahead_m = m.turn_size_m + odo.lateral.ahead_after_turn(self.turn)

    def held(self, m: Motion) -> bool:
        """Under way for longer than a turn takes (``Motion.arc_held_s``): wedged."""
        return m.odometry.t - self.t0 > m.arc_held_s

    def drive(self, m: Motion, readings: Readings, dt: float) -> PWM | None:
        """The turn's wheel speeds as feedforward (looking ahead by the motors' lag), and
        a PD on how far the heading, and its rate, lag the profile's. Past the profile's
        end it holds the new heading until the turning has died down."""
        odo, cfg, profile = m.odometry, m.config, m.arc_profile
        r = cfg.geometry.wheel_radius_m
        travelled = odo.travelled(self.ref)
        speed = max(0.0, m.wheel_speed(travelled / odo.m_per_count)) * r
        turned = (odo.theta - self.theta0) * self.direction
        yaw_rate = m.yaw_window.rate(odo.t, turned)
        lag = profile.angle(travelled) - turned
        lag_rate = speed * profile.curvature(travelled) - yaw_rate
        settled = abs(lag) < math.radians(ARC_SETTLED_DEG) and abs(lag_rate) < ARC_SETTLED_RAD_S
        if travelled >= profile.length_m and (
                settled or travelled > ARC_MAX_LENGTHS * profile.length_m):
            odo.turned(self.turn)
            m.ahead_m += travelled - profile.length_m
            m.stats.longest_arc_s = max(m.stats.longest_arc_s, odo.t - self.t0)
            self.handover_pwm = self.pwm
            return None
        curvature = profile.curvature(travelled + speed * cfg.geometry.turn_lag_s)
        differential = speed / r * curvature * cfg.geometry.track_m / 2  # wheel rad/s
        counts = 2 * odo.counts_per_rad  # count difference per radian
        steer = self.direction * (cfg.pwm_per_wheel_rad_s * differential
                                  + cfg.enc_kp * counts * lag
                                  + ARC_KD_S * cfg.enc_kp * counts * lag_rate)
        return _pwm(self.pwm - steer), _pwm(self.pwm + steer)


@dataclass
class Spin:
    """Turn in place: ``turn`` 1 right, 2 around, 3 left (quarter turns clockwise).

    The turn ends on the cardinal heading by the encoders' reckoning, so that it
    also takes out what heading error the last move left."""

    turn: int
    eighth: int = 0
    """1: end an eighth of a turn clockwise of that cardinal heading (a diagonal), for
    planners that turn by 45 degrees; the odometry's cardinal heading is the one
    ``turn`` reaches."""
    direction: int = 0
    """+1 anticlockwise (left), -1 clockwise (right)."""
    target_counts: float | None = None
    """Counts per wheel to turn; None while a celebration spins open-ended."""
    max_pwm: int = 0
    t0: float = 0.0
    ref: tuple[int, int] = (0, 0)
    counts_per_rad: float = 0.0
    handover_pwm: int | None = field(default=None, init=False)

    def start(self, m: Motion, handover_pwm: int | None) -> None:
        odo = m.odometry
        target = odo.cardinal((odo.heading + self.turn) % 4)
        if self.eighth:
            target -= self.eighth * math.pi / 4
        angle = math.remainder(target - odo.theta, 2 * math.pi)
        if self.turn == 2 and angle > 0:  # turn around clockwise, whatever the error
            angle -= 2 * math.pi
        if self.eighth or not self.turn:  # to or from a diagonal: no corridor to line up on
            odo.lateral.offset_m, m.ahead_m = None, 0.0
        else:
            m.ahead_m = odo.lateral.ahead_after_turn(self.turn)
        self._begin(m, 1 if angle > 0 else -1, abs(angle) * odo.counts_per_rad,
                    m.config.turn_pwm)

    def _begin(self, m: Motion, direction: int, target_counts: float | None,
               max_pwm: int) -> None:
        m.speed_window.clear()
        self.direction, self.target_counts, self.max_pwm = direction, target_counts, max_pwm
        self.t0, self.ref = m.odometry.t, m.odometry.encoders
        self.counts_per_rad = m.odometry.counts_per_rad

    def remaining_rad(self, progress: float, t: float) -> float:
        """Body radians still to turn at ``t``, after ``progress`` counts per wheel."""
        return (self.target_counts - progress) / self.counts_per_rad

    def _wheel_progress(self, m: Motion) -> tuple[int, int]:
        """Counts each wheel has turned the way of the spin since it began."""
        encoders = m.odometry.encoders
        return ((encoders[0] - self.ref[0]) * -self.direction,
                (encoders[1] - self.ref[1]) * self.direction)

    def drive(self, m: Motion, readings: Readings, dt: float) -> PWM | None:
        odo, cfg = m.odometry, m.config
        d_left, d_right = self._wheel_progress(m)
        progress = (d_left + d_right) / 2
        remaining_rad = self.remaining_rad(progress, odo.t)
        g = cfg.geometry
        wheel_per_body = g.track_m / 2 / g.wheel_radius_m
        speed = m.wheel_speed(progress)
        peak = min(self.max_pwm, cfg.min_pwm + cfg.accel_pwm_per_s * (odo.t - self.t0))
        base = m.braking.pwm(peak, remaining_rad * wheel_per_body, speed,
                             cfg.turn_decel_rad_s2 * wheel_per_body)
        if base is None:
            return None if m.settled() else (0, 0)
        balance = cfg.turn_balance_kp * (d_right - d_left)
        return (_pwm(-self.direction * (base + balance)),
                _pwm(self.direction * (base - balance)))

    def finish(self, m: Motion) -> None:
        m.stats.time_spin(m.odometry.t - self.t0)
        m.odometry.turned(self.turn)


@dataclass
class Celebration(Spin):
    """Spin anticlockwise for half of ``seconds``, then back clockwise as far. What
    the encoders miscount per turn of a spin (tyre scrub, one wheel a little larger)
    is a heading error of some degrees after a few turns one way; spun back, it comes
    out again, and the mouse leaves on the heading it came in on."""

    turn: int = 0
    seconds: float = 0.0
    until: float = 0.0
    back: bool = False
    """Spinning back clockwise."""

    def start(self, m: Motion, handover_pwm: int | None) -> None:
        self.until = m.odometry.t + self.seconds / 2
        self._begin(m, 1, None, m.config.celebration_pwm)

    def remaining_rad(self, progress: float, t: float) -> float:
        if self.target_counts is not None:
            return super().remaining_rad(progress, t)
        if t >= self.until:  # half the time: brake, from the next period
            self.target_counts = progress + CELEBRATION_BRAKE_TURN * 2 * math.pi * (
                self.counts_per_rad)
        return OPEN_ENDED_RAD

    def drive(self, m: Motion, readings: Readings, dt: float) -> PWM | None:
        pwm = super().drive(m, readings, dt)
        if pwm is None and not self.back:  # spun out: as far back
            self.back = True
            self._begin(m, -1, self.target_counts, m.config.celebration_pwm)
            pwm = super().drive(m, readings, dt)
        return pwm

    def held(self, m: Motion) -> bool:
        """A wall holds the mouse (it stopped off the centre of the open goal, where no
        wall centres it): spinning out, it stops there and spins back as far, the way
        it came; True. Spinning back already, False: it is wedged."""
        if self.back:
            return False
        self.target_counts = sum(self._wheel_progress(m)) / 2
        return True

    def finish(self, m: Motion) -> None:
        pass  # not timed as a turn; back on the heading it started on


@dataclass
class BackOff:
    """Straight back ``distance_m`` at ``pwm``, the wheels held to equal counts, and
    stop; within BACK_OFF_MAX_S whether it got there or not."""

    distance_m: float
    pwm: int
    ref: tuple[int, int] = (0, 0)
    t0: float = 0.0
    handover_pwm: int | None = field(default=None, init=False)

    def start(self, m: Motion, handover_pwm: int | None) -> None:
        self.ref, self.t0 = m.odometry.encoders, m.odometry.t
        m.speed_window.clear()
        m.odometry.lateral.offset_m = None  # it may have slewed against the wall

    def drive(self, m: Motion, readings: Readings, dt: float) -> PWM | None:
        odo, cfg = m.odometry, m.config
        d_left = self.ref[0] - odo.encoders[0]
        d_right = self.ref[1] - odo.encoders[1]
        if ((d_left + d_right) / 2 * odo.m_per_count >= self.distance_m
                or odo.t - self.t0 > BACK_OFF_MAX_S):
            return None if m.settled() else (0, 0)
        # the wheel that has gone further back is slowed, the other sped up
        balance = cfg.turn_balance_kp * (d_right - d_left)
        return _pwm(-(self.pwm + balance)), _pwm(-(self.pwm - balance))


class Motion:
    """The queue of moves and what they share: the odometry, the wall sensing, the
    steering PIDs, the braking curve and the speed measurements."""

    def __init__(self, config: FirmwareConfig, odometry: Odometry, sensing: WallSensing,
                 steering: Steering):
        self.config, self.odometry, self.sensing, self.steering = (
            config, odometry, sensing, steering)
        g = config.geometry
        self.turn_size_m = config.search_turn_radius_cells * g.cell_m
        self.arc_profile = ArcProfile(self.turn_size_m) if self.turn_size_m else None
        """The smooth quarter turn's profile; None when turns are in place."""
        self.turn_speed = config.wheel_speed_at(config.search_turn_pwm)
        """Wheel speed (rad/s) a search's smooth turn is entered at."""
        self.race_turn_pwm = config.speedrun_turn_pwm(
            self.arc_profile.peak_curvature if self.arc_profile else 0.0)
        """The PWM the speedrun's smooth turns are entered at."""
        self.arc_held_s = (ARC_HELD_FACTOR * ARC_MAX_LENGTHS * self.arc_profile.length_m
                           / (self.turn_speed * g.wheel_radius_m)
                           if self.arc_profile and self.turn_speed > 0 else math.inf)
        """A smooth turn under way this long is held (ARC_HELD_FACTOR)."""
        self.braking = BrakingCurve(
            offset_pwm=config.speed_offset_pwm, pwm_per_rad_s=config.pwm_per_wheel_rad_s,
            speed_kp=config.speed_kp, brake_pwm=config.brake_pwm,
            tolerance_rad=STOP_TOLERANCE_M / g.wheel_radius_m,
            stopped_rad_s=STOPPED_WHEEL_RAD_S, lag_s=g.motor_lag_s)
        self.speed_window = RateWindow(RATE_WINDOW_SAMPLES)
        self.yaw_window = RateWindow(RATE_WINDOW_SAMPLES)
        self._counts_per_rev = g.counts_per_wheel_rev
        self.stats = MotionStats()
        self.balance = (MotorBalance(config.speed_offset_pwm) if config.learn_motor_balance
                        else None)
        self.cruising = False
        """This period's move is a search straight cruising, settled: its counts measure
        the motors."""
        self.balance_settle_m = BALANCE_SETTLE_CELLS * g.cell_m
        self.current: Straight | SmoothTurn | Spin | None = None
        self.queue: deque = deque()
        self.ahead_m = 0.0
        """How far past the cell centre the next straight starts (set by a turn)."""
        self._settle_since: float | None = None
        self._settle_counts = (0, 0)

    # -- the queue -----------------------------------------------------------------

    @property
    def idle(self) -> bool:
        """No move under way and none queued."""
        return self.current is None

    def run(self, *moves) -> None:
        """Queue ``moves``; the first starts now if nothing is under way."""
        self.queue.extend(moves)
        if self.current is None:
            self._start_next(None)

    def clear(self) -> None:
        """Drop every move: the motors stop."""
        self.current = None
        self.queue.clear()

    def stop_at(self, distance_m: float) -> None:
        """The open-ended straight under way stops ``distance_m`` from its start."""
        self.current.stop_m = distance_m

    def turn_at(self, centre_m: float, turn: int, then: Straight) -> None:
        """The open-ended straight under way turns smoothly (``turn`` 1 right, 3 left)
        round the cell centre ``centre_m`` from its start, and ``then`` follows."""
        self.current.turn_m = centre_m - self.turn_size_m
        self.queue.extend((SmoothTurn(turn), then))

    def hurry(self, until_m: float, pwm: int) -> None:
        """The open-ended straight under way speeds up to ``pwm`` through a known run
        and is back at its own speed by ``until_m`` from its start; a hurry under way
        goes on to the new end."""
        straight = self.current
        if straight.hurry_pwm is None:
            straight.hurry_t0 = self.odometry.t
        straight.hurry_pwm, straight.hurry_until_m = pwm, until_m

    def stop_instead_of_turning(self, centre_m: float) -> None:
        """The straight under way stops at the cell centre ``centre_m`` from its start
        instead of turning smoothly round it: the turn, and what was to follow it, are
        dropped."""
        self.current.turn_m = None
        self.current.stop_m = centre_m
        self.queue.clear()

    def place_end(self, centre_m: float) -> None:
        """The straight under way ends (a stop, or the start of its smooth turn) by the
        cell centre ``centre_m`` from its start, as a front ranging placed it."""
        straight = self.current
        if straight.turn_m is not None:
            straight.turn_m = centre_m - self.turn_size_m
        else:
            straight.stop_m = centre_m

    def _start_next(self, handover_pwm: int | None) -> None:
        if self.queue:
            self.current = self.queue.popleft()
            self.current.start(self, handover_pwm)

    # -- each control period ---------------------------------------------------------

    def update(self, readings: Readings, dt: float) -> PWM:
        """The motors' PWM for this period, trimmed for the motors' balance. A move that
        ends at speed hands over to the next, driven in the same period; one that ends
        at rest leaves the motors off for this period while the next starts."""
        odo, balance = self.odometry, self.balance
        if balance is not None:
            balance.observe(odo.encoders, odo.t)
        self.cruising = False
        pwm = self._drive(readings, dt)
        if balance is None:
            return pwm
        return balance.command(pwm, odo.encoders, odo.t, self.cruising)

    def _drive(self, readings: Readings, dt: float) -> PWM:
        """The move under way's PWM for this period, untrimmed."""
        while self.current is not None:
            pwm = self.current.drive(self, readings, dt)
            if pwm is not None:
                return pwm
            done, self.current = self.current, None
            handover = done.handover_pwm
            if handover is None:
                finish = getattr(done, "finish", None)
                if finish is not None:
                    finish(self)
                self._settle_since = None
            self._start_next(handover)
            if handover is None:
                break
        return 0, 0

    @property
    def motor_gains(self) -> tuple[float, float]:
        """The motors' measured gains (left, right) the duties are trimmed for."""
        return self.balance.gains if self.balance is not None else (1.0, 1.0)

    def wheel_speed(self, progress_counts: float) -> float:
        """Wheel speed (rad/s) along the move, from the last few periods' counts."""
        counts_per_s = self.speed_window.rate(self.odometry.t, progress_counts)
        return counts_per_s * 2 * math.pi / self._counts_per_rev

    def settled(self) -> bool:
        """On the mark: the encoders have stood still for SETTLE_S."""
        odo = self.odometry
        if self._settle_since is None or odo.encoders != self._settle_counts:
            self._settle_since = odo.t
            self._settle_counts = odo.encoders
            return False
        return odo.t - self._settle_since >= SETTLE_S


def _pwm(value: float) -> int:
    """A duty as the motor driver takes it: a whole number within ±PWM_MAX."""
    duty = round(value)
    return PWM_MAX if duty > PWM_MAX else -PWM_MAX if duty < -PWM_MAX else duty
