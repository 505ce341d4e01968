"""What the builder sets before flashing: the maze and the mouse, the tunable parameters,
and the firmware's fixed constants.

:class:`Geometry` is what a builder hard-codes about the contest (maze size, start,
goal, time) and the mouse (wheels as calibrated, track, sensor positions).
:class:`FirmwareConfig` holds the tunable parameters, the ones a ``[firmware]``
TOML table sets; :class:`HalfSizeFirmware` the half-size mouse's own speeds. The
module constants below are the numbers the firmware's logic is built on, each
with its unit and where it comes from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from .hal import PWM_MAX
from .profile import ArcProfile
from .strategies import DEFAULT_STRATEGY, legs

MM_PER_M = 1000
"""The readings are in millimetres, everything inside in metres."""
CLASSIC_CELL_M = 0.180
"""A classic maze's cell: speeds and gains tuned in it scale with the cell size."""
FIRST_PERIOD_S = 0.002
"""The control period assumed before two loops have run (or when time stands still)."""

# -- sensing ------------------------------------------------------------------------
NO_READING_MM = 1 << 16
"""What a side sensor missing from the readings counts as: farther than any wall."""
FRONT_WINDOW_CELLS = 0.6
"""Front readings farther than this past the cell-centre distance (in cells) are of a
wall too far away to place a stop on."""
FRONT_WINDOW_MARGIN_MM = 10
"""Front readings trusted to place a stop start this far beyond the cell-centre
distance: closer means the mouse is already past the centre, on a scattered beam."""
FRONT_MARK_RANGINGS = 3
"""A stop or a turn before a known wall is placed at the median of the marks of this
many of the straight's last trusted front rangings: one ranging's noise (4 mm at 130 mm
with twice the datasheet's) or a crosstalk ranging does not place it alone."""
FRONT_MARK_SPAN_CELLS = 0.3
"""Of those, only the rangings taken within this (in cells) of where the mouse is: three
in a row span a fifth of a half-size cell at the search speed, and one taken further back
(a crosstalk ranging a cell before) is not of the wall now ahead."""
CENTRED_CELLS = 0.02
"""Between two walls and within this (in cells) of the centre line, the mouse is taken
to face the corridor on average, and the encoder heading is nudged towards it."""
POST_CLEARANCE_CELLS = 0.15
"""A side ranging counts for the lateral offset only this far (in cells) from a cell
boundary: nearer, the 25-degree beams catch the edge of a post."""

BOTH_WALLS_TOLERANCE_CELLS = 0.1
"""Two side readings are of this corridor's two walls only if they add up to the
passage's width within this (in cells): the build's millimetre and the parts' noise
are well inside it. A pair further off has a ranging of a post, or of a wall beyond an
opening, and says nothing sure about the offset."""

TOF_HALF_CONE_RAD = math.radians(12.5)
"""Half the ToF parts' field of view (VL53L0X and VL6180X datasheets: 25 degrees). The
part reports the light-weighted distance of all its cone meets: a cone's edge on a side
wall reads shorter than the wall ahead."""
STRAIGHT_OUT_RAD = math.pi / 2
"""A side sensor looking square to the heading."""
BEAM_ANGLE_SNAP_RAD = 1e-9
"""A beam this close to square (a model's rounding) is square."""
UNKNOWN_LATERAL_CELLS = 0.1
"""How far off the centre line (in cells) the mouse is taken to be when the offset is
not known."""

