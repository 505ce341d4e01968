"""The builder's own mouse: a ``[mouse]`` description applied to models/mouse.xml.

Each field left out keeps the model's value (on a half-size maze, the half-size
mouse's: models/README.md); each given is the builder's mouse as measured or as its
parts' datasheets say, in SI units, whatever the maze's scale. :func:`describe`
edits the mouse's MjSpec to match; the firmware's geometry is read off the model
afterwards (``runner.geometry_for``), so it follows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import mujoco
import numpy as np

from controllers.config import check_ranges

RPM_TO_RAD_S = 2 * math.pi / 60
WHEELS = ("left", "right")
MASS_EXACT = 1e-12
"""A mass factor this close to 1 leaves the model's masses as they are."""

RANGES = {
    "mass_kg": (0.005, 2.0),
    "body_front_m": (0.005, 0.2),
    "body_rear_m": (0.0, 0.2),
    "body_width_m": (0.01, 0.25),
    "centre_of_mass_x_m": (-0.1, 0.1),
    "wheel_diameter_m": (0.008, 0.1),
    "wheel_width_m": (0.002, 0.04),
    "track_m": (0.02, 0.25),
    "gear_ratio": (1.0, 1000.0),
    "motor_k_v_s_per_rad": (1e-5, 1.0),
    "motor_resistance_ohm": (0.01, 1000.0),
    "motor_rated_voltage_v": (0.5, 24.0),
    "motor_no_load_rpm": (100.0, 100_000.0),
    "motor_stall_torque_nm": (1e-5, 10.0),
    "gearbox_drag_nm": (0.0, 1.0),
    "rotor_inertia_kgm2": (0.0, 1e-4),
    "encoder_counts_per_rev": (1, 100_000),
    "front_sensor_x_m": (0.0, 0.2),
    "side_sensor_x_m": (-0.1, 0.2),
    "side_sensor_y_m": (0.0, 0.1),
    "side_sensor_angle_deg": (30.0, 90.0),
    "diagonal_sensor_x_m": (-0.1, 0.2),
    "diagonal_sensor_y_m": (0.0, 0.1),
    "diagonal_sensor_angle_deg": (10.0, 80.0),
    "sensor_z_m": (-0.01, 0.1),
    "sensor_tilt_deg": (-90.0, 90.0),
    "gyro_noise_mdps_rthz": (0.0, 1000.0),
    "gyro_bias_dps": (0.0, 100.0),
    "gyro_bias_walk_dps_rts": (0.0, 10.0),
    "gyro_lsb_mdps": (0.1, 10_000.0),
}
GYRO_DEFAULTS = {"gyro_noise_mdps_rthz": 2.8, "gyro_bias_dps": 0.5,
                 "gyro_bias_walk_dps_rts": 0.005, "gyro_lsb_mdps": 70.0}
"""A described gyro's figures not given: an ST LSM6DSV at +-2000 dps (mousesim/gyro.py)."""
ENCODER_COUNTS_PER_REV = 12
"""The model's encoders: 3 pulses per channel per motor turn (a 6-pole magnetic disc),
both edges of both channels counted."""
DATASHEET = ("motor_rated_voltage_v", "motor_no_load_rpm", "motor_stall_torque_nm")


