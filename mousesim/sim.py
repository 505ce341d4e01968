"""The simulator: physics stepping, the motor driver, and the sensor models.

One :meth:`Simulator.step` is one control period: the firmware's PWM goes
through the motor driver (battery voltage times duty, per-motor mismatch) to
MuJoCo's ``dcmotor`` actuators, physics runs ``control_period / physics_period``
steps, and the sensor models turn MuJoCo's readouts into what the real parts
report (:class:`controllers.Readings`): ToF in whole millimetres with the
datasheet noise, range limits, out-of-range code, update period and hold;
encoder counts quantized at the real resolution; the SW41 button.

Ground truth (pose, velocity, cell, touches) is for the runner and the
recorder only, never for the firmware.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controllers.config import BEAM_ANGLE_SNAP_RAD, STRAIGHT_OUT_RAD, check_ranges
from controllers.hal import PWM_MAX, TOF_OUT_OF_RANGE_MM, Command, Readings

from .bound import PointMass
from .gyro import Gyro
from .maze import Maze
from .mouse import MouseDescription
from .world import TOF_SENSORS, WALL_GROUP, MazeBuild, MazeScale, World, build, motor_torque_factor


@dataclass(frozen=True, kw_only=True)
class ToFPart:
    """A time-of-flight part's datasheet figures (ST VL53L0X and VL6180X)."""

    name: str
    min_range_m: float
    """Below this the part is unreliable: noise grows and readings drop out."""
    max_range_m: float
    """Beyond this the part reads its out-of-range code."""
    update_period_s: float
    """Ranging period (timing budget) between new readings."""
    sigma_fraction: float
    """Standard deviation of the noise as a fraction of the distance."""
    sigma_floor_m: float
    """Smallest standard deviation of the noise."""
    field_of_view_rad: float
    """Full cone angle of the emitter."""

    @property
    def out_of_range_mm(self) -> int:
        return TOF_OUT_OF_RANGE_MM[self.name]


# VL53L0X: up to 2 m, ±3 % below 1.2 m taken as 2 sigma, 33 ms default timing
# budget, 25° field of view; unreliable below about 30 mm.
VL53L0X = ToFPart(name="vl53l0x", min_range_m=0.030, max_range_m=2.0, update_period_s=0.033,
                  sigma_fraction=0.015, sigma_floor_m=0.001,
                  field_of_view_rad=math.radians(25))
# VL6180X: 0 to 100 mm guaranteed, about 200 mm in good light, 1 mm resolution,
# 20 to 30 ms per ranging; ±2 mm typical taken as sigma beyond 100 mm doubled.
VL6180X = ToFPart(name="vl6180x", min_range_m=0.005, max_range_m=0.200, update_period_s=0.025,
                  sigma_fraction=0.01, sigma_floor_m=0.0015,
                  field_of_view_rad=math.radians(25))
TOF_PARTS = {p.name: p for p in (VL53L0X, VL6180X)}


CONE_CENTRE_SHARE = 1 - math.exp(-0.5)
"""The share of the beam the axis ray stands for: a Gaussian beam whose intensity falls
to 1/e^2 at the cone's edge carries this within half the cone's angle."""
CONE_RAY_SHARES = np.array([CONE_CENTRE_SHARE] + [(1 - CONE_CENTRE_SHARE) / 4] * 4)
"""Of the axis ray and the four at the cone's edge."""

REQUIRED_TOF_SENSORS = ("front", "left", "right")
"""The sensors the firmware's wall sensing reads."""
MAX_NOISE_SCALE = 100.0
MAX_BIAS_MM = 100.0
PHYSICS_PERIOD_RANGE_S = (1e-4, 0.005)
"""Finer than 0.1 ms only costs time; coarser than 5 ms and the wheel contacts go unstable."""
CONTROL_PERIOD_RANGE_S = (1e-4, 0.05)
BATTERY_RANGE_V = (1.0, 30.0)
TYRE_FRICTION_RANGE = (0.05, 5.0)
MOTOR_FACTOR_RANGE = (0.5, 1.5)
MAX_SUPPLY_RESISTANCE_OHM = 10.0
WINDING_RESISTANCE_RANGE_OHM = (0.5, 1000.0)
MAX_WHEEL_RADIUS_SPREAD = 0.05
MAX_DRAG_SPREAD = 0.9
MAX_BACKLASH_DEG = 10.0
WHEEL_CALIBRATION_ERROR = 0.0002
"""How well a builder measures the wheels' size ratio: a 2 m straight driven on equal
counts curves by 0.5 mm per 0.01% of difference, and a ruler reads the drift to a few
millimetres."""
DRIVETRAIN_STREAM = 0x64726976
GYRO_STREAM = 0x6779726F
SETTLE_S = 0.3
"""How long a copy of the world is left to settle before its contact forces are read."""
"""Seeds the drivetrain's draws apart from the motors' and the sensors': setting a
spread leaves every other draw as it was."""