TOF_HOLD_MARGIN_S = 0.002
"""A ToF part holds its last ranging for its ranging period (``Geometry``'s
``front_ranging_s``, ``side_ranging_s``); a reading is surely of a new ranging once it
has lasted that and this much more (a control period, in which the ranging shows): an
out-of-range reading is then an opening, not one lost ranging, and a side reading
counts for a cell once that long after the sensor entered it."""
LOST_RANGING_AGREE_MM = 10
"""Two side rangings of a wall this close, with up to LOST_RUN_RANGINGS out-of-range
rangings between them, are of one wall: the rangings between were lost (a grazing beam
loses every other one, a dim wall or a post's edge in the cone a few in a row), not of
an opening."""
LOST_RUN_RANGINGS = 3
"""The most side rangings in a row that may be lost of a wall that goes on. Three are
75 ms of the VL6180X's rangings: at the search's speeds (0.4 to 0.65 m/s) 30 to 49 mm
of travel, less than a side opening shows (a classic one 168 mm between its posts, a
half-size one 78 mm), so an opening that short between two rangings of one wall is
none."""
CHECK_MIN_PERIODS = 25
"""Control periods of a whole pass needed before it may correct a side wall."""
WEAK_WALL_CHECK_PERIODS = 5
"""A side wall or opening believed on the way in on weak evidence gives way to a pass of
at least this many control periods (10 ms; the votes begin a ranging period after the
sensor entered the cell, so each is of a ranging taken wholly inside it): a wall decided
from fewer than DOUBTFUL_PERIODS of votes or an opening from fewer than
WEAK_OPENING_PERIODS (from none, the sense point's last reading, where a half-size cell
leaves room for about one ranging before it and a turn just before it for none; uk2009q,
contest world, seed 2: a lost ranging there, an opening believed, and the pass's 8
periods of wall left unheard), or one decided on votes of which some were a spurious
short ranging's, taken back since."""
BLIND_OPENING_CHECK_PERIODS = 1
"""A side opening believed on no votes at all gives way to a pass of this many control
periods: every vote is of a ranging taken wholly inside the cell, and one such ranging
of a wall outweighs a guess. A half-size cell leaves room before its sense point for
about one ranging clear of the posts; when that one is lost (out of range, as an
opening reads) the side is guessed open, and a turn there may leave the pass a single
wall ranging of two periods (japan2010hef, contest world, seed 3). A spurious short
ranging (crosstalk, 0.2% of rangings in the contest world) is far rarer than a lost
one."""
WEAK_OPENING_PERIODS = 13
"""An opening decided on the way in from fewer control periods of votes than this (a
side ranging period, 25 ms, at the 2 ms control period) is weak as one from none is: a
single lost ranging reads out of range for as long. AAMCUCLAMM2018, contest world,
seed 2: a wall believed open on 10 periods of a lost ranging, then seen on a majority
of the 24 periods the mouse passed it in a turn, too few for a wall believed on
strong evidence."""
DOUBTFUL_PERIODS = 2
"""A wall decided on the way in from fewer control periods of votes than this (none
counted: the sense point's own reading) is doubted first when there is no path."""
STALL_S = 0.3
"""Driving and the encoders have not moved STALL_COUNTS in this long: the mouse is
pushing against a wall (a wall ahead read as open)."""
STALL_COUNTS = 2
WHEEL_HELD_SHARE = 0.25
"""A wheel that turned less than this share of what its duty turns a free wheel (the
motor calibration, ``pwm_per_wheel_rad_s``) in STALL_S is held: a chassis corner on a
post, a nose on a wall. The other wheel may go on, slipping, and the encoders' sum with
it; a battery at its end still turns a free wheel at over 80% of the calibration."""
WHEEL_HELD_MIN_COUNTS = 20
"""A wheel is judged held only when its duty should have turned it this many counts in
STALL_S: near the dead band the calibration says little."""
BACK_OFF_PWM_ABOVE_MIN = 15
"""Backing off a wall: this far above min_pwm, slowly."""
BACK_OFF_MIN_CELLS = 0.05
"""The least it backs off (in cells), blocked before the cell's centre."""
BACK_OFF_MAX_S = 3.0
"""A back-off that has not covered its distance in this long (its wheels held by a wall)
ends anyway, and the mouse decides again from where it is."""
WALL_AHEAD_MARGIN_CELLS = 0.5
"""A front ranging within this (in cells) of the distance to the end of the cell is of
a wall there, not of the next cell's far wall a cell further on."""
WALL_AHEAD_RANGINGS = 2
"""Fresh front rangings in a row that must agree before a wall ahead the map has open
is believed (one short reading may be crosstalk)."""
WALL_AHEAD_AGREE_CELLS = 0.15
"""Two of them agree when they put the wall within this (in cells) of the same place
along the straight: two rangings of one wall do, well beyond the part's noise, while
two crosstalk rangings in a row, each anywhere short of the true distance, seldom do
(13ye in the contest world: 56 mm, then 71 mm a ranging later, of a wall 190 mm on)."""
SIDE_WALL_SHARE = 0.25
"""A side wall is believed when at least this share of the control periods since the
side sensor entered the cell (clear of its posts) read one. A lost ranging reads out
of range, as an opening does, for a whole ranging period: a lower share than half
keeps one or two lost rangings among three or four from opening a wall."""
PASS_WALL_SHARE = 0.5
"""A whole pass of a cell (or the part of one before a stop or a turn) closes a side
believed open only when at least this share of its control periods saw a wall: its
first periods may still see the post or the wall of the cell before (the cone's edge,
the ranging's latency, a heading a few degrees off), while a lost ranging gives no
votes at all (an opening is confirmed only once it outlasts a ranging period). It
opens a side believed closed, as on the way in, below SIDE_WALL_SHARE; in between it
changes nothing. A side believed open on next to no evidence (fewer periods than
WEAK_OPENING_PERIODS) it closes at SIDE_WALL_SHARE, as the way in would have."""
FRONT_WALL_PLAUSIBLE_CELLS = 0.25
"""A front reading of the far wall of the cell entered puts it at most this far (in
cells) beyond where that wall should be (the odometry, the wall's build, the part's
noise). One that puts it further, yet short of the wall a cell on, is of a cone split
between the cell's far posts and the wall beyond: no vote."""
ALONG_RESYNC_DEADBAND_CELLS = 0.1
"""A front ranging of the wall believed ahead moves the cells along a straight only by
what it is off beyond this (in cells): the part's noise, the lag of its ranging window,
the wall's build and the odometry of a straight are inside it, so a mouse whose
odometry holds is never moved; the error a turn carries into the straight is not."""
ALONG_RESYNC_LIMIT_CELLS = 0.45
"""A front ranging further than this (in cells) from where the wall believed ahead
should be is of another wall (one not yet seen, or misread): no correction."""
ALONG_RESYNC_RANGINGS = 2
"""Fresh front rangings in a row that must agree (off the same way, beyond the deadband)
before the cells along a straight are moved."""
FRONT_WALL_SHARE = 0.34
"""A front wall is believed when at least this share of the control periods since the
last sense point placed one at the far side of the cell entered."""
FRONT_WALL_RANGINGS = 2
"""A front wall believed at the sense point from fewer distinct rangings than this (one
ranging, held for every period of its ranging window: a spurious short return does
that) is open if another ranging of the straight saw past it (a lost ranging sees
nothing), else counts as one period of evidence, so that it is doubted first when there
is no path."""

