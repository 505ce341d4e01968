"""The hardware boundary: what the mouse's firmware reads and writes.

Units here are the real mouse's: whole millimetres from the time-of-flight
sensors, signed quadrature counts from the wheel encoders, PWM duty in the
Arduino ``analogWrite`` range. Everything inside the firmware is free to use
SI units; nothing on this side carries ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

PWM_MAX = 255
"""Largest ``analogWrite`` duty; the sign of a motor command is its direction."""

TOF_OUT_OF_RANGE_MM = {"vl53l0x": 8190, "vl6180x": 255}
"""What each ToF part reads when nothing is in range (as the ST drivers report
it: the VL53L0X's 8190 "out of range", the VL6180X's saturated 255)."""


@dataclass(frozen=True, kw_only=True)
class Readings:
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


@dataclass(frozen=True, kw_only=True)
class Command:
    """What the firmware sets each control period."""

    pwm_left: int = 0
    """Left motor duty, -255..255 (negative backwards)."""
    pwm_right: int = 0
    """Right motor duty, -255..255."""
    oled: tuple[str, ...] = ()
    """Lines on the OLED screen."""

    def __post_init__(self) -> None:
        for name in ("pwm_left", "pwm_right"):
            value = getattr(self, name)
            if not isinstance(value, int) or not -PWM_MAX <= value <= PWM_MAX:
                raise ValueError(f"{name} must be an int in -255..255, not {value!r}")


@dataclass(frozen=True, kw_only=True)
class Telemetry:
    """A read-only snapshot of the firmware's state, for recording only."""

    state: str = "IDLE"
    sub_state: str = ""
    heading: str = "N"
    cell: tuple[int, int] = (0, 0)
    goal_found: bool = False
    phase: str = ""
    walls: Any = None
    """Believed walls: ``(horizontal, vertical, known_h, known_v)`` boolean arrays."""
    flood: Any = None
    """Flood distance per cell (``flood[x][y]``), as the firmware last computed it."""
    pid: dict[str, dict[str, float]] = field(default_factory=dict)
    """Per PID (``wall``, ``encoder``): error, p, i, d, output."""
    planned_path: tuple[tuple[int, int], ...] = ()
    message: str = ""


class Firmware(Protocol):
    """The mouse firmware: ``setup`` once, then ``loop`` every control period."""

    def setup(self, config: Any) -> None: ...

    def loop(self, readings: Readings) -> Command: ...

    def telemetry(self) -> Telemetry: ...