@dataclass(frozen=True, kw_only=True)
class ToFConfig:
    """Time-of-flight sensor models."""

    sensors: tuple[str, ...] = ("front", "left", "right")
    """Which ToF sensors the mouse carries: any of front, left, right, front_left, front_right."""
    front_part: str = "vl53l0x"
    """Part of the front sensor (vl53l0x or vl6180x)."""
    side_part: str = "vl6180x"
    """Part of the side and diagonal sensors."""
    noise_scale: float = 1.0
    """Multiplier on the datasheet noise (0 = noiseless)."""
    bias_mm: float = 0.0
    """Constant offset added to every reading (mm), as an uncalibrated part has."""
    dropout_probability: float = 0.0
    """Chance that a new reading is lost and reads out of range."""
    rays: int = 1
    """Rays per sensor: 1 along the axis, or 5 (axis and four at the edge of the cone);
    with 5 the reading is the signal-weighted mean distance of what the cone meets."""
    status_fail_at_max: float = 0.0
    """Chance of a range-status failure (the part reports out of range: too little
    signal) for a target at the part's maximum range; it grows with the square of the
    distance, so at half the range it is a quarter of this."""
    status_fail_grazing: float = 0.0
    """Added chance of a range-status failure for a target seen edge-on; it grows with
    one minus the cosine of the angle of incidence (0 head-on)."""
    crosstalk_probability: float = 0.0
    """Chance that a ranging reads short: a spurious near return (cover-glass
    crosstalk), anywhere between the part's minimum range and the true distance."""
    latency: bool = False
    """Each reading is of the distance at the middle of its ranging window, reported at
    the window's end (the part averages over its timing budget); off: of the distance at
    the end."""

    def __post_init__(self) -> None:
        for name in self.sensors:
            if name not in TOF_SENSORS:
                raise ValueError(f"sensors: unknown ToF sensor {name!r}; "
                                 f"valid: {', '.join(TOF_SENSORS)}")
        if len(set(self.sensors)) != len(self.sensors):
            raise ValueError(f"sensors: each sensor once, not {list(self.sensors)}")
        missing = [name for name in REQUIRED_TOF_SENSORS if name not in self.sensors]
        if missing:
            raise ValueError(f"sensors: the firmware needs {', '.join(missing)} too")
        for key in ("front_part", "side_part"):
            if getattr(self, key) not in TOF_PARTS:
                raise ValueError(f"{key}: unknown ToF part {getattr(self, key)!r}; "
                                 f"valid: {', '.join(TOF_PARTS)}")
        check_ranges(self, {"noise_scale": (0.0, MAX_NOISE_SCALE),
                            "bias_mm": (-MAX_BIAS_MM, MAX_BIAS_MM),
                            "dropout_probability": (0.0, 1.0),
                            "status_fail_at_max": (0.0, 1.0),
                            "status_fail_grazing": (0.0, 1.0),
                            "crosstalk_probability": (0.0, 1.0)})
        if self.rays not in (1, 5):
            raise ValueError(f"rays must be 1 or 5, not {self.rays}")

    def part(self, sensor: str) -> ToFPart:
        return TOF_PARTS[self.front_part if sensor == "front" else self.side_part]


@dataclass(frozen=True, kw_only=True)
class Drivetrain:
    """One wheel's drive as built: the motor, and what it drives on a straight."""

    gear: float
    counts_per_wheel_rev: float
    battery_voltage: float
    wheel_radius_m: float
    k_v_s_per_rad: float
    resistance_ohm: float
    """The effective one, of the torque line."""
    drag_nm: float
    """The gearbox's dry friction at the wheel."""
    damping: float
    """The wheel joint's viscous damping (N m s/rad)."""
    inertia_kgm2: float
    """What the motor accelerates per wheel on a straight, at the wheel: the rotor (times
    the gear ratio squared), the wheel, and half the mouse's mass at the tyre's radius."""
    skid_drag_nm: float
    """The skids' sliding friction on the floor, as a torque at each wheel."""


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    """The simulated mouse and its imperfections. Every random draw comes from ``seed``."""

    physics_period_s: float = 0.001
    """MuJoCo timestep (s)."""
    control_period_s: float = 0.002
    """Firmware loop period (s); a whole multiple of the physics period."""
    battery_voltage: float = 7.4
    """Battery voltage (V) that full PWM puts across a motor (2S LiPo, nominal)."""
    motor_mismatch: float = 0.03
    """Standard deviation of each motor's drive factor (0 = identical motors): the spread
    of no-load speed and stall torque between two motors of one type, both in proportion,
    modelled as a factor on the voltage the motor sees."""
    motor_factors: tuple[float, float] | None = None
    """The left and right motors' drive factors, forced (e.g. [1.04, 0.96]) instead of
    drawn from motor_mismatch: to test a known mismatch."""
    battery_resistance_ohm: float = 0.0
    """Internal resistance of the battery and its wiring, shared by both motors: the
    voltage sags by it times the current drawn (0 = a stiff supply)."""
    winding_resistance_ohm: float = 16.7
    """The motors' winding resistance, which sets the current they draw (an N20 6 V
    class motor stalls at 0.36 A). The model's torque line is its effective resistance,
    this over the gearbox's efficiency (models/mouse.xml). Of the classic mouse's
    motors: the half-size mouse's smaller ones have it higher, as their torque is lower
    (:func:`mousesim.world.motor_torque_factor`)."""
    wheel_radius_spread: float = 0.0
    """Each tyre's radius as a factor within 1 -/+ this: a pair differs by up to twice it."""
    gearbox_drag_spread: float = 0.0
    """Each gearbox's drag (and so each motor's PWM dead band) as a factor within
    1 -/+ this."""
    backlash_deg: float = 0.0
    """Play in each gearbox, at the wheel: the motor shaft (and its encoder) turns this
    far before the wheel follows when the drive reverses."""
    tyre_friction: float = 1.5
    """Sliding friction coefficient of the tyres on the maze floor."""
    scale: str = ""
    """Maze scale, "classic" or "halfsize"; empty for the default by maze size."""
    tof: ToFConfig = field(default_factory=ToFConfig)
    mouse: MouseDescription = field(default_factory=MouseDescription,
                                    metadata={"configurable": False})
    """The mouse as built: a config file's [mouse] table (MissionConfig.mouse)."""
    maze: MazeBuild = field(default_factory=MazeBuild)
    """The maze as built: its parts off the rules' figures (``[sim.maze]``)."""

    def __post_init__(self) -> None:
        check_ranges(self, {"physics_period_s": PHYSICS_PERIOD_RANGE_S,
                            "control_period_s": CONTROL_PERIOD_RANGE_S,
                            "battery_voltage": BATTERY_RANGE_V,
                            "tyre_friction": TYRE_FRICTION_RANGE,
                            "battery_resistance_ohm": (0.0, MAX_SUPPLY_RESISTANCE_OHM),
                            "winding_resistance_ohm": WINDING_RESISTANCE_RANGE_OHM,
                            "wheel_radius_spread": (0.0, MAX_WHEEL_RADIUS_SPREAD),
                            "gearbox_drag_spread": (0.0, MAX_DRAG_SPREAD),
                            "backlash_deg": (0.0, MAX_BACKLASH_DEG)})
        ratio = self.control_period_s / self.physics_period_s
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"control_period_s ({self.control_period_s}) must be a whole multiple of"
                f" physics_period_s ({self.physics_period_s})")
        if self.motor_factors is not None and not all(
                MOTOR_FACTOR_RANGE[0] <= f <= MOTOR_FACTOR_RANGE[1] for f in self.motor_factors):
            raise ValueError(f"motor_factors must be within {MOTOR_FACTOR_RANGE[0]}.."
                             f"{MOTOR_FACTOR_RANGE[1]}, not {list(self.motor_factors)}")
        if not 0 <= self.motor_mismatch < 0.5:
            raise ValueError(f"motor_mismatch must be within 0..0.5, not {self.motor_mismatch}")
        if self.scale not in ("", "classic", "halfsize"):
            raise ValueError(f"scale must be classic or halfsize, not {self.scale!r}")

    @property
    def steps_per_control(self) -> int:
        return round(self.control_period_s / self.physics_period_s)


