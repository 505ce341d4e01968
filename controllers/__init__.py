"""The mouse firmware: it sees sensor readings and sets motor PWM, nothing else.

In layers, bottom up (docs/firmware.md): ``hal`` (the boundary), ``config``,
``profile``, ``odometry``, ``sensing``, ``steering`` (the wall-centering and
encoder PIDs), ``motion`` (the move queue), ``wallmap`` and ``strategies``,
``budget`` (the proof's time budget), ``planner``, and ``firmware`` (the FSM).
This package never imports mujoco or rerun: it could be ported back to the
real mouse line for line.
"""

from .hal import PWM_MAX, TOF_OUT_OF_RANGE_MM, Command, Firmware, Readings, Telemetry

__all__ = ["PWM_MAX", "TOF_OUT_OF_RANGE_MM", "Command", "Firmware", "Readings", "Telemetry"]