@dataclass(frozen=True, kw_only=True)
class MouseDescription:
    """``[mouse]``: the mouse as built. Unset fields keep models/mouse.xml's value."""

    mass_kg: float | None = None
    """The whole mouse, wheels included (the model: 0.112 kg). Every part's mass and
    inertia scales with it, so the centre of mass stays where it is."""
    body_front_m: float | None = None
    """How far the chassis reaches ahead of the axle (the model: 0.060 m; the half-size
    mouse's 0.024 m). The front ToF stays on its nose unless ``front_sensor_x_m`` says
    otherwise, the diagonal pair a little behind it, the front skid under it."""
    body_rear_m: float | None = None
    """How far the chassis reaches behind the axle (the model: 0.036 m)."""
    body_width_m: float | None = None
    """The chassis's width (the model: 0.060 m); the wheels must be outside it. The side
    ToFs stay as far in from its sides as they are unless ``side_sensor_y_m`` says."""
    centre_of_mass_x_m: float | None = None
    """The centre of mass of everything but the wheels, ahead of the axle (the model:
    0.005 m): how the load shares between the tyres and the skids."""
    wheel_diameter_m: float | None = None
    """The tyres' diameter (the model: 0.032 m). The body rides on them: the chassis
    and the sensors keep their heights above the axle, the skids their clearance from
    the floor."""
    wheel_width_m: float | None = None
    """The wheels' width (the model: 0.008 m)."""
    track_m: float | None = None
    """Wheel centre to wheel centre (the model: 0.074 m); the wheels must clear the
    chassis."""
    gear_ratio: float | None = None
    """Motor turns per wheel turn (the model: 20, an N20 20:1)."""
    motor_k_v_s_per_rad: float | None = None
    """The motor's back-EMF (and torque) constant, V s/rad at the motor shaft (the model:
    0.00358, an N20 6 V at 16,000 rpm)."""
    motor_resistance_ohm: float | None = None
    """The motor's effective resistance: the one whose torque line, gearbox losses
    included, gives the gearmotor's stall torque (the model: 25.7; the winding's own,
    which sets the current, is ``[sim] winding_resistance_ohm``)."""
    motor_rated_voltage_v: float | None = None
    """With ``motor_no_load_rpm`` and ``motor_stall_torque_nm``, the gearmotor as its
    datasheet gives it, in place of K and R: K = V / no-load speed, R = G K V / stall."""
    motor_no_load_rpm: float | None = None
    """The motor shaft's no-load speed at the rated voltage (rpm)."""
    motor_stall_torque_nm: float | None = None
    """The stall torque at the gearbox's output at the rated voltage (N m)."""
    gearbox_drag_nm: float | None = None
    """The gearbox's no-load drag at the wheel (N m; the model: 6e-4): the PWM dead band."""
    rotor_inertia_kgm2: float | None = None
    """The motor's rotor inertia (kg m², the model: 1e-8); the wheel feels it times the
    gear ratio squared."""

    encoder_counts_per_rev: int | None = None
    """Encoder counts per motor-shaft revolution, quadrature edges counted (the model:
    12); the firmware counts the gear ratio times these per wheel turn."""

    front_sensor_x_m: float | None = None
    """The front ToF ahead of the axle (the model: 0.060 m, on the nose)."""
    side_sensor_x_m: float | None = None
    """The side ToFs ahead of the axle (the model: 0.034 m); they look straight out."""
    side_sensor_y_m: float | None = None
    """The side ToFs off the centre line, mirrored (the model: 0.028 m)."""
    side_sensor_angle_deg: float | None = None
    """The side ToFs' beams off the heading, mirrored (degrees; the model: 90, straight
    out). Less looks ahead, as many mice's side sensors do: the firmware reads each
    side ranging as the distance square to the wall, and the wall where the beam
    meets it, ahead of the sensor."""
    diagonal_sensor_x_m: float | None = None
    """The diagonal pair (``front_left``, ``front_right``: carried only when
    ``[sim.tof] sensors`` lists them) ahead of the axle (the model: 0.052 m). The
    firmware does not read them; the recording and mms programs do."""
    diagonal_sensor_y_m: float | None = None
    """The diagonal pair off the centre line, mirrored (the model: 0.020 m)."""
    diagonal_sensor_angle_deg: float | None = None
    """The diagonal pair's beams off the heading, mirrored (degrees; the model: 45)."""
    sensor_z_m: float | None = None
    """The ToFs' height above the axle (the model: 0.012 m)."""
    sensor_tilt_deg: float | None = None
    """Every ToF's beam tilted down by this (the model: 0, level). Tilted far enough
    down the beams meet the floor, which the parts do not range (a real part's floor
    return is too faint at grazing incidence): they see nothing."""
    gyro: bool | None = None
    """A gyro on the yaw axis: the firmware then turns by it (None: the classic mouse
    has none, the half-size mouse has one; false takes it off)."""
    gyro_noise_mdps_rthz: float | None = None
    """Its rate noise density (mdps/sqrt(Hz); default 2.8, the LSM6DSV's typical)."""
    gyro_bias_dps: float | None = None
    """Its zero-rate offset at power-on lies within +- this (dps; default 0.5, an
    assumption of this order for the class): the firmware measures it at rest."""
    gyro_bias_walk_dps_rts: float | None = None
    """How the offset wanders afterwards, a random walk (dps per sqrt(s); default
    0.005)."""
    gyro_lsb_mdps: float | None = None
    """Its resolution (mdps per count; default 70, +-2000 dps full scale)."""

    def __post_init__(self) -> None:
        check_ranges(self, {k: r for k, r in RANGES.items() if getattr(self, k) is not None})
        given = [name for name in DATASHEET if getattr(self, name) is not None]
        if given and len(given) != len(DATASHEET):
            missing = [name for name in DATASHEET if name not in given]
            raise ValueError(f"{given[0]} needs {' and '.join(missing)} too: the datasheet's "
                             "three figures give the motor's K and R")
        if given and (self.motor_k_v_s_per_rad is not None
                      or self.motor_resistance_ohm is not None):
            raise ValueError(f"{given[0]}: give the motor by its datasheet or by "
                             "motor_k_v_s_per_rad and motor_resistance_ohm, not both")

    def gyro_figure(self, name: str) -> float:
        """A gyro field, or its default (GYRO_DEFAULTS) when not given."""
        value = getattr(self, name)
        return GYRO_DEFAULTS[name] if value is None else value

    def encoder_counts(self) -> int:
        return (ENCODER_COUNTS_PER_REV if self.encoder_counts_per_rev is None
                else self.encoder_counts_per_rev)

    @property
    def described(self) -> bool:
        """Any field set."""
        return any(getattr(self, f.name) is not None for f in fields(self))


