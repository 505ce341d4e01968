"""Steering on a straight: the wall-centering PID, and the encoder PID where there are
no walls to centre on.

Between side walls the wall-centering PID steers on the offset from the
corridor's centre line, updated at each fresh side ranging (the ToF parts
update slowly); each ranging also corrects the odometry (the lateral offset, and
the heading while centred between two walls). Without side walls the encoder
PID holds the count difference that faces the cardinal heading, turned back
towards the centre line by the lateral offset while it is known: dead-reckoned
from the last walls, or placed by the lone posts the side sensors pass
(:class:`PostFixes`). The output is a PWM difference: positive turns left
(anticlockwise).
"""

from __future__ import annotations

import math

from .config import (
    CENTRED_CELLS,
    CLASSIC_CELL_M,
    LINE_LOOKAHEAD_CELLS,
    LINE_MAX_DEG,
    MM_PER_M,
    POST_FIX_MARGIN_CELLS,
    POST_FIX_RANGINGS,
    POST_FIX_SPAN_CELLS,
    FirmwareConfig,
)
from .hal import Readings
from .heading import WallHeading
from .odometry import Odometry
from .pid import PID
from .sensing import BOTH, LEFT, LEFT_WALL, NO_WALL, RIGHT, RIGHT_WALL, WallSensing

SLOWEST_SPEED_MPS = 1e-6
"""Speeds below this count as this, so that the wall PID's speed scaling stays finite."""