# -- odometry ----------------------------------------------------------------------
WALL_HEADING_GAIN = 0.5
"""The share of the heading error a side wall's slope shows that one cell's stretch of
wall takes out (the rest is left to the next: one stretch's fit is a degree or so
uncertain)."""
WALL_HEADING_PRIOR_RAD = math.radians(2.0)
"""How far off the encoder heading typically is when a wall's slope is fitted: a fit
as uncertain as this takes half of WALL_HEADING_GAIN's share, a surer one nearly all of
it (a one-sigma uncertainty of the fit against this one's, as a Kalman gain weighs
them)."""
WALL_HEADING_LIMIT_RAD = math.radians(6.0)
"""A slope that puts the heading further than this from the encoders' is not of this
wall's straight edge; drift between walls is a few degrees."""
WALL_HEADING_MAX_RESIDUAL_MM = 3.0
"""Rangings further than this (rms) from a straight line are not of one straight edge
(a post's edge, a gap, a cone split): twice the side part's noise."""
WALL_HEADING_MIN_RANGINGS = 4
"""Fresh rangings of one stretch of wall needed to fit its slope."""
WALL_HEADING_MIN_SPAN_CELLS = 0.4
"""How long (in cells) a stretch of wall the rangings span must be to fit its slope."""
TOF_SILENT_S = 1.5
"""The time over which the share of control periods with a ToF ranging is averaged
(from none at power-on). In a maze some wall comes within a part's reach every cell
or two (the front part's is over a metre): 1.5 s is half a metre of driving."""
TOF_SILENT_SHARE = 0.1
"""Below this share the parts see nothing: a mouse in a maze has a wall in reach most
of the time; a blind one ranges only a wall it is pressed against, or a crosstalk
return (its reading held for under 1% of the periods)."""
GYRO_CALIBRATION_S = 0.5
"""With a gyro, the mouse stands still this long at power-on to measure its offset."""
GYRO_STILL_S = 0.1
"""Encoders unchanged this long: the mouse stands still, and the gyro reads its offset
(the first samples of a stop are left out: the body still rocks on its tyres)."""
GYRO_PRIOR_SAMPLES = 250
"""How many samples of a still period weigh as much as the offset measured before it."""
LATERAL_LIMIT_CELLS = 0.2
"""No real lateral offset is larger than this (in cells): a ranging beyond it is of a
post or an opening. A single-wall ranging is trusted within half of it."""
POST_FIX_RANGINGS = 2
"""Fresh side rangings of one post needed before it bounds the lateral offset, the
bound taken from the second closest: one short reading in an open stretch may be a
crosstalk return."""
POST_FIX_SPAN_CELLS = 0.35
"""The longest stretch (in cells) a lone post is seen over, from an open reading to the
next: its 12 mm, the cone's spread at the post and a ranging window's travel. Longer is
a wall."""
POST_FIX_MARGIN_CELLS = 0.015
"""A post's bound is loosened by this (in cells, 2.7 mm classic): twice the side part's
noise at a post's range."""
LINE_LOOKAHEAD_CELLS = 1.0
"""Without side walls the mouse heads back to the corridor's centre line, the lateral
offset taken out over this far (in cells) ahead."""
LINE_MAX_DEG = 4.0
"""The steepest angle (degrees) it heads back to the line at: a lateral estimate off by
its limit does not swing it into a post."""
LATERAL_DEAD_RECKON_CELLS = 2.0
"""How far (in cells) the lateral offset is dead-reckoned without a ranging: a degree
of heading error is 3 mm per cell, so beyond two cells it is worth less than none."""

