"""The motors fitted to a drive log of the real mouse: ``python -m mousesim calibrate``.

A builder records straights from rest, each at one PWM for both wheels (open loop,
on a flat floor, as ukmars/mazerunner-core's calibration does), at a few PWMs
between just above the dead band and about half duty. Each log is a CSV file, a row
per sample::

    t_s,pwm_left,pwm_right,counts_left,counts_right[,supply_v]

time since the step began (s), the PWM of each motor (-255..255), each encoder's
counts since the start, and the battery's voltage if the mouse measures it (else
the description's nominal voltage is taken). ``drive --csv`` writes the same
format from the simulated mouse, and prints its path's length and its turns.

Each wheel of each log is fitted to a first-order step: the wheel's angle
``w (t - tau (1 - exp(-t / tau)))``, which gives its steady speed ``w`` and the time
constant ``tau``. A DC gearmotor's steady speed is linear in its voltage,
``w = f V / (G K) - D R / (G K)²``: the slope over the logs gives each motor's
``f / (G K)`` (its factor ``f`` against the pair's mean, and the constant K), the
intercept the drag ``D`` at the wheel (the gearbox's and the skids' sliding on the
floor: the description's skids are taken out). The time constant is
``J / ((G K)² / R + c)``, with ``J`` what the motor accelerates on a straight (the
rotor, the wheel, half the mouse at the tyre): it gives the effective resistance R.

A measured straight (its length along its path) gives the rolling radius: the
length over the wheels' mean angle. Spins on the spot of a counted number of turns
give the track: the wheels' arcs, at that rolling radius, over the turns' angle.
Both logs take any PWMs (a pushed straight reads PWM 0).

What it needs from the description, and cannot fit: the gear ratio, the encoder's
counts, the mass and the rotor's inertia (behind ``J``), the wheel's size unless a
straight gives it. What it cannot tell apart: the gearbox's drag from the skids' (it
takes the description's skids as they are), a motor's constant from its share of the
battery's voltage (a motor factor and K are one slope per wheel; the pair's mean is
K), and the two wheels' sizes (a straight gives their mean).
"""

from __future__ import annotations

import csv
import math
import statistics
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.hal import PWM_MAX

from .errors import InputError
from .sim import Drivetrain

COLUMNS = ("t_s", "pwm_left", "pwm_right", "counts_left", "counts_right")
SUPPLY = "supply_v"
TAU_RANGE_S = (0.005, 2.0)
TAU_CANDIDATES = 600
"""Time constants tried, spaced evenly in their logarithm over TAU_RANGE_S."""
MIN_ROWS = 20
MIN_COUNT_ROWS = 2
"""A straight's or a spin's log: its first and last counts."""
ADVICE_THRESHOLD = 0.05
"""A speed per PWM this close to the model mouse's needs no other firmware speeds."""
MAX_RADIUS_FACTOR = 1.5
"""A rolling radius further than this factor from the described wheel's is a mistake
(the length in mm, the counts of another encoder)."""
MIN_LEVELS = 2
MAX_STEP_RESIDUAL_RAD = 0.1
"""A wheel further than this (rms) from a first-order step was stopped or pushed (a
wall, a post, slipping tyres): its log is not a motor's step."""


@dataclass(frozen=True)
class StepLog:
    """One straight from rest at a fixed PWM."""

    path: str
    t_s: np.ndarray
    pwm: tuple[int, int]
    counts: np.ndarray
    """Per sample, (left, right)."""
    supply_v: np.ndarray | None