def describe(spec: mujoco.MjSpec, mouse: MouseDescription) -> None:
    """Edit the mouse in ``spec`` (models/mouse.xml, scaled) to ``mouse``; a described
    mouse that cannot be built (a wheel inside the body) is a ValueError naming the
    field."""
    if not mouse.described:
        return
    _body(spec, mouse)
    _wheels(spec, mouse)
    _motors(spec, mouse)
    _sensors(spec, mouse)
    if mouse.mass_kg is not None:
        bodies = [b for b in spec.bodies if b.name != "world"]
        factor = mouse.mass_kg / sum(b.mass for b in bodies)
        if abs(factor - 1) > MASS_EXACT:
            for body in bodies:
                body.mass *= factor
                body.inertia = np.asarray(body.inertia) * factor


def body_extent(spec: mujoco.MjSpec) -> tuple[float, float, float]:
    """The chassis's reach ahead of the axle, behind it, and its half width (m)."""
    chassis = spec.geom("chassis_collision")
    x, half = float(chassis.pos[0]), float(chassis.size[0])
    return x + half, half - x, abs(float(chassis.pos[1])) + float(chassis.size[1])


def reshape_body(spec: mujoco.MjSpec, front_m: float | None = None, rear_m: float | None = None,
                 half_width_m: float | None = None, move_front_sensor: bool = True) -> None:
    """The chassis (its collision box and board) reaching ``front_m`` ahead of the axle,
    ``rear_m`` behind and ``half_width_m`` out (None: as it is), the parts on its edges
    moved with them: the front ToF on the nose (``move_front_sensor``), the diagonal
    pair behind it, the side ToFs as far in from the sides, the skids under it."""
    old_front, old_rear, old_half = body_extent(spec)
    front = old_front if front_m is None else front_m
    rear = old_rear if rear_m is None else rear_m
    half = old_half if half_width_m is None else half_width_m
    for name in ("chassis_collision", "pcb"):
        geom = spec.geom(name)
        geom.size = [(front + rear) / 2, half, geom.size[2]]
        geom.pos = [(front - rear) / 2, *geom.pos[1:]]
    if move_front_sensor:
        site = spec.site("tof_front")
        site.pos = [front, *site.pos[1:]]
    for side in ("left", "right"):
        diagonal = spec.site(f"tof_front_{side}")  # the diagonals, on the nose's corners
        diagonal.pos = [min(diagonal.pos[0], front - DIAGONAL_INSET_M), *diagonal.pos[1:]]
        site = spec.site(f"tof_{side}")
        y = float(site.pos[1])
        site.pos = [site.pos[0], math.copysign(abs(y) + half - old_half, y), site.pos[2]]
    for name, end in (("front_skid", front), ("rear_skid", -rear)):
        skid = spec.geom(name)  # one whose centre the chassis no longer covers moves in
        x, inside = float(skid.pos[0]), math.copysign(float(skid.size[0]) + SKID_INSET_M, end)
        if abs(x) > abs(end) and x * end > 0:
            skid.pos = [end - inside, *skid.pos[1:]]