# -- motion ------------------------------------------------------------------------
RATE_WINDOW_SAMPLES = 5
"""Control periods a speed or a yaw rate is measured over (about 8 ms at 2 ms): the
encoders tick too coarsely for one period."""
STOP_TOLERANCE_M = 0.0008
"""A stop is on its mark within this distance at the tyre."""
STOPPED_WHEEL_RAD_S = 1.0
"""Wheel speed below which a wheel on its mark counts as stopped."""
SETTLE_S = 0.02
"""A move ends once the encoders have stood still this long."""
ARC_KD_S = 0.05
"""A smooth turn's heading-rate gain, relative to its heading gain (seconds)."""
ARC_SETTLED_DEG = 1.5
ARC_SETTLED_RAD_S = 0.5
"""A smooth turn ends once its heading lags the profile by less than ARC_SETTLED_DEG
and its yaw rate by less than this."""
ARC_MAX_LENGTHS = 2.0
"""A smooth turn ends, settled or not, this many profile lengths after its start."""
ARC_HELD_FACTOR = 3.0
"""A smooth turn not ended after this many times as long as ARC_MAX_LENGTHS take at
the turn speed is held: the mouse is wedged against a wall with its wheels slipping,
which the stall watch cannot see (the encoders turn as driven)."""
CELEBRATION_BRAKE_TURN = 0.25
"""A celebration's spin out brakes to rest over this much of a turn once half its time
is up."""
OPEN_ENDED_RAD = 1e6
"""The distance to go (rad) of a spin that has no end yet: the braking curve stays flat."""
CRUISE_AVERAGING = 0.01
"""Weight of one control period's sample in the measured cruise speed."""
CRUISE_RAMP_FACTOR = 2.0
"""Cruise speed is sampled only this many ramp times after a straight's start."""