class Steering:
    """The two PIDs of a straight, and which of them steers."""

    def __init__(self, config: FirmwareConfig, odometry: Odometry, sensing: WallSensing):
        self.odometry, self.sensing = odometry, sensing
        self.wall_pid = PID(config.wall_kp, config.wall_ki, config.wall_kd,
                            output_limit=config.wall_limit_pwm,
                            integral_limit=config.wall_limit_pwm / 2)
        self.enc_pid = PID(config.enc_kp, config.enc_ki, config.enc_kd,
                           output_limit=config.enc_limit_pwm,
                           integral_limit=config.enc_limit_pwm / 2)
        g = config.geometry
        self.heading_trust = config.heading_trust
        self.centred_mm = CENTRED_CELLS * g.cell_m * MM_PER_M
        self.reference_speed_mps = config.wall_pid_speed_mps * g.cell_m / CLASSIC_CELL_M
        """The speed the wall PID's gains are for, in this maze's cells."""
        self.max_steer_rad = math.radians(config.max_steer_deg)
        self.wall_heading = WallHeading(g.cell_m, g.side_sensor_x_m)
        self.side_ranging_s = g.side_ranging_s
        self.side_rates = SideRates(g.side_ranging_s, sensing.side_centering_mm)
        self.posts = PostFixes(sensing, g.cell_m, g.side_ranging_s)
        self.line_lookahead_m = LINE_LOOKAHEAD_CELLS * g.cell_m
        self.line_max_rad = math.radians(LINE_MAX_DEG)
        self._last_each_side: dict[int, tuple[int, float] | None] = {LEFT: None, RIGHT: None}
        """Each side's last reading taken to the wall-heading fit, and when."""
        self._side_mode = NO_WALL
        self._wall_steer = 0.0
        self._enc_target = 0.0
        self._last_side: tuple[int, int] | None = None
        self._last_side_t = 0.0

    def start_straight(self) -> None:
        """A new straight: both PIDs start afresh, facing the cardinal heading."""
        self._enc_target = self._heading_target(0)
        self.enc_pid.reset()
        self.wall_pid.reset()
        self._side_mode = NO_WALL
        self._wall_steer = 0.0
        self.wall_heading.restart()
        self.posts.restart()
        self._last_each_side = {LEFT: None, RIGHT: None}

    def _offset_rate(self, mode: str) -> float:
        """How fast (m/s) the offset the wall PID steers on moves, from each wall's own
        rangings (0 while a wall it is ranged from has no rate yet)."""
        left, right = self.side_rates.rate[LEFT], self.side_rates.rate[RIGHT]
        if mode == BOTH:
            return (right - left) / 2 if left is not None and right is not None else 0.0
        if mode == LEFT_WALL:
            return -left if left is not None else 0.0
        return right if right is not None else 0.0

    def _back_to_line(self, seen_m: float | None = None) -> float:
        """The count difference, on top of the cardinal heading's, that heads the mouse
        back to the centre line: from the lateral estimate, or without one from the
        offset ``seen_m`` the walls in view give (nothing without either)."""
        odo = self.odometry
        offset = odo.lateral.offset_m
        if offset is None:
            offset = seen_m
        if offset is None:
            return 0.0
        limit = self.line_max_rad
        angle = max(-limit, min(limit, -math.atan2(offset, self.line_lookahead_m)))
        return angle * 2 * odo.counts_per_rad

    def _heading_target(self, diff: float) -> float:
        """The encoder PID's count-difference target that faces the cardinal heading,
        given the difference ``diff`` counted so far on this straight."""
        odo = self.odometry
        return diff + (odo.cardinal(odo.heading) - odo.theta) * 2 * odo.counts_per_rad

    def update(self, readings: Readings, dt: float, diff: int, speed_mps: float,
               clear_of_posts, travelled: float = 0.0, fit_heading: bool = True,
               by_heading: bool = False) -> float:
        """The PWM difference for this period: ``diff`` is the right-minus-left count
        difference on this straight (``travelled`` metres along it so far),
        ``clear_of_posts()`` whether a side ranging may correct the odometry,
        ``fit_heading`` whether the side walls' slope may correct the heading (a
        speedrun straight's too: its heading is all that steers it, and out of a
        staircase, whose steps are too short to fit, it was 5 degrees off, more than
        the heading back to the line makes up: taiwan2013hef, contest world, seed 1),
        ``by_heading`` whether the walls steer through the heading (a speedrun's).

        The wall PID's output shrinks in proportion above the search speed: a heading
        error moves the mouse sideways in proportion to its speed, so the same gains
        would overcorrect, and oscillate, on a fast speedrun straight. Even so, out of
        a turn 24 mm off the line at 1 m/s it swung 12 degrees either way and met the
        wall (uk1990f, contest world, seed 3). ``by_heading`` steers on the lateral
        estimate instead (the walls range it, the encoders carry it between): a
        heading back to the line that takes the offset out over a distance, not a
        time (``_back_to_line``), held by the encoder PID, whatever the speed."""
        mode, offset_mm, sides = self.sensing.side_offset(readings)
        odo = self.odometry
        for side, reading in zip((LEFT, RIGHT), sides):
            self.side_rates.ranged(side, reading, odo.t)
            bound = self.posts.ranged(side, reading, odo.t, travelled, clear_of_posts)
            if bound is not None:
                odo.lateral.bound(*bound)
        if fit_heading:
            self._watch_wall_heading(mode, sides, travelled, clear_of_posts)
        if mode != self._side_mode:
            self.wall_pid.reset()
            self._side_mode = mode
            self._wall_steer = 0.0
            self._last_side = None
            if not mode and not by_heading:
                # Walls gone: back to the cardinal heading. Holding the count difference
                # of the moment would keep whatever angle the wall PID was steering at,
                # and the mouse would drift sideways for the rest of the straight.
                self._enc_target = self._heading_target(diff)
                self.enc_pid.reset()
        if not mode and not by_heading:
            return self.enc_pid.update(self._enc_target + self._back_to_line(), diff, dt)
        if mode and sides != self._last_side:  # a fresh ranging: the ToF updates slowly
            since = odo.t - self._last_side_t if self._last_side is not None else dt
            self._last_side = sides
            self._last_side_t = odo.t
            self._wall_steer = self.wall_pid.update(0.0, offset_mm / MM_PER_M, max(since, dt),
                                                    rate=self._offset_rate(mode))
            if clear_of_posts():
                odo.lateral.range(offset_mm / MM_PER_M, mode == BOTH)
            if mode == BOTH and abs(offset_mm) < self.centred_mm:
                # centred between two walls: on average the mouse faces the corridor,
                # so the encoder heading drifts back to it slowly, by the metre: a
                # ranging above the wall PID's speed is of a longer stretch driven
                rangings = max(1.0, speed_mps / self.reference_speed_mps)
                odo.trust_heading(1 - (1 - self.heading_trust) ** rangings)
        if by_heading:
            # the walls in view steer even where the estimate does not take them (a
            # ranging of two walls that puts the mouse beyond its limit, out of a turn
            # started 40 mm early: gen16-006, contest world, seed 2), as the wall PID did
            seen = offset_mm / MM_PER_M if mode else None
            return self.enc_pid.update(self._heading_target(diff) + self._back_to_line(seen),
                                       diff, dt)
        steer = self._wall_steer * min(1.0, self.reference_speed_mps
                                       / max(speed_mps, SLOWEST_SPEED_MPS))
        # steer > 0 turns left (anticlockwise): not beyond the steering limit
        error = odo.heading_error()
        if abs(error) > self.max_steer_rad and steer * error > 0:
            return 0.0
        return steer

    def _watch_wall_heading(self, mode: str, sides: tuple[int, int], travelled: float,
                            clear_of_posts) -> None:
        """Each side's rangings of a wall of this corridor, clear of the posts, to the
        wall-heading fit: a reading that changed, or one a ranging period old (a
        ranging that read the same); anything else ends that side's stretch of wall,
        and the fit's correction goes into the encoder heading."""
        odo, clear = self.odometry, None
        for side, reading, walled in ((LEFT, sides[0], mode in (BOTH, LEFT_WALL)),
                                      (RIGHT, sides[1], mode in (BOTH, RIGHT_WALL))):
            if walled and clear is None:
                clear = clear_of_posts()
            last = self._last_each_side[side]
            if not (walled and clear):
                self._last_each_side[side] = None
                odo.theta += self.wall_heading.ranged(side, None, travelled, 0.0)
            elif last is None or reading != last[0] or odo.t - last[1] >= self.side_ranging_s:
                self._last_each_side[side] = (reading, odo.t)
                self.wall_heading.ranged(side, reading, travelled, odo.heading_error())


