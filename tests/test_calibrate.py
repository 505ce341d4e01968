"""The motors fitted back from drive logs: three mice of known, different motors, each
logged by drive and fitted by calibrate, and the fitted mouse run against its original."""

import subprocess
import sys
from pathlib import Path

import pytest
from helpers import open_maze

from mousesim import calibrate, mazegen
from mousesim.config import read_toml
from mousesim.drive import drive
from mousesim.errors import InputError
from mousesim.maze import EAST, NORTH, SOUTH, WEST, Maze
from mousesim.mouse import MouseDescription
from mousesim.runner import (
    Mission,
    MissionConfig,
    RunConfig,
    load_config,
    rolling_radius,
    wheel_radius_rolling,
)
from mousesim.sim import SimConfig, Simulator

FLOOR = open_maze(16, 16)
LEVELS = (30, 45, 60, 75, 90, 105)
"""From just above the dead band to about 40% duty: steps that stay clear of the posts."""
TOLERANCE = 0.03
MICE = {
    "the model's, motors 4% apart": (MouseDescription(), (1.02, 0.98)),
    "a stronger, draggier motor": (MouseDescription(
        motor_k_v_s_per_rad=0.0041, motor_resistance_ohm=21.0, gearbox_drag_nm=9e-4),
        (0.985, 1.015)),
    "a lighter mouse on 30:1 from a datasheet": (MouseDescription(
        gear_ratio=30, motor_rated_voltage_v=6, motor_no_load_rpm=21_000,
        motor_stall_torque_nm=0.02, mass_kg=0.095), (1.0, 1.0)),
}


def logged(tmp_path: Path, config: SimConfig) -> list[calibrate.StepLog]:
    logs = []
    for pwm in LEVELS:
        path = tmp_path / f"step{pwm}.csv"
        path.write_text(calibrate.log_text(drive(FLOOR, (pwm, pwm), 0.7, config)))
        logs.append(calibrate.read_log(path))
    return logs


@pytest.mark.parametrize("name", sorted(MICE))
def test_drive_logs_are_fitted_back_within_three_percent(tmp_path, name):
    mouse, factors = MICE[name]
    truth = Simulator(FLOOR, SimConfig(mouse=mouse, motor_factors=factors)).drivetrain()
    # what the builder knows: the gearbox, the mass; not the motor
    known = MouseDescription(gear_ratio=mouse.gear_ratio, mass_kg=mouse.mass_kg)
    fitted = calibrate.fit(logged(tmp_path, SimConfig(mouse=mouse, motor_factors=factors)),
                           Simulator(FLOOR, SimConfig(mouse=known)).drivetrain())
    assert fitted.k_v_s_per_rad == pytest.approx(truth.k_v_s_per_rad, rel=TOLERANCE)
    assert fitted.resistance_ohm == pytest.approx(truth.resistance_ohm, rel=TOLERANCE)
    assert fitted.drag_nm == pytest.approx(truth.drag_nm, rel=TOLERANCE)
    mean = sum(factors) / 2
    for got, drawn in zip(fitted.factors, factors):
        assert got == pytest.approx(drawn / mean, rel=TOLERANCE / 3)