# -- the proof's time budget -------------------------------------------------------
BUDGET_MIN_MOVES = 10
"""Cell moves before the mission's pace is known well enough to budget by."""
HOME_PACE_MARGIN = 1.15
"""The way home is budgeted at the pace so far plus this share: its pace may differ."""
BUDGET_SPARE_S = 10.0
"""Seconds kept in hand when the return and the speedrun are budgeted."""
FIRST_SPIN_GUESS_S = 1.0
"""An in-place turn's time before the first one has been timed (s)."""
SPEEDRUN_TOP_SPEED_SHARE = 0.82
"""The speedrun cruises at this share of the mouse's top speed (Geometry.top_speed_mps):
the rest is headroom for the PIDs to steer with, and for a battery that sags under load
(the contest world's 0.3 Ohm: some tenths of a volt of 7.4 under a hard start). The
wall centering sets it: its side rangings come every 25 ms, 32 mm apart at 1.3 m/s, so
it lags further behind the wall the faster the mouse goes (BENCHMARKS.md, "Speedrun
alone": 1.3 m/s on the classic mouse raced every maze of the contest world)."""
SPEEDRUN_GRIP_SHARE = 0.38
"""The speedrun accelerates and brakes at this share of what the tyres hold
(Geometry.traction_mps2, on the nominal floor). The PWM ramp leads the wheels by the
motors' lag, yet the encoders count the ramp's distance within 0.2% (a full-PWM start
over-counts beyond 1%: tests/test_speed_limits.py); a floor panel may hold a fifth
less (the contest world's floor_friction_spread); and a tyre that slips more than the
other makes the encoders see a turn the mouse did not make, which the encoder PID then
steers into."""
SPEEDRUN_TURN_SPEED_SHARE = 0.33
"""Unset, the speedrun's smooth turns are entered at this share of the mouse's top
speed: 0.52 m/s on the classic mouse, 6.4 m/s² at a 0.3-cell turn's tightest. A turn's
length and the motors' lag both scale with the mouse, so the same share suits the
half-size mouse (0.26 m/s, 3.2 m/s²), which the grip would let go far harder: what
holds the turn is how far its wheels' difference lags behind the profile (at 0.39 of
the top speed, 9 m/s², 3 of the 346 classic speedruns of the contest world CRASHED; at
0.345, 7 m/s², expo93's touched a wall once; the half-size mouse at 0.56 CRASHED in
two of ten). Never above SPEEDRUN_TURN_GRIP_SHARE of the grip."""
SPEEDRUN_TURN_GRIP_SHARE = 0.7
"""The speedrun's smooth turns ask at most this share of the tyres' grip sideways."""
STAIRCASE_STEP_CELLS = 1
"""A speedrun straight of at most this many cells between two smooth turns is a step of
a staircase, driven as the search drives it: the search's speed and ramps, the wall PID
steering on the walls in view and fitting the heading, the front wall placing the next
turn. A step has too little wall to fit the heading on, and over zigzag's staircase of
230 steps the encoders' heading went 5 to 9 degrees wrong however the steps were
driven; steered through that heading, the mouse ended in a wall on every seed of the
contest world. Steered on the walls, with the front wall placing each turn, it raced
on every seed (the front ranging places a turn a few millimetres late: 2 to 5% of the
staircase's time). The steps are too short to reach more than the turn's speed."""
KNOWN_RUN_MIN_CELLS = 2
"""The fewest cells ahead, known and driven straight through, that the search speeds
up for (``search_known_speed_mps``): over one it would brake again as it got there."""

OPEN_STRETCH_CELLS = 3
"""A speedrun straight through this many cells in a row with no side wall, on a mouse
without a gyro, cruises no faster than the search: there nothing but the posts checks
the encoders' heading, and a post is read well enough to bound the offset only at the
search's speed (at 0.62 m/s a post 27 mm away read 70 to 150 mm: the cone and the
ranging window are mostly of what lies beyond it). A degree and a half off at
1.07 m/s took the mouse 43 mm across in seven open cells and into a post (kilkai,
contest world, seed 0)."""
SPEEDRUN_SETTLE_S = 0.1
"""Seconds a speedrun loses per straight run to settling, in its estimate."""
CRUISE_MIN_SAMPLES = 200
"""Cruise samples needed before the measured speed replaces the motor calibration."""


def check_ranges(obj, ranges: dict[str, tuple[float, float]]) -> None:
    """Raise a ValueError naming the first field of ``obj`` outside its ``(low, high)``
    range, both ends included (NaN is outside every range)."""
    for name, (low, high) in ranges.items():
        value = getattr(obj, name)
        if not low <= value <= high:
            raise ValueError(f"{name} must be within {low:g}..{high:g}, not {value}")


PWM_FIELDS = ("base_pwm", "turn_pwm", "min_pwm", "celebration_pwm", "search_turn_pwm")
RATE_LIMITS = {"accel_pwm_per_s": (1.0, 1e5), "turn_decel_rad_s2": (0.1, 1e4)}
SPEEDRUN_LIMITS = {"speedrun_speed_mps": (0.01, 20.0), "speedrun_accel_mps2": (0.01, 100.0),
                   "speedrun_decel_mps2": (0.01, 100.0),
                   "speedrun_turn_lateral_mps2": (0.01, 100.0),
                   "search_known_speed_mps": (0.01, 20.0)}
GAIN_MAX = 1e6
"""Largest gain a config may set: far beyond any that keeps a loop stable, finite."""