def _body(spec: mujoco.MjSpec, mouse: MouseDescription) -> None:
    if mouse.body_front_m is not None and mouse.body_rear_m is not None and (
            mouse.body_front_m + mouse.body_rear_m < MIN_BODY_LENGTH_M):
        length_mm = (mouse.body_front_m + mouse.body_rear_m) * 1000
        raise ValueError(f"body_rear_m: a chassis {length_mm:g} mm long has no room for "
                         "its skids")
    if any(v is not None for v in (mouse.body_front_m, mouse.body_rear_m, mouse.body_width_m)):
        reshape_body(spec, mouse.body_front_m, mouse.body_rear_m,
                     None if mouse.body_width_m is None else mouse.body_width_m / 2,
                     move_front_sensor=mouse.front_sensor_x_m is None)
    if mouse.centre_of_mass_x_m is not None:
        body = spec.body("mouse")
        body.ipos = [mouse.centre_of_mass_x_m, *body.ipos[1:]]


def _wheels(spec: mujoco.MjSpec, mouse: MouseDescription) -> None:
    tyre = spec.geom("wheel_left_tyre")
    old_radius = float(tyre.size[0])
    radius = old_radius if mouse.wheel_diameter_m is None else mouse.wheel_diameter_m / 2
    rim = spec.geom("wheel_left_rim")
    half_width = float(rim.size[1]) if mouse.wheel_width_m is None else mouse.wheel_width_m / 2
    # how far the hub (a visual) stands proud of the rim on each side
    hub_proud = float(spec.geom("wheel_left_hub").size[1] - rim.size[1])
    track = (2 * abs(float(spec.body("wheel_left").pos[1])) if mouse.track_m is None
             else mouse.track_m)
    body_half_width = body_extent(spec)[2]
    if track / 2 - half_width < body_half_width:
        key = next((k for k in ("track_m", "body_width_m") if getattr(mouse, k) is not None),
                   "wheel_width_m")
        raise ValueError(f"{key}: wheels {2 * half_width * 1000:g} mm wide on a "
                         f"{track * 1000:g} mm track would be inside the body, "
                         f"{2 * body_half_width * 1000:g} mm wide")
    grow = radius / old_radius
    for side, sign in zip(WHEELS, (1, -1)):
        wheel = spec.body(f"wheel_{side}")
        if mouse.track_m is not None:
            wheel.pos = [wheel.pos[0], sign * track / 2, wheel.pos[2]]
        spec.geom(f"wheel_{side}_tyre").size = [radius, *spec.geom(f"wheel_{side}_tyre").size[1:]]
        for part in ("rim", "visual"):
            geom = spec.geom(f"wheel_{side}_{part}")
            geom.size = [radius, half_width, geom.size[2]]
        hub = spec.geom(f"wheel_{side}_hub")
        hub.size = [hub.size[0] * grow, half_width + hub_proud, hub.size[2] * grow]
        if grow != 1:
            wheel.inertia = np.asarray(wheel.inertia) * grow**2
    if grow != 1:  # the body rides on the new wheels; the skids keep their clearance
        rise = radius - old_radius
        mouse_body = spec.body("mouse")
        mouse_body.pos = [mouse_body.pos[0], mouse_body.pos[1], mouse_body.pos[2] + rise]
        for name in ("front_skid", "rear_skid"):
            skid = spec.geom(name)
            skid.pos = [skid.pos[0], skid.pos[1], skid.pos[2] - rise]
        for key in spec.keys:
            qpos = np.array(key.qpos)
            qpos[2] += rise
            key.qpos = qpos