def _read_table(path: str | Path, min_rows: int) -> np.ndarray:
    """A drive log's rows (its COLUMNS, then SUPPLY if it has one); a malformed one is an
    error naming the file and line."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(path, None, f"cannot read the log: {error}") from None
    if not rows:
        raise InputError(path, None, "an empty log")
    header = [name.strip() for name in rows[0]]
    missing = [name for name in COLUMNS if name not in header]
    if missing:
        raise InputError(path, "line 1", f"the header lacks {', '.join(missing)}; "
                         f"a log's columns: {','.join(COLUMNS)}[,{SUPPLY}]")
    wanted = [*COLUMNS, *([SUPPLY] if SUPPLY in header else [])]
    index = [header.index(name) for name in wanted]
    values = []
    for number, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        try:
            values.append([float(row[i]) for i in index])
        except (ValueError, IndexError):
            raise InputError(path, f"line {number}", "not a row of numbers for "
                             f"{','.join(wanted)}: {','.join(row)}") from None
    if len(values) < min_rows:
        raise InputError(path, None, f"{len(values)} samples: the log needs {min_rows} at "
                         "least")
    data = np.array(values)
    for number, row in enumerate(data, start=2):
        if not np.all(np.isfinite(row)):
            raise InputError(path, f"line {number}", "a value that is not a finite number")
    if np.any(np.diff(data[:, 0]) <= 0):
        raise InputError(path, None, "the times do not increase")
    return data


def read_log(path: str | Path) -> StepLog:
    """A motors' step log; a malformed one is an error naming the file and line."""
    data = _read_table(path, MIN_ROWS)
    pwm = (int(data[0, 1]), int(data[0, 2]))
    for number, row in enumerate(data, start=2):
        if (row[1], row[2]) != pwm:
            raise InputError(path, f"line {number}", "the PWM changes: a log is one step "
                             "from rest at one PWM")
    if not (0 < pwm[0] <= PWM_MAX and 0 < pwm[1] <= PWM_MAX):
        raise InputError(path, "line 2", f"PWM {pwm[0]}/{pwm[1]}: the fit takes straights "
                         "forwards, both PWMs within 1..255")
    return StepLog(path=str(path), t_s=data[:, 0] - data[0, 0] + (data[1, 0] - data[0, 0]),
                   pwm=pwm, counts=data[:, 3:5],
                   supply_v=data[:, 5] if data.shape[1] > 5 else None)


def read_counts(path: str | Path) -> tuple[float, float]:
    """The counts each encoder gained over a log (a measured straight or spin, at any
    PWMs, driven or pushed)."""
    data = _read_table(path, MIN_COUNT_ROWS)
    return float(data[-1, 3] - data[0, 3]), float(data[-1, 4] - data[0, 4])


@dataclass(frozen=True)
class Rolling:
    """The wheels as a measured straight and spin show them."""

    rolling_radius_m: float | None
    """From a straight of known length: its length over the wheels' mean angle."""
    track_m: float | None
    """From spins of a counted number of turns: the wheels' arcs over the turns' angle
    (the track the tyres' contact patches spin on)."""


def fit_rolling(straight: tuple[str, float] | None, spin: tuple[str, float] | None,
                drivetrain: Drivetrain, rolling_radius_m: float) -> Rolling:
    """The rolling radius from ``straight`` (a log and the metres its mouse went, along
    its path) and the track from ``spin`` (a log and the turns its mouse spun on the
    spot), by the straight's rolling radius if there is one, else ``rolling_radius_m``
    (the description's)."""
    per_rad = 2 * math.pi / drivetrain.counts_per_wheel_rev
    radius = None
    if straight is not None:
        path, metres = straight
        left, right = read_counts(path)
        mean_rad = (left + right) / 2 * per_rad
        if mean_rad <= 0 or metres <= 0:
            raise InputError(path, None, f"{metres:g} m for {left:g} and {right:g} counts: a "
                             "straight goes forwards, its length measured along it")
        radius = metres / mean_rad
        if abs(math.log(radius / rolling_radius_m)) > math.log(MAX_RADIUS_FACTOR):
            raise InputError(path, None, f"a rolling radius of {radius * 1000:.2f} mm, the "
                             f"described wheel's is {rolling_radius_m * 1000:.2f}: are the "
                             "length and the encoder's counts right?")
    track = None
    if spin is not None:
        path, turns = spin
        left, right = read_counts(path)
        if turns <= 0 or left * right >= 0:
            raise InputError(path, None, f"{turns:g} turns for {left:g} and {right:g} counts: "
                             "a spin on the spot turns the wheels opposite ways")
        arcs_m = (abs(left) + abs(right)) * per_rad * (radius or rolling_radius_m)
        track = arcs_m / (2 * math.pi * turns)
    return Rolling(rolling_radius_m=radius, track_m=track)


def log_text(result: dict) -> str:
    """A :func:`mousesim.drive.drive` result as a drive log (CSV)."""
    lines = [",".join((*COLUMNS, SUPPLY))]
    left, right = result["pwm"]
    for t, (cl, cr), volts in zip(result["t_s"], result["encoders"], result["supply_v"]):
        lines.append(f"{t:.6f},{left},{right},{cl},{cr},{volts:.4f}")
    return "\n".join(lines) + "\n"