@dataclass(frozen=True, kw_only=True)
class Geometry:
    """What the builder hard-codes: the contest's maze and the mouse's own dimensions."""

    maze_width: int = 16
    maze_height: int = 16
    start: tuple[int, int] = (0, 0)
    start_heading: int = 0
    """0 north, 1 east, 2 south, 3 west."""
    goals: tuple[tuple[int, int], ...] = ((7, 7), (7, 8), (8, 7), (8, 8))
    cell_m: float = CLASSIC_CELL_M
    wall_thickness_m: float = 0.012
    contest_time_s: float = 600.0
    """The contest's time for the whole mission: a proof gives way to the return and
    the speedrun when they would no longer fit."""
    wheel_radius_m: float = 0.016
    """Rolling radius as calibrated on a measured straight (a loaded tyre rolls a
    little smaller than it measures)."""
    wheel_radius_ratio: float = 1.0
    """The right wheel's rolling radius over the left's, as calibrated: drive a long
    straight with equal counts on both wheels and measure how far it curves. The
    encoders cannot tell two wheels of different size apart."""
    track_m: float = 0.074
    counts_per_wheel_rev: float = 240.0
    front_sensor_x_m: float = 0.060
    """Front ToF ahead of the wheel axle."""
    side_sensor_x_m: float = 0.034
    side_sensor_y_m: float = 0.028
    """Side ToF sensors off the centre line."""
    side_sensor_angle_rad: float = STRAIGHT_OUT_RAD
    """The side ToFs' beams off the heading, mirrored (straight out: a right angle)."""
    front_ranging_s: float = 0.033
    """The front ToF's ranging period, as its timing budget is set (VL53L0X 33 ms)."""
    side_ranging_s: float = 0.025
    """The side ToFs' ranging period (VL6180X 25 ms)."""
    has_gyro: bool = False
    """A gyro on the yaw axis: the heading is its rate's integral, not the encoders'."""
    top_speed_mps: float = 1.58
    """The mouse's top speed: full PWM on a long straight, a fresh battery (``drive
    --pwm 255 255``)."""
    traction_mps2: float = 13.2
    """What the tyres hold: the friction's share of the weight on them times g, the
    acceleration at which they begin to slip."""
    motor_lag_s: float = 0.094
    """How far behind its PWM's steady speed the mouse's speed follows (s): the time
    constant of its response to a PWM step, driven straight."""
    turn_lag_s: float = 0.081
    """The same for its turning, the wheels' difference (s): less than driven straight
    where the mouse's yaw inertia is the smaller load at the tyres. A smooth turn's
    feedforward looks this far ahead."""