@dataclass(frozen=True)
class GroundTruth:
    """Where the mouse really is: for the runner and the recorder, never the firmware."""

    t_s: float
    x: float
    """Maze frame (m)."""
    y: float
    yaw: float
    """Heading (rad, 0 = east, pi/2 = north)."""
    speed: float
    """Forward speed (m/s)."""
    yaw_rate: float
    """Rotation rate (rad/s, positive anticlockwise)."""
    cell: tuple[int, int]
    wheel_speed: tuple[float, float]
    """Left and right wheel angular speeds (rad/s)."""


class PhysicsWarning(RuntimeError):
    """MuJoCo reported an instability or a limit."""


class Simulator:
    """The mouse in a maze world, stepped one control period at a time."""

    def __init__(self, maze: Maze, config: SimConfig | None = None, *, seed: int = 0,
                 world: World | None = None):
        self.config = config = config or SimConfig()
        self.seed = seed
        if world is None:
            from .world import scale_by_name

            world = build(maze, scale_by_name(config.scale) if config.scale else None,
                          rangefinders=False, build=config.maze, seed=seed,
                          mouse=config.mouse)
        self.world = world
        self.maze = maze
        self.model = model = world.model
        model.opt.timestep = config.physics_period_s
        # MuJoCo's sleeping leaves the world body's geoms (the maze: over 2,000 walls,
        # posts and floor panels in a 32x32 maze built to tolerances) out of each
        # step's kinematics; the mouse is never put to sleep, so its physics is the same.
        model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        model.tree_sleep_policy[:] = int(mujoco.mjtSleepPolicy.mjSLEEP_NEVER)
        self.scale: MazeScale = world.scale
        self.data = mujoco.MjData(model)
        self._rng = np.random.default_rng(seed)

        self._actuators = [model.actuator(f"motor_{s}").id for s in ("left", "right")]
        self._wheel_joints = [model.joint(f"wheel_{s}") for s in ("left", "right")]
        self._wheel_qpos = [int(j.qposadr[0]) for j in self._wheel_joints]
        self._wheel_dof = [int(j.dofadr[0]) for j in self._wheel_joints]
        self._wheel_geoms = [f"wheel_{s}_tyre" for s in ("left", "right")]
        self.gear = float(model.actuator_gear[self._actuators[0], 0])
        self.wheel_radius = float(model.geom("wheel_left_tyre").size[0])
        self.track = float(abs(model.body("wheel_left").pos[1] - model.body("wheel_right").pos[1]))
        self.counts_per_wheel_rev = config.mouse.encoder_counts() * self.gear
        self._counts_per_rad = self.counts_per_wheel_rev / (2 * math.pi)
        # Seeded imperfections, drawn once per run.
        drawn = tuple(
            float(1.0 + config.motor_mismatch * self._rng.standard_normal()) for _ in range(2))
        self.motor_factors = config.motor_factors or drawn  # drawn either way: same streams
        for side in ("left", "right"):
            model.geom(f"wheel_{side}_tyre").friction[0] = config.tyre_friction
        self._draw_drivetrain(config, seed)
        for panel, grip in world.floor_grip.items():  # a panel's own friction on the tyres
            model.geom(panel).friction[0] = config.tyre_friction * grip
        self._best_grip = max(world.floor_grip.values(), default=1.0)
        self._load_share: float | None = None
        # the motor driver: battery voltage times duty, times each motor's factor
        self._volts_per_pwm = tuple(config.battery_voltage * f / PWM_MAX
                                    for f in self.motor_factors)
        self.supply_v = config.battery_voltage
        """The battery's voltage under the last period's load (V)."""
        self.motor_currents = (0.0, 0.0)
        """Each motor's winding current over the last period (A)."""
        k = float(model.actuator_gainprm[self._actuators[0], 1])
        self._emf_v_per_rad_s = k * self.gear
        """Back-EMF at the motor per rad/s of the wheel."""
        self._drive_sign = [0, 0]
        """Which way each gearbox last drove (for the backlash): -1, 0 or 1."""
        self._winding_ohm = (config.winding_resistance_ohm
                             / motor_torque_factor(world.scale.mouse_scale))
        """This mouse's motors' winding resistance."""

        self._mouse_body = model.body("mouse").id
        self._root_qpos = int(model.joint("mouse_root").qposadr[0])
        self._root_dof = int(model.joint("mouse_root").dofadr[0])
        mouse = config.mouse
        has_gyro = world.scale.gyro if mouse.gyro is None else mouse.gyro
        self.gyro = None if not has_gyro else Gyro(
            noise_mdps_rthz=mouse.gyro_figure("gyro_noise_mdps_rthz"),
            bias_dps=mouse.gyro_figure("gyro_bias_dps"),
            bias_walk_dps_rts=mouse.gyro_figure("gyro_bias_walk_dps_rts"),
            lsb_mdps=mouse.gyro_figure("gyro_lsb_mdps"), period_s=config.control_period_s,
            rng=np.random.default_rng([seed, GYRO_STREAM]))
        """The yaw-rate part, if the mouse has one; its draws are its own."""
        self._gyro_mdps: int | None = None
        self._read_gyro()
        self._wall_geoms = frozenset(np.flatnonzero(model.geom_group == WALL_GROUP).tolist())
        """The walls and posts, which the mouse touches."""
        self._ray_groups = np.zeros(6, dtype=np.uint8)
        self._ray_groups[WALL_GROUP] = 1

        # ToF sensors: site ids, parts, phase of their ranging cycle, held values.
        self.tof_names = config.tof.sensors
        self._tof_sites = [model.site(f"tof_{n}").id for n in self.tof_names]
        self._tof_parts = [config.tof.part(n) for n in self.tof_names]
        self._tof_next = [float(self._rng.uniform(0, p.update_period_s)) for p in self._tof_parts]
        self._tof_due = min(self._tof_next)
        """The time of the next ranging of any part."""
        self._tof_mm = {n: p.out_of_range_mm for n, p in zip(self.tof_names, self._tof_parts)}
        self._tof_true_m = {n: math.nan for n in self.tof_names}
        self._tof_window = [math.inf] * len(self.tof_names)
        """Each part's distance at the start of its ranging window (with latency)."""
        self._cone = self._cone_directions(config.tof.rays)
        self._ray_geom = np.zeros(1, dtype=np.int32)
        self._ray_normal = np.zeros(3)
        self._reflectance = np.ones(model.ngeom)
        """Of each geom the rays can meet: white walls are 1."""
        for name, value in world.reflectance.items():
            self._reflectance[model.geom(name).id] = value

        self.distance_m = 0.0
        """How far the mouse has driven (m, ground truth, summed over control periods)."""
        self.touches = 0
        self.touch_log: list[tuple[float, float, float]] = []
        """Where each touch began: the time (s) and the first wall contact's x, y (m)."""
        self._last_touch_s = -math.inf
        self.button_until_s = -1.0
        self.physics_steps = 0
        self.command = Command()
        self.reset()

    # -- state ---------------------------------------------------------------

    def reset(self) -> None:
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("home").id)
        mujoco.mj_forward(self.model, self.data)
        self._update_tof(force=True)

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def press_button(self, duration_s: float = 0.1) -> None:
        """SW41 reads pressed for the next ``duration_s`` of simulated time."""
        self.button_until_s = self.time_s + duration_s

    # -- stepping ------------------------------------------------------------

    def _draw_drivetrain(self, config: SimConfig, seed: int) -> None:
        """Each wheel's radius and each gearbox's drag, off by their own draws."""
        model = self.model
        rng = np.random.default_rng([seed, DRIVETRAIN_STREAM])
        radii = []
        for side in ("left", "right"):
            radius, drag = (1 + spread * (2 * float(rng.random()) - 1) for spread in (
                config.wheel_radius_spread, config.gearbox_drag_spread))
            if config.wheel_radius_spread:
                for part in ("tyre", "rim"):
                    geom = model.geom(f"wheel_{side}_{part}")
                    geom.size[0] *= radius
                    # the bounds MuJoCo's collision culling compiled for the old size
                    model.geom_rbound[geom.id] = (geom.size[0] if part == "tyre"
                                                  else math.hypot(*geom.size[:2]))
                    model.geom_aabb[geom.id][3:] = [geom.size[0], geom.size[0], geom.size[0]]
                    if part == "rim":
                        model.geom_aabb[geom.id][5] = geom.size[1]
            model.dof_frictionloss[model.joint(f"wheel_{side}").dofadr[0]] *= drag
            radii.append(radius)
        self._backlash_rad = math.radians(config.backlash_deg)
        calibration = (1 + WHEEL_CALIBRATION_ERROR * (2 * float(rng.random()) - 1)
                       if config.wheel_radius_spread else 1.0)
        self.calibrated_wheel_ratio = radii[1] / radii[0] * calibration
        """The right wheel's radius over the left's as the builder measured it."""

    def step(self, command: Command) -> Readings:
        """Apply ``command`` for one control period; return the readings at its end."""
        self.command = command
        scale, ctrl, (left, right) = self._volts_per_pwm, self.data.ctrl, self._actuators
        pwm = (command.pwm_left, command.pwm_right)
        for i in (0, 1):  # the play is taken up the way the motor now drives
            if pwm[i]:
                self._drive_sign[i] = 1 if pwm[i] > 0 else -1
        sag = self._supply(pwm)
        ctrl[left] = sag * scale[0] * pwm[0]
        ctrl[right] = sag * scale[1] * pwm[1]
        x, y = self.position()
        mujoco.mj_step(self.model, self.data, self.config.steps_per_control)
        self.physics_steps += self.config.steps_per_control
        q = self.data.qpos
        self.distance_m += math.hypot(q[self._root_qpos] - x, q[self._root_qpos + 1] - y)
        self._check_warnings()
        self._count_touch()
        self._update_tof()
        self._read_gyro()
        return self.readings()

    def _supply(self, pwm: tuple[int, int]) -> float:
        """The battery's voltage under this period's load, as a share of its open
        voltage; sets :attr:`supply_v` and :attr:`motor_currents`.

        Each motor sees duty u_m times the supply V and draws (u_m V - e_m) / R, e_m its
        back-EMF; the battery gives V_oc - R_b sum(u_m I_m). Solved for V:
        V = (V_oc + (R_b / R) sum(u_m e_m)) / (1 + (R_b / R) sum(u_m^2))."""
        config = self.config
        v_oc, r_b, r_w = config.battery_voltage, config.battery_resistance_ohm, self._winding_ohm
        qvel, factors, k = self.data.qvel, self.motor_factors, self._emf_v_per_rad_s
        u0, u1 = factors[0] * pwm[0] / PWM_MAX, factors[1] * pwm[1] / PWM_MAX
        e0, e1 = k * qvel[self._wheel_dof[0]], k * qvel[self._wheel_dof[1]]
        volts = v_oc
        if r_b:  # every control period: plain floats, not arrays
            ratio = r_b / r_w
            volts = (v_oc + ratio * (u0 * e0 + u1 * e1)) / (1 + ratio * (u0 * u0 + u1 * u1))
        self.supply_v = volts
        self.motor_currents = ((u0 * volts - e0) / r_w, (u1 * volts - e1) / r_w)
        return volts / v_oc

    def readings(self) -> Readings:
        """What the firmware sees now."""
        t = self.data.time
        return Readings(
            t_ms=round(t * 1000),
            tof_mm=dict(self._tof_mm),
            encoders=self.encoder_counts(),
            button=t < self.button_until_s,
            gyro_mdps=self._gyro_mdps,
        )

    def _read_gyro(self) -> None:
        """The gyro's sample of this control period (once: readings() draws nothing)."""
        if self.gyro is not None:
            self._gyro_mdps = self.gyro.read(float(self.data.qvel[self._root_dof + 5]))

    def encoder_counts(self) -> tuple[int, int]:
        """Quadrature counts of each wheel: the motor shaft's angle at the encoder's
        resolution, which is the wheel's, ahead by half the gearbox's play in the way
        the motor last drove."""
        per_rad, q, sign = self._counts_per_rad, self.data.qpos, self._drive_sign
        play = self._backlash_rad / 2
        return (math.floor((q[self._wheel_qpos[0]] + play * sign[0]) * per_rad + 1e-9),
                math.floor((q[self._wheel_qpos[1]] + play * sign[1]) * per_rad + 1e-9))

    _BAD = (int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQVEL),
            int(mujoco.mjtWarning.mjWARN_BADQPOS))

    _BAD_INDEX = np.array(_BAD)

    def _check_warnings(self) -> None:
        counts = self.data.warning.number
        if not counts[self._BAD_INDEX].any():
            return  # the common case, every control period, in one look
        for kind in self._BAD:
            if counts[kind]:
                name = mujoco.mjtWarning(kind).name
                raise PhysicsWarning(f"MuJoCo warning {name} at t={self.time_s:.3f} s: "
                                     "unstable physics")

    TOUCH_GAP_S = 0.05
    """A contact that resumes within this time belongs to the same episode (rubbing)."""

    def _count_touch(self) -> None:
        # Sampled once per control period: a touch is a contact episode, and
        # episodes last far longer than one period.
        contacts = self.data.ncon
        touching = contacts and not self._wall_geoms.isdisjoint(
            self.data.contact.geom[:contacts].ravel().tolist())
        if touching:
            if self.time_s - self._last_touch_s > self.TOUCH_GAP_S:
                self.touches += 1
                self.touch_log.append((self.time_s, *self._wall_contact_xy(contacts)))
            self._last_touch_s = self.time_s

    def _wall_contact_xy(self, contacts: int) -> tuple[float, float]:
        """Where the first contact with a wall or post is (m, maze frame)."""
        contact, walls = self.data.contact, self._wall_geoms
        for i, (geom1, geom2) in enumerate(contact.geom[:contacts].tolist()):
            if geom1 in walls or geom2 in walls:
                return float(contact.pos[i][0]), float(contact.pos[i][1])
        raise AssertionError("no wall contact among the touching ones")

    @property
    def motor_volts(self) -> tuple[float, float]:
        """The voltage across each motor (left, right) this period (V, sign = direction):
        the supply under load times the duty and the motor's factor."""
        ctrl, (left, right) = self.data.ctrl, self._actuators
        return float(ctrl[left]), float(ctrl[right])

    # -- ToF -----------------------------------------------------------------

    @staticmethod
    def _cone_directions(rays: int) -> np.ndarray:
        """Ray directions in the site frame (+z is the sensor axis)."""
        if rays == 1:
            return np.array([[0.0, 0.0, 1.0]])
        half = VL53L0X.field_of_view_rad / 2
        s, c = math.sin(half), math.cos(half)
        return np.array([[0, 0, 1], [s, 0, c], [-s, 0, c], [0, s, c], [0, -s, c]], dtype=float)

    def _cast(self, index: int) -> tuple[float, float, float]:
        """What sensor ``index`` sees now: the distance (m) it ranges (inf for nothing),
        the cosine of the angle of incidence there, and the return signal (the signal of
        a white wall met head-on at 1 m is 1; it falls with the square of the distance).

        The rays of MuJoCo's rangefinder (the site's +z axis), cast only at a ranging;
        they see the maze's walls and posts (geom group 0), never the floor nor the mouse
        itself. One ray: what it meets, at the wall's reflectance. The cone: each ray
        stands for a share of the beam (:data:`CONE_RAY_SHARES`) and returns the light
        of a matt surface (share x reflectance x cosine of incidence / distance
        squared); the part reports the signal-weighted mean distance of the returns, as
        the VL53L0X and VL6180X do for several targets in their field of view."""
        site = self._tof_sites[index]
        origin = self.data.site_xpos[site]
        directions = self._cone @ self.data.site_xmat[site].reshape(3, 3).T
        geom, normal = self._ray_geom, self._ray_normal
        dists, cosines, reflectance = [], [], []
        # one mj_ray per ray: mj_multiRay costs tens of times more on a maze's geoms
        for direction in directions:
            dist = mujoco.mj_ray(self.model, self.data, origin, direction,
                                 self._ray_groups, 1, self._mouse_body, geom, normal)
            if dist >= 0:
                dists.append(dist)
                cosines.append(abs(float(direction @ normal)))
                reflectance.append(self._reflectance[geom[0]])
            else:
                dists.append(math.inf)
                cosines.append(0.0)
                reflectance.append(0.0)
        if len(directions) == 1:
            distance = dists[0]
            return distance, cosines[0] or 1.0, reflectance[0] / distance**2
        d = np.array(dists)
        hit = np.isfinite(d)
        if not hit.any():
            return math.inf, 1.0, 0.0
        d, cos = d[hit], np.array(cosines)[hit]
        signals = CONE_RAY_SHARES[hit] * np.array(reflectance)[hit] * cos / d**2
        total = float(signals.sum())
        return float(signals @ d) / total, float(signals @ cos) / total, total

    def _update_tof(self, force: bool = False) -> None:
        now = self.data.time
        if not force and now < self._tof_due:
            return  # most periods: every part holds its last reading
        tof = self.config.tof
        for i, (name, part) in enumerate(zip(self.tof_names, self._tof_parts)):
            if not force and now < self._tof_next[i]:
                continue  # the part holds its last reading between rangings
            self._tof_next[i] = max(self._tof_next[i] + part.update_period_s, now)
            true, incidence, signal = self._cast(i)
            self._tof_true_m[name] = true
            if tof.latency:
                # the part averages over its window: for a steady motion, the distance at
                # the middle of it is the mean of the distances at its two ends
                start, self._tof_window[i] = self._tof_window[i], true
                if math.isfinite(start) and math.isfinite(true):
                    true = (start + true) / 2
            self._tof_mm[name] = self._tof_model(true, part, tof, incidence, signal)
        self._tof_due = min(self._tof_next)

    def _tof_model(self, true_m: float, part: ToFPart, tof: ToFConfig,
                   incidence: float = 1.0, signal: float | None = None) -> int:
        """What the part reports (mm) for a true distance (m) met at the angle whose
        cosine is ``incidence``, with a return ``signal`` (:meth:`_cast`; by default a
        white wall's, head-on).

        The part sees a target whose signal is at least a white wall's at its maximum
        range; its range-status failures grow as the signal falls towards that."""
        rng = self._rng
        if signal is None:
            signal = true_m ** -2 if true_m > 0 else math.inf
        # (distance / maximum range) squared of a white wall, head-on, of this signal
        weakness = 1 / (signal * part.max_range_m**2) if signal > 0 else math.inf
        if weakness > 1 + 1e-12:
            return part.out_of_range_mm
        dropout = tof.dropout_probability
        if tof.status_fail_at_max or tof.status_fail_grazing:
            dropout = 1 - ((1 - dropout)
                           * (1 - tof.status_fail_at_max * weakness)
                           * (1 - tof.status_fail_grazing * (1 - incidence)))
        if tof.crosstalk_probability and rng.random() < tof.crosstalk_probability:
            true_m = rng.uniform(part.min_range_m, max(true_m, part.min_range_m))
        sigma = max(part.sigma_floor_m, part.sigma_fraction * true_m)
        if true_m < part.min_range_m:
            # Too close: the return saturates; readings scatter and often drop out.
            closeness = 1 - true_m / part.min_range_m
            sigma += 0.01 * closeness
            dropout = max(dropout, 0.5 * closeness)
        if dropout and rng.random() < dropout:
            return part.out_of_range_mm
        reading = true_m + tof.noise_scale * sigma * rng.standard_normal() + tof.bias_mm / 1000
        return int(min(max(round(reading * 1000), 0), part.out_of_range_mm))

    # -- ground truth ----------------------------------------------------------

    def position(self) -> tuple[float, float]:
        """Ground-truth x, y (m) of the mouse, the cheap part of :meth:`truth`."""
        q = self.data.qpos
        return (float(q[self._root_qpos]), float(q[self._root_qpos + 1]))

    def cell_at(self, x: float, y: float) -> tuple[int, int]:
        """The maze cell (x, y) metres lie in."""
        c = self.scale.cell
        return (math.floor(x / c), math.floor(y / c))

    def truth(self) -> GroundTruth:
        q = self.data.qpos[self._root_qpos:self._root_qpos + 7]
        v = self.data.qvel[self._root_dof:self._root_dof + 6]
        w, _, _, z = q[3:7]
        yaw = 2 * math.atan2(z, w)
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        speed = v[0] * math.cos(yaw) + v[1] * math.sin(yaw)
        return GroundTruth(
            t_s=self.time_s, x=float(q[0]), y=float(q[1]), yaw=yaw, speed=float(speed),
            yaw_rate=float(v[5]),
            cell=self.cell_at(q[0], q[1]),
            wheel_speed=(float(self.data.qvel[self._wheel_dof[0]]),
                         float(self.data.qvel[self._wheel_dof[1]])),
        )

    def true_tof_m(self) -> dict[str, float]:
        """The true distances behind the last readings (m, inf for no hit)."""
        return dict(self._tof_true_m)

    def side_beam_angle(self) -> float:
        """The left ToF's beam (its site's +z axis in the mouse's frame) off the
        heading, level (rad); square to it within BEAM_ANGLE_SNAP_RAD is exactly that."""
        beam = np.empty(9)
        mujoco.mju_quat2Mat(beam, self.model.site("tof_left").quat)
        angle = math.atan2(beam[5], beam[2])  # the third column: x, y at [2], [5]
        return STRAIGHT_OUT_RAD if abs(angle - STRAIGHT_OUT_RAD) < BEAM_ANGLE_SNAP_RAD else angle

    def point_mass(self) -> PointMass:
        """What this mouse's physics allows a point mass racing it (mousesim.bound): the
        faster wheel's no-load speed at full duty, the stronger motor pair's force at
        standstill, and the tyres' friction on the grippiest floor panel, so that the
        bound it gives is one the mouse cannot beat."""
        m = self.model
        gravity = -float(m.opt.gravity[2])
        mass = float(m.body_subtreemass[m.body("mouse").id])
        top, push = 0.0, 0.0
        for side in (0, 1):
            radius = float(m.geom(self._wheel_geoms[side]).size[0])
            top = max(top, self.predicted_wheel_speed(PWM_MAX, side) * radius)
            actuator = self._actuators[side]
            r_ohm, k = m.actuator_gainprm[actuator, 0], m.actuator_gainprm[actuator, 1]
            volts = self.config.battery_voltage * max(self.motor_factors)
            torque = self.gear * k / r_ohm * volts - m.dof_frictionloss[self._wheel_dof[side]]
            push += max(0.0, torque) / radius
        grip = self.config.tyre_friction * self._best_grip
        return PointMass(top_speed_mps=top, push_mps2=push / mass,
                         traction_mps2=grip * self._tyre_load_share() * gravity)

    def motor_lag_s(self) -> float:
        """The time constant (s) of the mouse's speed driven straight after a PWM step,
        as a builder measures it: at each wheel the inertia it turns (its own, its
        motor's rotor through the gearbox, half the mouse's mass at the tyre) over the
        damping the motor's back-EMF and the joint put on it."""
        mass = float(self.model.body_subtreemass[self.model.body("mouse").id])
        return self._wheel_lag_s(lambda radius: mass / 2 * radius ** 2)

    def turn_lag_s(self) -> float:
        """The same for the wheels' difference, turning: the mouse's yaw inertia about
        the middle of its axle, in place of its mass, at each tyre (a wheel moving
        ``v`` turns the mouse at ``2 v / track``)."""
        m, d = self.model, self.data
        root = m.body("mouse").id
        axle = (d.xpos[self._wheel_body(0)] + d.xpos[self._wheel_body(1)]) / 2
        yaw = 0.0
        for body in range(m.nbody):
            if m.body_rootid[body] != root:
                continue
            frame = d.ximat[body].reshape(3, 3)
            own = (frame @ np.diag(m.body_inertia[body]) @ frame.T)[2, 2]
            dx, dy = (d.xipos[body] - axle)[:2]
            yaw += float(own) + float(m.body_mass[body]) * (dx * dx + dy * dy)
        return self._wheel_lag_s(lambda radius: 2 * yaw * radius ** 2 / self.track ** 2)

    def _wheel_body(self, side: int) -> int:
        return int(self.model.jnt_bodyid[self.model.dof_jntid[self._wheel_dof[side]]])

    def _wheel_lag_s(self, load_inertia) -> float:
        """Each wheel's inertia (its own, its rotor's through the gearbox, and
        ``load_inertia(radius)``, the mouse's share at the tyre) over the
        damping of its motor's back-EMF and its joint, the two wheels' mean (s)."""
        m = self.model
        lags = []
        for side in (0, 1):
            dof, actuator = self._wheel_dof[side], self._actuators[side]
            radius = float(m.geom(self._wheel_geoms[side]).size[0])
            wheel = self._wheel_body(side)
            inertia = (float(m.dof_armature[dof]) + float(max(m.body_inertia[wheel]))
                       + load_inertia(radius))
            r_ohm, k = m.actuator_gainprm[actuator, 0], m.actuator_gainprm[actuator, 1]
            damping = (k * m.actuator_gear[actuator, 0]) ** 2 / r_ohm + m.dof_damping[dof]
            lags.append(inertia / float(damping))
        return sum(lags) / 2

    def drivetrain(self) -> Drivetrain:
        """The left motor's constants as built, and what a straight loads each wheel with
        (mousesim.calibrate)."""
        m, side = self.model, 0
        actuator, dof = self._actuators[side], self._wheel_dof[side]
        mass = float(m.body_subtreemass[m.body("mouse").id])
        radius = float(m.geom(self._wheel_geoms[side]).size[0])
        wheel = m.body(f"wheel_{('left', 'right')[side]}").id
        skid_mu = max(float(m.geom(name).friction[0]) for name in ("front_skid", "rear_skid"))
        skid_load_n = (1 - self._tyre_load_share()) * mass * -float(m.opt.gravity[2])
        return Drivetrain(
            gear=self.gear, counts_per_wheel_rev=self.counts_per_wheel_rev,
            battery_voltage=self.config.battery_voltage, wheel_radius_m=radius,
            k_v_s_per_rad=float(m.actuator_gainprm[actuator, 1]),
            resistance_ohm=float(m.actuator_gainprm[actuator, 0]),
            drag_nm=float(m.dof_frictionloss[dof]), damping=float(m.dof_damping[dof]),
            inertia_kgm2=float(m.dof_armature[dof] + m.body_inertia[wheel][1]
                               + mass / 2 * radius**2),
            skid_drag_nm=skid_mu * skid_load_n / 2 * radius)

    def rated_limits(self) -> tuple[float, float]:
        """What a builder measures of the mouse as specified, for the firmware's speed
        profiles: the wheels' top speed at full PWM on a fresh battery (rad/s, motors
        without their mismatch), and what its tyres hold on a floor of the nominal grip
        (m/s²: the friction times the weight's share on them times g)."""
        top = sum(self._wheel_speed(PWM_MAX, side, 1.0) for side in (0, 1)) / 2
        gravity = -float(self.model.opt.gravity[2])
        return top, self.config.tyre_friction * self._tyre_load_share() * gravity

    def _tyre_load_share(self) -> float:
        """The share of the mouse's weight its tyres carry at rest (the skids carry the
        rest), from the contact forces of a copy of the world settled for a moment."""
        if self._load_share is None:
            self._load_share = self._settled_tyre_load_share()
        return self._load_share

    def _settled_tyre_load_share(self) -> float:
        m = self.model
        data = mujoco.MjData(m)
        data.qpos[:] = self.data.qpos
        data.qvel[:] = 0.0
        data.qpos[self._root_qpos + 3:self._root_qpos + 7] = (1.0, 0.0, 0.0, 0.0)
        for _ in range(round(SETTLE_S / m.opt.timestep)):
            mujoco.mj_step(m, data)
        tyres = {m.geom(name).id for name in self._wheel_geoms}
        force = np.zeros(6)
        on_tyres = total = 0.0
        for i in range(data.ncon):
            mujoco.mj_contactForce(m, data, i, force)
            total += force[0]
            if {int(data.contact[i].geom1), int(data.contact[i].geom2)} & tyres:
                on_tyres += force[0]
        return on_tyres / total if total > 0 else 1.0

    def predicted_wheel_speed(self, pwm: int, side: int = 0) -> float:
        """Steady unloaded wheel speed (rad/s) for a PWM duty, from the motor model.

        ``dcmotor``: torque at the wheel ``G K / R (V - G K w)``; at steady state it
        balances the joint's dry friction and viscous damping.
        """
        return self._wheel_speed(pwm, side, self.motor_factors[side])

    def _wheel_speed(self, pwm: int, side: int, motor_factor: float) -> float:
        m = self.model
        actuator = self._actuators[side]
        r_ohm, k = m.actuator_gainprm[actuator, 0], m.actuator_gainprm[actuator, 1]
        g = self.gear
        dof = self._wheel_dof[side]
        volts = self.config.battery_voltage * motor_factor * abs(pwm) / PWM_MAX
        stall = g * k / r_ohm * volts
        friction = m.dof_frictionloss[dof]
        if stall <= friction:
            return 0.0
        emf_damping = (g * k) ** 2 / r_ohm
        return math.copysign((stall - friction) / (emf_damping + m.dof_damping[dof]), pwm)