def fit_step(t_s: np.ndarray, angle: np.ndarray) -> tuple[float, float, float]:
    """The steady speed (rad/s), the time constant (s) and the rms residual (rad) of a
    first-order step from rest fitted to a wheel's angle."""
    best = (math.inf, 0.0, 0.0)
    for tau in np.geomspace(*TAU_RANGE_S, TAU_CANDIDATES):
        basis = t_s - tau * (1 - np.exp(-t_s / tau))
        speed = float(basis @ angle / (basis @ basis))
        error = float(np.sum((angle - speed * basis) ** 2))
        if error < best[0]:
            best = (error, float(tau), speed)
    error, tau, speed = best
    return speed, tau, math.sqrt(error / len(t_s))


@dataclass(frozen=True)
class Fit:
    """The motors as the logs show them, in the description's terms."""

    k_v_s_per_rad: float
    resistance_ohm: float
    drag_nm: float
    """The gearbox's, at the wheel (the skids' taken out)."""
    factors: tuple[float, float]
    """Each motor's drive against the pair's mean."""
    tau_s: float
    residual_rad: float
    """The steps' rms residual, worst wheel and log."""
    line_residual_rad_s: float
    """The steady speeds' rms off their line in the voltage."""

    def speed_per_volt_mps(self, drivetrain: Drivetrain) -> float:
        return drivetrain.wheel_radius_m / (drivetrain.gear * self.k_v_s_per_rad)

    def bias_v(self, drivetrain: Drivetrain) -> float:
        """The voltage the motors need before the mouse moves."""
        total = self.drag_nm + drivetrain.skid_drag_nm
        return total * self.resistance_ohm / (drivetrain.gear * self.k_v_s_per_rad)


def fit(logs: list[StepLog], drivetrain: Drivetrain) -> Fit:
    """The motors fitted to ``logs`` for a mouse built as ``drivetrain`` says."""
    levels = {log.pwm for log in logs}
    if len(levels) < MIN_LEVELS:
        raise InputError(logs[0].path if logs else None, None,
                         f"{len(levels)} PWM level(s): the fit needs straights at "
                         f"{MIN_LEVELS} PWMs at least, as far apart as the motors allow")
    per_rad = 2 * math.pi / drivetrain.counts_per_wheel_rev
    points: dict[int, list[tuple[float, float]]] = {0: [], 1: []}
    taus, residuals = [], []
    for log in logs:
        volts = (float(np.mean(log.supply_v)) if log.supply_v is not None
                 else drivetrain.battery_voltage)
        for wheel in (0, 1):
            speed, tau, residual = fit_step(log.t_s, log.counts[:, wheel] * per_rad)
            if residual > MAX_STEP_RESIDUAL_RAD:
                raise InputError(log.path, None, f"the {('left', 'right')[wheel]} wheel is "
                                 f"{residual:.2f} rad (rms) off a motor's step from rest: "
                                 "was the mouse stopped or pushed (a wall, a post)? Record "
                                 "the straights on an open floor")
            points[wheel].append((volts * log.pwm[wheel] / PWM_MAX, speed))
            taus.append(tau)
            residuals.append(residual)
    slopes, intercepts, line_errors = [], [], []
    for wheel in (0, 1):
        x, y = np.array(points[wheel]).T
        slope, intercept = np.polyfit(x, y, 1)
        slopes.append(float(slope))
        intercepts.append(float(intercept))
        line_errors.append(float(np.sqrt(np.mean((y - slope * x - intercept) ** 2))))
    mean_slope = sum(slopes) / 2
    gk = 1 / mean_slope  # G K, from the pair's mean
    tau = statistics.median(taus)
    emf_damping = drivetrain.inertia_kgm2 / tau - drivetrain.damping
    if emf_damping <= 0:
        raise InputError(logs[0].path, None, f"a time constant of {tau:.3f} s is longer than "
                         "the described mouse's inertia allows: is its mass right?")
    resistance = gk**2 / emf_damping
    drag = -sum(intercepts) / 2 * gk**2 / resistance - drivetrain.skid_drag_nm
    return Fit(k_v_s_per_rad=gk / drivetrain.gear, resistance_ohm=resistance,
               drag_nm=max(0.0, drag), factors=(slopes[0] / mean_slope, slopes[1] / mean_slope),
               tau_s=tau, residual_rad=max(residuals), line_residual_rad_s=max(line_errors))