@dataclass(frozen=True, kw_only=True)
class FirmwareConfig:
    """Tunable firmware parameters. PWM in analogWrite counts, distances in metres."""

    strategy: str = DEFAULT_STRATEGY
    """Exploration strategy: as-raced, revised or proven."""
    base_pwm: int = 70
    """DRIVE base PWM (about 0.4 m/s search speed)."""
    speedrun_speed_mps: float | None = None
    """SPEEDRUN cruise speed (m/s) on the straights; unset: SPEEDRUN_TOP_SPEED_SHARE of
    the mouse's top speed."""
    speedrun_accel_mps2: float | None = None
    """SPEEDRUN acceleration (m/s²) out of a turn or off the start; unset:
    SPEEDRUN_GRIP_SHARE of what the tyres hold."""
    speedrun_decel_mps2: float | None = None
    """SPEEDRUN braking (m/s²) into a turn or to the stop in the goal; unset: as its
    acceleration's default."""
    speedrun_turn_lateral_mps2: float | None = None
    """SPEEDRUN smooth turns at the speed that gives this lateral acceleration (m/s²) at
    their tightest; unset: at SPEEDRUN_TURN_SPEED_SHARE of the mouse's top speed."""
    search_known_speed_mps: float | None = None
    """DRIVE speed (m/s), up the speedrun's ramp, through a known run: the cells ahead
    the plan goes straight through, each visited with every wall known (at least
    KNOWN_RUN_MIN_CELLS), braked back to ``base_pwm`` by the first that is not; unset
    or below the search's speed: every cell at ``base_pwm``."""
    turn_pwm: int = 55
    """Peak PWM of an in-place turn."""
    min_pwm: int = 22
    """Smallest PWM that still moves the mouse (the gearbox dead band)."""
    accel_pwm_per_s: float = 600.0
    """DRIVE ramp from standstill, PWM per second."""
    decel_mps2: float = 1.5
    """Deceleration before a stop (m/s²), gentle enough that braking does not skid."""
    turn_decel_rad_s2: float = 40.0
    """Angular deceleration at the end of a turn (rad/s²)."""
    pwm_per_wheel_rad_s: float = 2.49
    """Motor calibration: PWM per rad/s of steady wheel speed (above
    ``speed_offset_pwm``)."""
    speed_offset_pwm: float = 9.0
    """Motor calibration: the PWM at which the steady-speed line meets zero speed, the
    gearbox's running drag. Below ``min_pwm``: a start from rest needs more. Both
    figures are a line fitted through the wheel speeds ``drive`` measures at steady
    PWMs (tests/test_speed_limits.py)."""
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
    between two walls, at ``wall_pid_speed_mps``; faster, a ranging takes out as much
    as the rangings of the same distance at that speed would."""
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
    learn_motor_balance: bool = True
    """Measure each motor's speed per PWM while cruising and trim the duties so that the
    two drive alike (controllers/balance.py); false drives the PIDs' duties as they are."""
    geometry: Geometry = field(default_factory=Geometry, metadata={"configurable": False})
    """Set by the simulator from the maze and the mouse model, not by a config file."""

    def __post_init__(self) -> None:
        legs(self.strategy)  # a ValueError that names the valid strategies
        check_ranges(self, {name: (1, PWM_MAX) for name in PWM_FIELDS})
        check_ranges(self, {name: limits for name, limits in SPEEDRUN_LIMITS.items()
                            if getattr(self, name) is not None})
        if self.min_pwm >= min(self.base_pwm, self.turn_pwm, self.search_turn_pwm):
            raise ValueError("min_pwm must be below base_pwm, turn_pwm and search_turn_pwm")
        if not 0 <= self.speed_offset_pwm <= self.min_pwm:
            raise ValueError(f"speed_offset_pwm must be within 0..min_pwm ({self.min_pwm}), "
                             f"not {self.speed_offset_pwm}")
        check_ranges(self, {
            **RATE_LIMITS, "decel_mps2": (0.01, 100.0), "pwm_per_wheel_rad_s": (0.01, 100.0),
            "max_steer_deg": (0.1, 90.0), "sense_offset_cells": (0.0, 0.499),
            "speed_kp": (0.0, GAIN_MAX), "wall_kp": (0.0, GAIN_MAX),
            "wall_ki": (0.0, GAIN_MAX), "wall_kd": (0.0, GAIN_MAX),
            "enc_kp": (0.0, GAIN_MAX), "enc_ki": (0.0, GAIN_MAX), "enc_kd": (0.0, GAIN_MAX),
            "turn_balance_kp": (0.0, GAIN_MAX), "brake_pwm": (0.0, PWM_MAX),
            "wall_limit_pwm": (0.1, PWM_MAX), "enc_limit_pwm": (0.1, PWM_MAX),
            "heading_trust": (0.0, 1.0), "wall_pid_speed_mps": (0.01, 10.0),
            "front_reliable_mm": (0, 2000), "search_turn_radius_cells": (0.0, 0.5),
            "celebration_s": (0.0, 60.0)})
        size = self.search_turn_radius_cells * self.geometry.cell_m
        if size and not (self.geometry.track_m / 2 < 1 / ArcProfile(size).peak_curvature
                         and size <= (0.5 - self.sense_offset_cells) * self.geometry.cell_m):
            raise ValueError("search_turn_radius_cells must be 0, or large enough that the "
                             "inner wheel keeps rolling forwards and within "
                             "0.5 - sense_offset_cells")


    def speedrun_profile(self) -> SpeedProfile:
        """The speedrun's straights in SI units: as set, or from the mouse's limits."""
        g = self.geometry
        grip = SPEEDRUN_GRIP_SHARE * g.traction_mps2

        def chosen(value: float | None, default: float) -> float:
            return default if value is None else value

        return SpeedProfile(
            cruise_mps=chosen(self.speedrun_speed_mps, SPEEDRUN_TOP_SPEED_SHARE * g.top_speed_mps),
            accel_mps2=chosen(self.speedrun_accel_mps2, grip),
            decel_mps2=chosen(self.speedrun_decel_mps2, grip))

    @staticmethod
    def staircase_step(cells: int, between_turns: bool) -> bool:
        """A speedrun straight of ``cells`` is a staircase's step, driven as the search
        drives it (STAIRCASE_STEP_CELLS)."""
        return between_turns and cells <= STAIRCASE_STEP_CELLS

    def speedrun_cruise_pwm(self, open_cells: int) -> int:
        """The speedrun's cruise PWM on a straight with ``open_cells`` in a row without a
        side wall: the profile's, but at most the search's (``base_pwm``) through an
        open stretch (OPEN_STRETCH_CELLS) on a mouse without a gyro."""
        cruise = self.pwm_for_speed(self.speedrun_profile().cruise_mps)
        if self.geometry.has_gyro or open_cells < OPEN_STRETCH_CELLS:
            return cruise
        return min(cruise, self.base_pwm)

    def speedrun_turn_pwm(self, peak_curvature: float) -> int:
        """The PWM the speedrun's smooth turns, of ``peak_curvature`` (1/m) at their
        tightest, are entered at: ``speedrun_turn_lateral_mps2``'s speed, unset
        SPEEDRUN_TURN_SPEED_SHARE of the top speed, within SPEEDRUN_TURN_GRIP_SHARE of
        the grip (the search's turn PWM for turns in place)."""
        if peak_curvature <= 0:
            return self.search_turn_pwm
        g = self.geometry
        if self.speedrun_turn_lateral_mps2 is None:
            grip = SPEEDRUN_TURN_GRIP_SHARE * g.traction_mps2
            speed = min(SPEEDRUN_TURN_SPEED_SHARE * g.top_speed_mps,
                        math.sqrt(grip / peak_curvature))
        else:
            speed = math.sqrt(self.speedrun_turn_lateral_mps2 / peak_curvature)
        return max(self.min_pwm + 1, self.pwm_for_speed(speed))

    def known_run_pwm(self) -> int | None:
        """The search's PWM through a known run (``search_known_speed_mps``), or None
        when the search drives every cell at ``base_pwm``."""
        if self.search_known_speed_mps is None:
            return None
        pwm = self.pwm_for_speed(self.search_known_speed_mps)
        return pwm if pwm > self.base_pwm else None

    def pwm_for_speed(self, speed_mps: float) -> int:
        """The PWM that cruises at ``speed_mps`` by the motor calibration (at most full
        PWM)."""
        wheel_rad_s = speed_mps / self.geometry.wheel_radius_m
        return min(PWM_MAX, round(self.speed_offset_pwm + self.pwm_per_wheel_rad_s * wheel_rad_s))

    def wheel_speed_at(self, pwm: float) -> float:
        """The steady wheel speed (rad/s) ``pwm`` drives by the motor calibration."""
        return (pwm - self.speed_offset_pwm) / self.pwm_per_wheel_rad_s

    def pwm_rate_for(self, accel_mps2: float) -> float:
        """The PWM ramp (per second) that accelerates at ``accel_mps2`` by the motor
        calibration."""
        return self.pwm_per_wheel_rad_s * accel_mps2 / self.geometry.wheel_radius_m