DIAGONAL_INSET_M = 0.002
"""The diagonal sensors sit at least this far behind the nose."""
SKID_INSET_M = 0.001
"""A skid moved in under a shorter chassis sits this far inside its end."""
MIN_BODY_LENGTH_M = 0.02
"""A chassis shorter than this has no room for two skids."""
SENSOR_INSET_M = 0.005
"""A ToF may sit this far inside the chassis's outline (the model's side parts sit 2 mm
in, behind their windows); deeper, its beam starts inside the body."""
SENSOR_ANGLES_DEG = {"front": 0.0, "left": 90.0, "right": -90.0, "front_left": 45.0,
                     "front_right": -45.0}
"""Each ToF's beam in the model, level, in degrees anticlockwise from ahead."""
DIRECTION_DIGITS = 15
"""A beam's direction rounded so: a right angle's cosine is 0, not 6e-17."""


def _sensors(spec: mujoco.MjSpec, mouse: MouseDescription) -> None:
    front, _, half_width = body_extent(spec)
    if mouse.front_sensor_x_m is not None and mouse.front_sensor_x_m < front - SENSOR_INSET_M:
        raise ValueError(f"front_sensor_x_m: {mouse.front_sensor_x_m * 1000:g} mm is inside "
                         f"the body, whose nose is {front * 1000:g} mm ahead of the axle")
    if mouse.side_sensor_y_m is not None and mouse.side_sensor_y_m < half_width - SENSOR_INSET_M:
        raise ValueError(f"side_sensor_y_m: {mouse.side_sensor_y_m * 1000:g} mm is inside "
                         f"the body, {2 * half_width * 1000:g} mm wide")
    for name, model_angle in SENSOR_ANGLES_DEG.items():
        site = spec.site(f"tof_{name}")
        x, y, z = (float(v) for v in site.pos)
        pair = {"left": "side", "right": "side", "front_left": "diagonal",
                "front_right": "diagonal"}.get(name)
        given_x = mouse.front_sensor_x_m if pair is None else getattr(mouse, f"{pair}_sensor_x_m")
        given_y = None if pair is None else getattr(mouse, f"{pair}_sensor_y_m")
        given_angle = None if pair is None else getattr(mouse, f"{pair}_sensor_angle_deg")
        x = x if given_x is None else given_x
        y = y if given_y is None else math.copysign(given_y, y)
        z = z if mouse.sensor_z_m is None else mouse.sensor_z_m
        site.pos = [x, y, z]
        if mouse.sensor_tilt_deg is not None or given_angle is not None:
            tilt = math.radians(mouse.sensor_tilt_deg or 0.0)
            angle = math.radians(model_angle if given_angle is None
                                 else math.copysign(given_angle, model_angle))
            site.alt.type = mujoco.mjtOrientation.mjORIENTATION_ZAXIS  # the beam: site's +z
            site.alt.zaxis = [round(v, DIRECTION_DIGITS) for v in (
                math.cos(angle) * math.cos(tilt), math.sin(angle) * math.cos(tilt),
                -math.sin(tilt))]


def _motors(spec: mujoco.MjSpec, mouse: MouseDescription) -> None:
    for side in WHEELS:
        actuator = spec.actuator(f"motor_{side}")
        old_gear = float(actuator.gear[0])
        gear = old_gear if mouse.gear_ratio is None else mouse.gear_ratio
        gain = np.array(actuator.gainprm)  # dcmotor: [resistance, motor constant, ...]
        if mouse.motor_rated_voltage_v is not None:
            volts = mouse.motor_rated_voltage_v
            gain[1] = volts / (mouse.motor_no_load_rpm * RPM_TO_RAD_S)
            gain[0] = gear * gain[1] * volts / mouse.motor_stall_torque_nm
        if mouse.motor_k_v_s_per_rad is not None:
            gain[1] = mouse.motor_k_v_s_per_rad
        if mouse.motor_resistance_ohm is not None:
            gain[0] = mouse.motor_resistance_ohm
        actuator.gainprm = gain
        if mouse.gear_ratio is not None:
            actuator.gear = [gear, *actuator.gear[1:]]
        joint = spec.joint(f"wheel_{side}")
        if mouse.gearbox_drag_nm is not None:
            joint.frictionloss = mouse.gearbox_drag_nm
        if mouse.rotor_inertia_kgm2 is not None or mouse.gear_ratio is not None:
            rotor = (joint.armature / old_gear**2 if mouse.rotor_inertia_kgm2 is None
                     else mouse.rotor_inertia_kgm2)
            joint.armature = rotor * gear**2
