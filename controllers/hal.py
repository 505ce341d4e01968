"""The hardware boundary: what the mouse's firmware reads and writes.

Units here are the real mouse's: whole millimetres from the time-of-flight
sensors, signed quadrature counts from the wheel encoders, PWM duty in the
Arduino ``analogWrite`` range. Everything inside the firmware is free to use
SI units; nothing on this side carries ground truth.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol

PWM_MAX = 255
"""Largest ``analogWrite`` duty; the sign of a motor command is its direction."""

TOF_OUT_OF_RANGE_MM = {"vl53l0x": 8190, "vl6180x": 255}
"""What each ToF part reads when nothing is in range (as the ST drivers report
it: the VL53L0X's 8190 "out of range", the VL6180X's saturated 255)."""
NO_RANGING_MM = frozenset(TOF_OUT_OF_RANGE_MM.values())
"""The codes a ToF part reads with no ranging: lost, or nothing in range."""


# The records that cross the boundary every control period are named tuples:
# immutable like frozen dataclasses, and built in half the time.


class Readings(NamedTuple):
    """One control period's sensor readings, as the real mouse sees them."""

    t_ms: int
    """Milliseconds since power-on (``millis()``)."""
    tof_mm: dict[str, int]
    """Time-of-flight distance in whole millimetres by sensor name (``front``,
    ``left``, ``right``, optionally ``front_left``, ``front_right``); a sensor with
    nothing in range reads its part's out-of-range code (TOF_OUT_OF_RANGE_MM).
    Each sensor updates at its own rate and holds its last value in between."""
    encoders: tuple[int, int]
    """Left and right wheel encoder counts (signed, quadrature resolution;
    positive forward)."""
    button: bool = False
    """SW41, the speedrun button: True while pressed."""
    gyro_mdps: int | None = None
    """The yaw rate from the gyro, as its driver reports it: whole millidegrees per
    second, anticlockwise (a multiple of the part's resolution); None without one."""


class _CommandFields(NamedTuple):
    pwm_left: int = 0
    """Left motor duty, -255..255 (negative backwards)."""
    pwm_right: int = 0
    """Right motor duty, -255..255."""
    oled: tuple[str, ...] = ()
    """Lines on the OLED screen."""


class Command(_CommandFields):
    """What the firmware sets each control period: ``pwm_left``, ``pwm_right`` (duty,
    -255..255, negative backwards) and ``oled`` (the screen's lines). A duty that is
    not an int in range is a ValueError."""

    __slots__ = ()

    def __new__(cls, pwm_left: int = 0, pwm_right: int = 0, oled: tuple[str, ...] = ()):
        if not (isinstance(pwm_left, int) and isinstance(pwm_right, int)
                and -PWM_MAX <= pwm_left <= PWM_MAX and -PWM_MAX <= pwm_right <= PWM_MAX):
            for name, value in (("pwm_left", pwm_left), ("pwm_right", pwm_right)):
                if not isinstance(value, int) or not -PWM_MAX <= value <= PWM_MAX:
                    raise ValueError(f"{name} must be an int in -255..255, not {value!r}")
        return tuple.__new__(cls, (pwm_left, pwm_right, oled))


IDLE, DRIVE, ROTATE, SPEEDRUN = "IDLE", "DRIVE", "ROTATE", "SPEEDRUN"
"""The FSM's states, as the design names them."""
SR_TURNING, SR_DRIVING = "srTurning", "srDriving"
"""SPEEDRUN's sub-states."""
EXPLORE, CELEBRATE, RETURN, WAIT, RACE, DONE, FAILED = (
    "explore", "celebrate", "return", "wait", "speedrun", "done", "failed")
"""The mission's phases, as the firmware sees its own progress."""
PHASES = (EXPLORE, CELEBRATE, RETURN, WAIT, RACE, DONE, FAILED)
SEARCH_PHASES = (EXPLORE, CELEBRATE, RETURN)
"""The phases of the search run, before the mouse waits at the start."""
UNREACHABLE = 1 << 20
"""The flood value of a cell with no route to the targets."""


class Telemetry(NamedTuple):
    """A read-only snapshot of the firmware's state, for observers (runner, recorder).

    Made every control period, so an immutable named tuple (cheaper to build than a
    frozen dataclass). The snapshots inside (walls, visited cells, flood, PID terms,
    path, turn log) are immutable too, and the same objects until they change, so
    that an observer can tell a change by identity."""

    state: str = IDLE
    sub_state: str = ""
    """srTurning or srDriving in SPEEDRUN, else empty."""
    phase: str = EXPLORE
    """One of PHASES."""
    heading: str = "N"
    """The cardinal direction the firmware believes it faces (N, E, S, W)."""
    cell: tuple[int, int] = (0, 0)
    """The cell the firmware believes it is in."""
    heading_rad: float = 0.0
    """Heading from the encoders (rad, anticlockwise from the start heading)."""
    lateral_m: float | None = None
    """Believed offset from the corridor's centre line (m, + left); None when unknown."""
    goal_found: bool = False
    walls: Any = None
    """Believed walls ``(horizontal, vertical)``: ``horizontal[y][x]`` the wall south of
    cell (x, y), ``vertical[x][y]`` the wall west of it; True wall, False open, None
    unknown."""
    visited: frozenset[tuple[int, int]] = frozenset()
    """Cells whose walls the firmware has logged."""
    flood: Any = None
    """Flood distance per cell (``flood[x][y]``, UNREACHABLE where there is no route),
    as the firmware last computed it for a decision; None before the first."""
    pid_wall: Any = None
    """The wall-centering PID's last error, p, i, d and output (a ``PIDTerms``)."""
    pid_encoder: Any = None
    """The encoder PID's last error, p, i, d and output (a ``PIDTerms``)."""
    planned_path: tuple[tuple[int, int], ...] = ()
    """The speedrun's path (cells from the start), once planned."""
    strategy: str = ""
    leg: int = 0
    """Index of the strategy's leg under way (the number of legs once all are done)."""
    proof_given_up: bool = False
    """The proof leg ended for want of time, not because the path was proven."""
    turn_log: tuple[tuple[tuple[int, int], str], ...] = ()
    """The turns decided while exploring and returning: (cell, right/around/left)."""
    message: str = ""
    """The firmware's last word (NO PATH, LOST, press SW41, speedrun done)."""
    oled: tuple[str, ...] = ()
    """The OLED's lines as of the last loop."""
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Where the firmware believes the mouse is: x, y in the maze frame (m, from the
    maze's south-west corner) and the heading (rad, 0 east, anticlockwise)."""
    motor_gains: tuple[float, float] = (1.0, 1.0)
    """Each motor's speed per PWM against the pair's mean (left, right), as measured
    cruising and trimmed for; 1, 1 until measured, or with the balance switched off."""


class Firmware(Protocol):
    """The mouse firmware: ``setup`` once, then ``loop`` every control period. Observers
    (the runner, the recorder) read it through ``telemetry()`` only."""

    def setup(self, config: Any) -> None: ...

    def loop(self, readings: Readings) -> Command: ...

    def telemetry(self) -> Telemetry: ...