def test_the_fitted_mouse_runs_as_its_original(tmp_path):
    """drive --csv, calibrate, run --config: the same outcome and cells, times within
    2%, on the mouse with the stronger, draggier motor."""
    mouse, factors = MICE["a stronger, draggier motor"]
    original = MissionConfig(mouse=mouse, sim=SimConfig(motor_factors=factors),
                             run=RunConfig(time_limit_s=120))
    logs = logged(tmp_path, original.sim)
    measured = []
    for option, pwm, seconds, figure in (("--straight", (60, 60), 2.0, "path_m"),
                                         ("--spin", (-50, 50), 5.0, "turns")):
        result = drive(FLOOR, pwm, seconds, original.sim)
        path = tmp_path / f"{option[2:]}.csv"
        path.write_text(calibrate.log_text(result))
        measured += [option, str(path), str(result[figure])]
    fitted_path = tmp_path / "fitted.toml"
    result = subprocess.run(
        [sys.executable, "-m", "mousesim", "calibrate", *map(str, (log.path for log in logs)),
         *measured, "-o", str(fitted_path), "--world", "ideal"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "speed per volt" in result.stdout and "bias voltage" in result.stdout
    assert "rolling radius" in result.stdout and "track" in result.stdout
    fitted = load_config(fitted_path, "ideal")
    assert fitted.mouse.motor_k_v_s_per_rad == pytest.approx(0.0041, rel=TOLERANCE)
    assert fitted.mouse.wheel_diameter_m == pytest.approx(0.032, rel=0.002)
    assert fitted.mouse.track_m == pytest.approx(0.074, rel=0.005)
    maze = mazegen.generate(3, 6, 6)
    reports = [Mission(maze, MissionConfig(mouse=c.mouse, sim=c.sim, run=original.run),
                       seed=0).run() for c in (original, fitted)]
    a, b = reports
    assert a["success"] and b["success"]
    assert a["speedrun"]["path"] == b["speedrun"]["path"]
    assert a["explore"]["cells_visited"] == b["explore"]["cells_visited"]
    for part in ("explore", "speedrun"):
        assert b[part]["sim_time_s"] == pytest.approx(a[part]["sim_time_s"], rel=0.02)


def test_a_measured_straight_and_spin_fit_the_wheels_and_the_track(tmp_path):
    """A mouse on 36 mm wheels on an 80 mm track, described as callipers and a ruler
    guessed (35.5 mm, 78 mm): drive's straight (its path's length) and spin (its turns)
    fitted back to the wheels that roll as the original's and to its track, and the
    fitted mouse's model built so."""
    truth = MouseDescription(wheel_diameter_m=0.036, track_m=0.080, wheel_width_m=0.008)
    guess = MouseDescription(wheel_diameter_m=0.0355, track_m=0.078, wheel_width_m=0.008)
    config = SimConfig(mouse=truth, motor_factors=(1.02, 0.98))  # it curves a little
    straight, spin = drive(FLOOR, (60, 60), 2.0, config), drive(FLOOR, (-50, 50), 5.0, config)
    paths = {}
    for name, result in (("straight", straight), ("spin", spin)):
        paths[name] = tmp_path / f"{name}.csv"
        paths[name].write_text(calibrate.log_text(result))
    described = Simulator(FLOOR, SimConfig(mouse=guess))
    rolling = calibrate.fit_rolling((paths["straight"], straight["path_m"]),
                                    (paths["spin"], spin["turns"]), described.drivetrain(),
                                    rolling_radius(described))
    original = Simulator(FLOOR, config)
    assert rolling.rolling_radius_m == pytest.approx(rolling_radius(original), rel=0.002)
    assert rolling.track_m == pytest.approx(0.080, rel=0.005)
    wheel = wheel_radius_rolling(rolling.rolling_radius_m, described.scale)
    fit = calibrate.Fit(k_v_s_per_rad=0.004, resistance_ohm=20.0, drag_nm=5e-4,
                        factors=(1.0, 1.0), tau_s=0.09, residual_rad=0.0,
                        line_residual_rad_s=0.0)
    tables = calibrate.fitted_tables(fit, {"wheel_width_m": 0.008}, {}, rolling, wheel)
    built = Simulator(FLOOR, SimConfig(mouse=MouseDescription(**tables["mouse"])))
    assert built.wheel_radius == pytest.approx(0.018, rel=0.002)
    assert built.track == pytest.approx(0.080, rel=0.005)


def test_a_straight_or_spin_that_cannot_be_is_an_error(tmp_path):
    result = drive(FLOOR, (60, 60), 0.5, SimConfig())
    log = tmp_path / "straight.csv"
    log.write_text(calibrate.log_text(result))
    drivetrain = Simulator(FLOOR).drivetrain()
    with pytest.raises(InputError, match="opposite ways"):
        calibrate.fit_rolling(None, (log, 2.0), drivetrain, 0.016)
    with pytest.raises(InputError, match="are the length and the encoder's counts right"):
        calibrate.fit_rolling((log, result["path_m"] * 1000), None, drivetrain, 0.016)


def test_the_fitted_config_keeps_the_description(tmp_path):
    base = tmp_path / "base.toml"
    base.write_text("[sim]\nbattery_voltage = 7.4\n[mouse]\nmass_kg = 0.1\ngear_ratio = 20\n"
                    "motor_rated_voltage_v = 6\nmotor_no_load_rpm = 16000\n"
                    "motor_stall_torque_nm = 0.0167\n")
    fit = calibrate.Fit(k_v_s_per_rad=0.004, resistance_ohm=20.0, drag_nm=5e-4,
                        factors=(1.01, 0.99), tau_s=0.09, residual_rad=0.01,
                        line_residual_rad_s=0.01)
    tables = read_toml(base)[0]
    out = calibrate.fitted_tables(fit, tables["mouse"], tables["sim"])
    assert out["mouse"] == {"mass_kg": 0.1, "gear_ratio": 20, "motor_k_v_s_per_rad": 0.004,
                            "motor_resistance_ohm": 20.0, "gearbox_drag_nm": 5e-4}
    assert out["sim"] == {"battery_voltage": 7.4, "motor_factors": [1.01, 0.99]}


@pytest.mark.parametrize("text, words", [
    ("t_s,pwm_left\n0.1,50\n", "line 1: the header lacks pwm_right"),
    ("t_s,pwm_left,pwm_right,counts_left,counts_right\n"
     + "".join(f"{i / 500},50,50,{i},{i}\n" for i in range(30)) + "0.9,60,60,31,31\n",
     "line 32: the PWM changes"),
    ("t_s,pwm_left,pwm_right,counts_left,counts_right\n0.002,50,50,x,0\n",
     "line 2: not a row of numbers"),
    ("t_s,pwm_left,pwm_right,counts_left,counts_right\n0.002,50,50,0,0\n",
     "1 samples: the log needs 20"),
])
def test_a_malformed_log_is_an_error_at_its_line(tmp_path, text, words):
    path = tmp_path / "log.csv"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        calibrate.read_log(path)
    assert words in str(error.value) and "log.csv" in str(error.value)


def test_logs_of_a_mouse_held_by_a_wall_or_at_one_pwm_are_refused(tmp_path):
    walled = Maze.from_cell_walls(4, 4, lambda c, d: d == NORTH and c == (0, 0) or (
        d == WEST and c[0] == 0) or (d == EAST and c[0] == 3) or (d == SOUTH and c[1] == 0)
        or (d == NORTH and c[1] == 3), name="walled")  # a wall across the start cell
    drivetrain = Simulator(FLOOR).drivetrain()
    held = []
    for pwm in (80, 120):
        path = tmp_path / f"held{pwm}.csv"
        path.write_text(calibrate.log_text(drive(walled, (pwm, pwm), 2.0)))
        held.append(calibrate.read_log(path))
    with pytest.raises(InputError, match="stopped or pushed"):
        calibrate.fit(held, drivetrain)
    with pytest.raises(InputError, match="2 PWMs at least"):
        calibrate.fit(logged(tmp_path, SimConfig())[:1], drivetrain)


def test_a_mouse_faster_per_pwm_is_told_how_far_to_set_its_firmware_back():
    model = Simulator(FLOOR).drivetrain()
    larger = Simulator(FLOOR, SimConfig(mouse=MouseDescription(
        wheel_diameter_m=0.040, wheel_width_m=0.010, track_m=0.080))).drivetrain()
    fit = calibrate.Fit(k_v_s_per_rad=model.k_v_s_per_rad, resistance_ohm=25.7,
                        drag_nm=6e-4, factors=(1.0, 1.0), tau_s=0.09, residual_rad=0.0,
                        line_residual_rad_s=0.0)
    advice = calibrate.firmware_advice(fit, larger, model)
    assert "1.25x as fast per PWM" in advice and "about 0.80x those PWMs" in advice
    assert calibrate.firmware_advice(fit, model, model) == ""
