"""The mouse firmware: it sees sensor readings and sets motor PWM, nothing else.

This package never imports mujoco or rerun: it could be ported back to the
real mouse line for line.
"""

from .hal import PWM_MAX, TOF_OUT_OF_RANGE_MM, Command, Firmware, Readings, Telemetry

__all__ = ["PWM_MAX", "TOF_OUT_OF_RANGE_MM", "Command", "Firmware", "Readings", "Telemetry"]