class SideRates:
    """Each side wall's reading's rate of change (m/s), from that side's own last two
    fresh rangings of a wall. The parts range on clocks of their own: when one ends
    its ranging a control period after the other, the offset's change since the last
    ranging of either is one side's change over a ranging window, not a rate over
    that period (as a derivative over it, 12 times too large, it kicked the steering
    to its limit and held it there until the next ranging)."""

    def __init__(self, ranging_s: float, wall_mm: float):
        self.ranging_s = ranging_s
        self.wall_mm = wall_mm
        """A reading below this is of a wall."""
        self.rate: dict[int, float | None] = {LEFT: None, RIGHT: None}
        """None until the side has ranged a wall twice in a row."""
        self._last: dict[int, tuple[int, float] | None] = {LEFT: None, RIGHT: None}

    def ranged(self, side: int, reading_mm: int, t: float) -> None:
        """This period's reading of ``side`` at ``t`` seconds: a fresh ranging if it
        changed or is a ranging old (one that read the same)."""
        last = self._last[side]
        if last is not None and reading_mm == last[0] and t - last[1] < self.ranging_s:
            return
        if reading_mm >= self.wall_mm:  # no wall: no rate until two rangings of one
            self._last[side] = None
            self.rate[side] = None
            return
        if last is not None and t - last[1] <= 2 * self.ranging_s:
            # each reading is the part's average over its window: they are a window apart
            self.rate[side] = (reading_mm - last[0]) / MM_PER_M / max(t - last[1], self.ranging_s)
        else:
            self.rate[side] = None
        self._last[side] = (reading_mm, t)


class PostFixes:
    """Bounds on the lateral offset from the lone posts a side sensor passes where its
    side has no walls: a short dip of the side's readings between two open ones.

    A post is narrower than the beam's spread and a ranging's travel: the part reports
    the light-weighted mean of the post and of what lies beyond it, and the mean of
    its window's two ends, so a post reads long, never short, but for the part's
    noise. A post's ranging therefore says how near the post is at most: a left post
    read at L puts the mouse no further right of the line than ``L - nominal``, a right
    one at R no further left than ``R - nominal``. The bound is the dip's second
    closest ranging's (a crosstalk return is short), loosened by the noise; the dip
    must be no longer than a post is seen over, its rangings near a cell boundary."""

    def __init__(self, sensing: WallSensing, cell_m: float, ranging_s: float):
        self.nominal_mm = sensing.side_nominal_mm
        self.open_mm = sensing.side_wall_mm
        self.plausible_mm = sensing.side_plausible_mm
        self.span_m = POST_FIX_SPAN_CELLS * cell_m
        self.margin_mm = POST_FIX_MARGIN_CELLS * cell_m * MM_PER_M
        self.ranging_s = ranging_s
        self.restart()

    def restart(self) -> None:
        """A new straight: nothing seen open yet, no dip."""
        self._last: dict[int, tuple[int, float] | None] = {LEFT: None, RIGHT: None}
        """Each side's last fresh ranging and when."""
        self._open = {LEFT: False, RIGHT: False}
        """Whether each side's last fresh ranging saw no wall."""
        self._dip: dict[int, tuple[float, list[int]] | None] = {LEFT: None, RIGHT: None}
        """Each side's dip under way: where it began (m along) and its post rangings."""

    def ranged(self, side: int, reading_mm: int, t: float, travelled: float,
               clear_of_posts) -> tuple[float | None, float | None] | None:
        """This period's reading of ``side``: once a dip ends in a post, the lowest and
        highest lateral offsets (m, + left of the line) it allows, one of them None;
        else None."""
        last = self._last[side]
        if last is not None and reading_mm == last[0] and t - last[1] < self.ranging_s:
            return None  # the same ranging, held
        self._last[side] = (reading_mm, t)
        if reading_mm >= self.open_mm:
            dip, self._dip[side], self._open[side] = self._dip[side], None, True
            return None if dip is None else self._post(side, dip, travelled)
        if self._dip[side] is None:
            if not self._open[side]:
                return None  # a wall going on, or one seen since the straight began
            self._dip[side] = (travelled, [])
            self._open[side] = False
        if reading_mm <= self.plausible_mm and not clear_of_posts():
            self._dip[side][1].append(reading_mm)
        return None

    def _post(self, side: int, dip: tuple[float, list[int]],
              travelled: float) -> tuple[float | None, float | None] | None:
        start, readings = dip
        if travelled - start > self.span_m or len(readings) < POST_FIX_RANGINGS:
            return None
        at_most_mm = sorted(readings)[POST_FIX_RANGINGS - 1] + self.margin_mm
        if side == LEFT:
            return (self.nominal_mm - at_most_mm) / MM_PER_M, None
        return None, (at_most_mm - self.nominal_mm) / MM_PER_M
