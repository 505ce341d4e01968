"""Open-loop driving for system identification: fixed PWM, recorded time series."""

from __future__ import annotations

import numpy as np

from controllers.hal import Command

from .maze import Maze
from .sim import SimConfig, Simulator


def drive(maze: Maze, pwm: tuple[int, int], seconds: float, config: SimConfig | None = None,
          seed: int = 0, progress=None) -> dict:
    """Drive at fixed PWM for ``seconds``; time series at the control period.

    Pose is ground truth in the maze frame (m, rad); encoders in counts; wheel
    speeds in rad/s; ToF readings in mm as the firmware would see them; the battery's
    voltage under load (V) and each motor's winding current (A); ``touches`` the
    running count of wall contacts.
    """
    sim = Simulator(maze, config, seed=seed)
    command = Command(pwm_left=pwm[0], pwm_right=pwm[1])
    periods = round(seconds / sim.config.control_period_s)
    series = {"t_s": [], "pose": [], "encoders": [], "wheel_speed_rad_s": [],
              "tof_mm": {name: [] for name in sim.tof_names}, "supply_v": [],
              "motor_current_a": [], "touches": []}
    for _ in range(periods):
        readings = sim.step(command)
        truth = sim.truth()
        series["t_s"].append(round(truth.t_s, 6))
        series["pose"].append([truth.x, truth.y, truth.yaw])
        series["encoders"].append(list(readings.encoders))
        series["wheel_speed_rad_s"].append(list(truth.wheel_speed))
        for name, value in readings.tof_mm.items():
            series["tof_mm"][name].append(value)
        series["supply_v"].append(sim.supply_v)
        series["motor_current_a"].append(list(sim.motor_currents))
        series["touches"].append(sim.touches)
        if progress is not None:
            progress(truth.t_s)
    return {
        "maze": maze.name,
        "pwm": list(pwm),
        "seconds": seconds,
        "seed": seed,
        "control_period_s": sim.config.control_period_s,
        "motor_factors": list(sim.motor_factors),
        "wheel_radius_m": [float(sim.model.geom(f"wheel_{side}_tyre").size[0])
                           for side in ("left", "right")],
        "touches_total": sim.touches,
        **_path_and_turns(series["pose"]),
        **series,
    }


def _path_and_turns(pose: list[list[float]]) -> dict:
    """How far the mouse went along its path (m) and how far it turned (whole turns,
    anticlockwise): what a builder measures of a straight and counts of a spin."""
    if not pose:
        return {"path_m": 0.0, "turns": 0.0}
    xy, yaw = np.array(pose)[:, :2], np.unwrap(np.array(pose)[:, 2])
    return {"path_m": float(np.sum(np.hypot(*np.diff(xy, axis=0).T))),
            "turns": float((yaw[-1] - yaw[0]) / (2 * np.pi))}