@dataclass(frozen=True)
class SpeedProfile:
    """A straight's speeds: cruise (m/s), acceleration and braking (m/s²)."""

    cruise_mps: float
    accel_mps2: float
    decel_mps2: float


@dataclass(frozen=True, kw_only=True)
class HalfSizeFirmware:
    """The half-size mouse's own speeds, in place of these [firmware] fields.

    Its wheels are half the size on gearmotors of the same speed, so a PWM that
    drives the classic mouse through a 180 mm cell drives it through a 90 mm cell
    in the same time: at the classic PWMs, proving a 32x32 path takes longer than
    the contest's 10 minutes. [firmware] sets every other parameter for both mice;
    the speedrun's speeds, unset, follow each mouse's own limits.
    """

    base_pwm: int = 100
    turn_pwm: int = 80
    turn_decel_rad_s2: float = 70.0
    accel_pwm_per_s: float = 900.0
    search_turn_pwm: int = 60
    """Slower than its search speed: its smooth turns are half the size at the same
    wheel speeds, so the heading would have to turn twice as fast through the same
    motor lag."""
    speedrun_turn_lateral_mps2: float | None = None
    """Its speedrun's smooth turns, as [firmware]'s (unset: at the same share of its top
    speed, SPEEDRUN_TURN_SPEED_SHARE), its own for the same reason."""
    search_known_speed_mps: float | None = None
    """Its search's speed through a known run, as [firmware]'s (unset: at its search's
    speed throughout)."""

    def __post_init__(self) -> None:
        own = {f.name for f in fields(self)}
        check_ranges(self, {name: (1, PWM_MAX) for name in PWM_FIELDS if name in own})
        check_ranges(self, {name: r for name, r in RATE_LIMITS.items() if name in own})
        check_ranges(self, {name: r for name, r in SPEEDRUN_LIMITS.items()
                            if name in own and getattr(self, name) is not None})


ROLLING_RADIUS_FACTOR = {"classic": 0.9946, "halfsize": 0.9892}
"""Rolling radius / tyre radius of each mouse, as a builder calibrates it: drive a
measured straight (or spin ten turns) and compare with the encoders. The loaded tyre
creeps by a fixed ~0.09 mm of radius, so the small wheel loses twice the share.
tests/test_calibration.py measures both figures again on the model."""