def comparison(result: Fit, drivetrain: Drivetrain) -> str:
    """The fitted constants beside the described mouse's, for people."""
    d = drivetrain
    built = Fit(k_v_s_per_rad=d.k_v_s_per_rad, resistance_ohm=d.resistance_ohm,
                drag_nm=d.drag_nm, factors=(1.0, 1.0),
                tau_s=d.inertia_kgm2 / ((d.gear * d.k_v_s_per_rad) ** 2 / d.resistance_ohm
                                        + d.damping), residual_rad=0.0,
                line_residual_rad_s=0.0)
    rows = [("", "fitted", "described"),
            ("K (V s/rad)", f"{result.k_v_s_per_rad:.5f}", f"{built.k_v_s_per_rad:.5f}"),
            ("R (ohm)", f"{result.resistance_ohm:.2f}", f"{built.resistance_ohm:.2f}"),
            ("gearbox drag (N m)", f"{result.drag_nm:.2e}", f"{built.drag_nm:.2e}"),
            ("motor factors", f"{result.factors[0]:.4f} / {result.factors[1]:.4f}", "-"),
            ("speed per volt (m/s/V)", f"{result.speed_per_volt_mps(d):.4f}",
             f"{built.speed_per_volt_mps(d):.4f}"),
            ("bias voltage (V)", f"{result.bias_v(d):.3f}", f"{built.bias_v(d):.3f}"),
            ("time constant (s)", f"{result.tau_s:.4f}", f"{built.tau_s:.4f}")]
    widths = [max(len(r[i]) for r in rows) for i in range(2)]
    table = [f"{a:>{widths[0]}}  {b:<{widths[1]}}  {c}".rstrip() for a, b, c in rows]
    return "\n".join([*table, f"{'residuals':>{widths[0]}}  {result.residual_rad * 1000:.1f} "
                       f"mrad of wheel angle (worst step), {result.line_residual_rad_s:.3f} "
                       "rad/s of steady speed off its line in the voltage"])


def firmware_advice(result: Fit, drivetrain: Drivetrain, model: Drivetrain) -> str:
    """How the fitted mouse's speed per PWM compares with the model mouse's, whose
    motors the firmware's PWM speeds were tuned for (``model``: its drivetrain)."""
    ratio = result.speed_per_volt_mps(drivetrain) / (
        model.wheel_radius_m / (model.gear * model.k_v_s_per_rad))
    if abs(ratio - 1) < ADVICE_THRESHOLD:
        return ""
    return (f"this mouse goes {ratio:.2f}x as fast per PWM as the model's, whose motors "
            "[firmware]'s PWM speeds (base_pwm, search_turn_pwm, turn_pwm; "
            f"[halfsize]'s too) are tuned for: about {1 / ratio:.2f}x those PWMs drive it at "
            "the same speeds (examples/mouse-fast.toml)")


def rolling_comparison(rolling: Rolling, rolling_radius_m: float, track_m: float) -> str:
    """The straight's and the spin's figures beside the described mouse's, for people."""
    lines = []
    if rolling.rolling_radius_m is not None:
        per_turn_mm = rolling.rolling_radius_m * 2 * math.pi * 1000
        lines.append(f"rolling radius {rolling.rolling_radius_m * 1000:.3f} mm (described "
                     f"{rolling_radius_m * 1000:.3f}): {per_turn_mm:.2f} mm of floor per "
                     "wheel turn")
    if rolling.track_m is not None:
        lines.append(f"track {rolling.track_m * 1000:.2f} mm (described {track_m * 1000:.2f})")
    return "\n".join(lines)


def fitted_tables(result: Fit, mouse: dict, sim: dict, rolling: Rolling | None = None,
                  wheel_radius_m: float | None = None) -> dict:
    """The config tables of the fitted mouse: the description's, with its motor as fitted
    (by K and R) and the two motors' factors; with ``rolling``, its wheels' diameter
    (``wheel_radius_m``: the tyre that rolls as measured) and its track."""
    motor = {key: value for key, value in mouse.items()
             if key not in ("motor_rated_voltage_v", "motor_no_load_rpm",
                            "motor_stall_torque_nm")}
    motor.update(motor_k_v_s_per_rad=round(result.k_v_s_per_rad, 7),
                 motor_resistance_ohm=round(result.resistance_ohm, 4),
                 gearbox_drag_nm=round(result.drag_nm, 8))
    if wheel_radius_m is not None:
        motor["wheel_diameter_m"] = round(2 * wheel_radius_m, 7)
    if rolling is not None and rolling.track_m is not None:
        motor["track_m"] = round(rolling.track_m, 7)
    return {"sim": {**sim, "motor_factors": [round(f, 5) for f in result.factors]},
            "mouse": motor}
