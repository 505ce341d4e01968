"""The MuJoCo world for a maze: floor, walls and posts to the rules, and the mouse.

Maze frame: the origin is the centre of the south-west corner post, x east, y
north, z up; wall centre lines lie on multiples of the cell size, so cell
``(x, y)`` is centred at ``((x + 0.5) c, (y + 0.5) c)``.

Built with ``mujoco.MjSpec`` from ``models/mouse.xml``; collinear wall runs are
merged into one box each, and a post gets a box of its own only where no wall
covers it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controllers.config import MM_PER_M, check_ranges
from models import MOUSE_XML

from .maze import Cell, Maze
from .mouse import MouseDescription, describe, reshape_body


@dataclass(frozen=True, kw_only=True)
class MazeScale:
    """Maze dimensions of a contest class (IEEE/APEC and All-Japan rules)."""

    name: str
    cell: float
    """Cell pitch, post centre to post centre (m)."""
    wall_thickness: float
    """Wall and post thickness (m)."""
    wall_height: float
    """Wall and post height (m)."""
    mouse_scale: float
    """Length factor applied to models/mouse.xml (1 for the classic mouse)."""
    chassis_front_m: float | None = None
    """How far ahead of the axle the chassis (and the front ToF on its nose) reaches;
    None: as models/mouse.xml, scaled."""
    gyro: bool = False
    """The mouse carries a yaw-rate gyro unless ``[mouse] gyro`` says otherwise."""
    skid_clearance_m: float | None = None
    """How far the skids' lowest points stand above the floor the tyres stand on; None:
    as models/mouse.xml, scaled."""


CLASSIC = MazeScale(name="classic", cell=0.180, wall_thickness=0.012, wall_height=0.050,
                    mouse_scale=1.0)
# A half-size mouse: the classic one at half the length (8 mm wheels, 37 mm track), with
# a shorter nose, the classic mouse's skid clearance and a gyro (models/README.md says
# why).
HALF_SIZE = MazeScale(name="halfsize", cell=0.090, wall_thickness=0.006, wall_height=0.025,
                      mouse_scale=0.5, chassis_front_m=0.024, gyro=True,
                      skid_clearance_m=0.0005)
SCALES = {s.name: s for s in (CLASSIC, HALF_SIZE)}


@dataclass(frozen=True, kw_only=True)
class MazeBuild:
    """The maze as a workshop builds it: each figure is the most a part is off (each
    draw uniform within it, seeded). All zero: the maze exactly to the rules' figures."""

    wall_offset_mm: float = 0.0
    """Each wall's centre line off its lattice line, sideways."""
    wall_angle_deg: float = 0.0
    """Each wall turned about its middle."""
    post_offset_mm: float = 0.0
    """Each post's centre off its lattice point, along each axis."""
    wall_thickness_mm: float = 0.0
    """Each wall and post thicker or thinner than the rules' figure."""
    wall_height_mm: float = 0.0
    """Each wall and post taller or lower."""
    gap_mm: float = 0.0
    """The gap between each end of a wall and its post."""
    floor_step_mm: float = 0.0
    """The step between two floor panels: each panel's top is up or down by half of it."""
    floor_friction_spread: float = 0.0
    """Each floor panel's grip on the tyres, as a factor within 1 -/+ this."""
    reflectance_spread: float = 0.0
    """Each wall's and post's reflectance, as a factor within 1 - this and 1 (white)."""
    panel_cells: int = 4
    """A floor panel's side, in cells."""

    def __post_init__(self) -> None:
        check_ranges(self, {"wall_offset_mm": (0.0, MAX_BUILD_ERROR_MM),
                            "wall_angle_deg": (0.0, MAX_WALL_ANGLE_DEG),
                            "post_offset_mm": (0.0, MAX_BUILD_ERROR_MM),
                            "wall_thickness_mm": (0.0, MAX_THICKNESS_ERROR_MM),
                            "wall_height_mm": (0.0, MAX_BUILD_ERROR_MM),
                            "gap_mm": (0.0, MAX_BUILD_ERROR_MM),
                            "floor_step_mm": (0.0, MAX_BUILD_ERROR_MM),
                            "floor_friction_spread": (0.0, MAX_BUILD_SPREAD),
                            "reflectance_spread": (0.0, MAX_BUILD_SPREAD),
                            "panel_cells": (1, MAX_PANEL_CELLS)})

    @property
    def exact(self) -> bool:
        """Every part where the rules put it: walls merged into runs, as before."""
        return not any((self.wall_offset_mm, self.wall_angle_deg, self.post_offset_mm,
                        self.wall_thickness_mm, self.wall_height_mm, self.gap_mm))


MAX_BUILD_ERROR_MM = 5.0
"""Beyond the rules' tolerance of 5% of a classic wall's 50 mm height, and far beyond the
1 mm a careful build shows."""
MAX_THICKNESS_ERROR_MM = 2.5
"""Less than half the half-size maze's 6 mm wall."""
MAX_WALL_ANGLE_DEG = 3.0
MAX_BUILD_SPREAD = 0.9
"""A factor's spread short of 1: no panel without grip, no wall that returns nothing."""
MAX_PANEL_CELLS = 64
BUILD_STREAM = 0x6D617A65
"""Seeds the build's draws apart from the simulator's: a seed draws the same maze
whatever the sensors and motors draw."""


def default_scale(maze: Maze) -> MazeScale:
    """Classic up to 16x16 cells, half-size above."""
    return CLASSIC if max(maze.width, maze.height) <= 16 else HALF_SIZE


def scale_by_name(name: str) -> MazeScale:
    try:
        return SCALES[name]
    except KeyError:
        raise ValueError(f"unknown maze scale {name!r}; valid: {', '.join(SCALES)}") from None


WALL_GROUP = 0
"""Geom group of walls and posts: the only group the ToF rays see."""
FLOOR_GROUP = 1
"""Geom group of the floor. The ToF rays do not see it: the rays at the lower edge of a
25-degree cone meet the floor, at grazing incidence, where the part gets too weak a
return to report it (read as walls, they made every sensor see a wall everywhere)."""
FLOOR_CONTACT = 1
"""Collision bit of the floor: the mouse's tyres and skids (models/mouse.xml)."""
WALL_CONTACT = 2
"""Collision bit of walls and posts: the mouse's chassis and wheel rims."""
TOF_SENSORS = ("front", "left", "right", "front_left", "front_right")


def cell_centre(cell: Cell, scale: MazeScale) -> tuple[float, float]:
    """The centre of a cell in the maze frame (m)."""
    return ((cell[0] + 0.5) * scale.cell, (cell[1] + 0.5) * scale.cell)


def wall_runs(maze: Maze) -> list[tuple[str, int, int, int]]:
    """Collinear wall runs as ``(axis, line, first, last)``.

    ``("h", y, x0, x1)`` covers the horizontal walls on line ``y`` below cells
    ``x0..x1``; ``("v", x, y0, y1)`` the vertical walls on line ``x``.
    """
    runs = []
    for axis, lines in (("h", maze.horizontal), ("v", maze.vertical)):
        for line, walls in enumerate(lines):
            first = None
            for i, wall in enumerate((*walls, False)):
                if wall and first is None:
                    first = i
                elif not wall and first is not None:
                    runs.append((axis, line, first, i - 1))
                    first = None
    return runs


def bare_posts(maze: Maze) -> list[tuple[int, int]]:
    """Posts that no wall touches (a wall box covers the posts at both ends)."""
    covered = set()
    for axis, line, first, last in wall_runs(maze):
        for i in range(first, last + 2):
            covered.add((i, line) if axis == "h" else (line, i))
    return [
        (px, py)
        for px in range(maze.width + 1)
        for py in range(maze.height + 1)
        if (px, py) not in covered
    ]


def motor_torque_factor(factor: float) -> float:
    """How much smaller the motors of a mouse scaled by ``factor`` are: their torque
    goes with its mass times its wheel radius (:func:`scale_mouse`), and their winding
    resistance up by the inverse."""
    return factor**3


def scale_mouse(spec: mujoco.MjSpec, factor: float) -> None:
    """Scale the mouse: lengths by ``factor``, masses by ``factor**2``, motors to match.

    Masses go with the square, not the cube: a half-size mouse keeps much of the
    electronics and weighs about a quarter of a classic one. Its motors are
    smaller ones of the same speed: torque (through the winding resistance),
    gearbox drag and reflected rotor inertia shrink with the mass times the
    wheel radius, so that acceleration, traction margin and cell times match the
    classic mouse's.
    """
    if factor == 1.0:
        return
    mass_factor = factor**2
    torque_factor = motor_torque_factor(factor)
    for body in spec.bodies:
        if body.name == "world":
            continue
        body.pos = np.asarray(body.pos) * factor
        body.ipos = np.asarray(body.ipos) * factor
        body.mass = body.mass * mass_factor
        body.inertia = np.asarray(body.inertia) * mass_factor * factor**2
    for geom in spec.geoms:
        geom.pos = np.asarray(geom.pos) * factor
        geom.size = np.asarray(geom.size) * factor
    for site in spec.sites:
        site.pos = np.asarray(site.pos) * factor
        site.size = np.asarray(site.size) * factor
    for joint in spec.joints:
        if joint.name.startswith("wheel_"):
            joint.armature *= mass_factor * factor**2
            joint.frictionloss *= torque_factor
            joint.damping *= torque_factor
    for actuator in spec.actuators:
        gain = np.array(actuator.gainprm)
        gain[0] /= torque_factor  # winding resistance: stall torque with torque_factor
        actuator.gainprm = gain
    for key in spec.keys:
        qpos = np.array(key.qpos)
        qpos[:3] *= factor
        key.qpos = qpos


@dataclass(frozen=True)
class World:
    """A compiled world: the spec it came from, the model, and what it was built for."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    maze: Maze
    scale: MazeScale
    start_pose: tuple[float, float, float]
    """Mouse pose at the start: x, y (m), yaw (rad, 0 = east)."""
    reflectance: dict = field(default_factory=dict)
    """Of each wall and post not white (1), by geom name."""
    floor_grip: dict = field(default_factory=dict)
    """Each floor panel's grip on the tyres as a factor on their friction, by geom name
    (empty: one floor, the tyres' own friction)."""

    def to_xml(self) -> str:
        return self.spec.to_xml()


def build_spec(maze: Maze, scale: MazeScale | None = None, build: MazeBuild | None = None,
               seed: int = 0, mouse: MouseDescription | None = None,
               ) -> tuple[mujoco.MjSpec, MazeScale, dict, dict]:
    """The MjSpec of the mouse (models/mouse.xml at the maze's scale, as ``mouse``
    describes it) in ``maze``, facing north in the start cell, built to the
    tolerances ``build`` (drawn from ``seed``); and the reflectance of each wall and
    post and the grip of each floor panel that differ from 1, by geom name."""
    scale = scale or default_scale(maze)
    build = build or MazeBuild()
    spec = mujoco.MjSpec.from_file(str(MOUSE_XML))
    spec.modelname = f"mousesim {maze.name or 'maze'} {maze.width}x{maze.height}"
    scale_mouse(spec, scale.mouse_scale)
    _redesign(spec, scale)
    describe(spec, mouse or MouseDescription())
    c = scale.cell

    spec.add_material(name="maze_floor", rgba=[0.1, 0.1, 0.1, 1])
    spec.add_material(name="maze_wall", rgba=[0.92, 0.92, 0.9, 1])
    spec.add_material(name="maze_post", rgba=[0.8, 0.15, 0.1, 1])
    spec.worldbody.add_light(name="sun", pos=[maze.width * c / 2, maze.height * c / 2, 3],
                             dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    grip = _add_floor(spec, maze, scale, build, _stream(seed, 1))
    body = spec.worldbody  # static geoms of the world body cost MuJoCo least per step
    if build.exact:
        _add_exact_walls(body, maze, scale)
    else:
        _add_built_walls(body, maze, scale, build, _stream(seed, 2))
    reflectance = {}
    if build.reflectance_spread:
        rng = _stream(seed, 3)
        for geom in spec.geoms:  # in a fixed order: the same draws for the same maze
            if geom.group != WALL_GROUP:
                continue
            reflectance[geom.name] = 1 - build.reflectance_spread * float(rng.random())

    x, y = cell_centre(maze.start, scale)
    yaw = start_heading(maze)
    mouse = spec.body("mouse")
    z = mouse.pos[2]
    mouse.pos = [x, y, z]
    mouse.quat = [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
    for key in spec.keys:
        qpos = np.array(key.qpos)
        qpos[:7] = [x, y, z, math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
        key.qpos = qpos
    camera_height = max(maze.width, maze.height) * c * 1.2
    spec.worldbody.add_camera(name="top", pos=[maze.width * c / 2, maze.height * c / 2,
                                               camera_height])
    spec.stat.center = [maze.width * c / 2, maze.height * c / 2, 0]
    spec.stat.extent = max(maze.width, maze.height) * c
    return spec, scale, reflectance, grip


def _redesign(spec: mujoco.MjSpec, scale: MazeScale) -> None:
    """The mouse's own layout at this scale, where it is not models/mouse.xml scaled."""
    if scale.chassis_front_m is not None:
        reshape_body(spec, front_m=scale.chassis_front_m)
    if scale.skid_clearance_m is not None:
        tyre = float(spec.geom("wheel_left_tyre").size[0])
        for name in ("front_skid", "rear_skid"):
            skid = spec.geom(name)
            skid.pos = [*skid.pos[:2], scale.skid_clearance_m + float(skid.size[0]) - tyre]


def model_wheel_radius(scale: MazeScale) -> float:
    """The tyre radius of models/mouse.xml's mouse at ``scale``."""
    spec = mujoco.MjSpec.from_file(str(MOUSE_XML))
    return float(spec.geom("wheel_left_tyre").size[0]) * scale.mouse_scale


def check_mouse(mouse: MouseDescription, scale: str = "") -> None:
    """A ValueError naming the field if ``mouse`` cannot be built on the mouse of
    ``scale`` ("classic" or "halfsize"; empty: on both, as a maze of either size may
    be run)."""
    if not mouse.described:
        return
    for name in (scale,) if scale else tuple(SCALES):
        spec = mujoco.MjSpec.from_file(str(MOUSE_XML))
        scale_mouse(spec, SCALES[name].mouse_scale)
        _redesign(spec, SCALES[name])
        try:
            describe(spec, mouse)
        except ValueError as error:
            hint = "" if scale else "; for a mouse of one class set [sim] scale"
            raise ValueError(f"{error} (on the {name} mouse{hint})") from None


def _stream(seed: int, part: int) -> np.random.Generator:
    """The build's draws for one kind of part, apart from every other kind's."""
    return np.random.default_rng([seed, BUILD_STREAM, part])


WALL_FRICTION = [0.3, 0.005, 0.0001]
"""Painted wood on the chassis and the wheel rims."""
FLOOR_FRICTION = [0.1, 0.005, 0.0001]
"""Low: MuJoCo takes the larger of two geoms' friction, so the tyre sets tyre-floor
friction and the skid sets skid-floor friction."""
FLOOR_THICKNESS_M = 0.01


def _add_floor(spec: mujoco.MjSpec, maze: Maze, scale: MazeScale, build: MazeBuild,
               rng: np.random.Generator) -> dict:
    """One floor, or floor panels ``panel_cells`` square, each a step up or down and of
    its own grip; returns each panel's grip factor by geom name (none for one floor)."""
    c, t = scale.cell, scale.wall_thickness
    floor = {"type": mujoco.mjtGeom.mjGEOM_BOX, "material": "maze_floor",
             "group": FLOOR_GROUP, "contype": FLOOR_CONTACT, "conaffinity": FLOOR_CONTACT}
    if not (build.floor_step_mm or build.floor_friction_spread):
        half = [maze.width * c / 2 + t, maze.height * c / 2 + t, FLOOR_THICKNESS_M / 2]
        spec.worldbody.add_geom(name="floor", size=half, friction=FLOOR_FRICTION,
                                pos=[maze.width * c / 2, maze.height * c / 2,
                                     -FLOOR_THICKNESS_M / 2], **floor)
        return {}
    grip = {}
    n = build.panel_cells
    tyre_solref = spec.geom("wheel_left_tyre").solref
    for px in range(0, maze.width, n):
        for py in range(0, maze.height, n):
            # the outer panels reach under the outer walls' half thickness
            x0, x1 = px * c - (t if px == 0 else 0), min(px + n, maze.width) * c
            y0, y1 = py * c - (t if py == 0 else 0), min(py + n, maze.height) * c
            x1 += t if px + n >= maze.width else 0
            y1 += t if py + n >= maze.height else 0
            top = build.floor_step_mm / MM_PER_M * (float(rng.random()) - 0.5)
            factor = 1 + build.floor_friction_spread * (2 * float(rng.random()) - 1)
            name = f"floor_{px // n}_{py // n}"
            geom = spec.worldbody.add_geom(
                name=name, size=[(x1 - x0) / 2, (y1 - y0) / 2, FLOOR_THICKNESS_M / 2],
                pos=[(x0 + x1) / 2, (y0 + y1) / 2, top - FLOOR_THICKNESS_M / 2],
                friction=FLOOR_FRICTION, **floor)
            if build.floor_friction_spread:
                # the panel's own friction on the tyres: of a higher priority than the
                # tyre's, with the contact MuJoCo mixes of the two equal-priority geoms
                # (the mean of their time constants); the skids' priority is higher still
                geom.solref = [(tyre_solref[0] + geom.solref[0]) / 2, tyre_solref[1]]
                geom.priority = PANEL_PRIORITY
                grip[name] = factor
    if grip:
        for skid in ("front_skid", "rear_skid"):
            spec.geom(skid).priority = PANEL_PRIORITY + 1
    return grip


PANEL_PRIORITY = 1


def _wall_box(body, name: str, pos, size, material: str, angle: float = 0.0) -> None:
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos, size=size,
                  quat=[math.cos(angle / 2), 0, 0, math.sin(angle / 2)],
                  friction=WALL_FRICTION, material=material, group=WALL_GROUP,
                  contype=WALL_CONTACT, conaffinity=WALL_CONTACT)


def _add_exact_walls(body, maze: Maze, scale: MazeScale) -> None:
    """Collinear walls merged into one box each, and boxes for the posts they leave."""
    c, t, h = scale.cell, scale.wall_thickness, scale.wall_height
    for axis, line, first, last in wall_runs(maze):
        length = (last - first + 1) * c + t
        middle = (first + last + 1) / 2 * c
        if axis == "h":
            pos, size = [middle, line * c, h / 2], [length / 2, t / 2, h / 2]
        else:
            pos, size = [line * c, middle, h / 2], [t / 2, length / 2, h / 2]
        _wall_box(body, f"wall_{axis}{line}_{first}_{last}", pos, size, "maze_wall")
    for px, py in bare_posts(maze):
        _wall_box(body, f"post_{px}_{py}", [px * c, py * c, h / 2], [t / 2, t / 2, h / 2],
                  "maze_post")


def _add_built_walls(body, maze: Maze, scale: MazeScale, build: MazeBuild,
                     rng: np.random.Generator) -> None:
    """Every wall between its two posts and every post, each off by its own draw."""
    c, t, h = scale.cell, scale.wall_thickness, scale.wall_height

    def within(bound: float) -> float:  # always drawn: one part's draws never shift another's
        return bound * (2 * float(rng.random()) - 1)

    def off(bound_mm: float) -> float:
        return within(bound_mm) / MM_PER_M

    for px in range(maze.width + 1):
        for py in range(maze.height + 1):
            x, y = px * c + off(build.post_offset_mm), py * c + off(build.post_offset_mm)
            side = t + off(build.wall_thickness_mm)
            height = h + off(build.wall_height_mm)
            _wall_box(body, f"post_{px}_{py}", [x, y, height / 2],
                      [side / 2, side / 2, height / 2], "maze_post")
    for axis, lines in (("h", maze.horizontal), ("v", maze.vertical)):
        for line, walls in enumerate(lines):
            for i, wall in enumerate(walls):
                draws = [off(b) for b in (build.wall_offset_mm, build.wall_thickness_mm,
                                          build.wall_height_mm)]
                gaps = [build.gap_mm / MM_PER_M * float(rng.random()) for _ in range(2)]
                angle = math.radians(within(build.wall_angle_deg))
                if not wall:
                    continue
                sideways, thickness, height = draws[0], t + draws[1], h + draws[2]
                length = c - t - sum(gaps)
                along = (i + 0.5) * c + (gaps[0] - gaps[1]) / 2
                if axis == "h":
                    pos, size = [along, line * c + sideways], [length / 2, thickness / 2]
                else:
                    pos, size = [line * c + sideways, along], [thickness / 2, length / 2]
                _wall_box(body, f"wall_{axis}{line}_{i}", [*pos, height / 2],
                          [*size, height / 2], "maze_wall", angle)


def start_heading(maze: Maze) -> float:
    """The yaw (rad, 0 = east, pi/2 = north) that faces the start cell's opening.

    North for a start cell open to the north (the rules' start), else the first
    open side in the order N, E, S, W.
    """
    for d, yaw in ((0, math.pi / 2), (1, 0.0), (2, -math.pi / 2), (3, math.pi)):
        if not maze.has_wall(maze.start, d):
            return yaw
    return math.pi / 2


def build(maze: Maze, scale: MazeScale | None = None, *, rangefinders: bool = True,
          build: MazeBuild | None = None, seed: int = 0,
          mouse: MouseDescription | None = None) -> World:
    """Compile the world for ``maze``.

    ``rangefinders=False`` leaves out the ToF ``rangefinder`` sensors, which MuJoCo
    would cast at every physics step: the simulator casts the same rays itself,
    only when a part takes a new reading (every 20 to 33 ms).
    """
    spec, scale, reflectance, grip = build_spec(maze, scale, build, seed, mouse)
    if not rangefinders:
        for sensor in list(spec.sensors):
            if sensor.type == mujoco.mjtSensor.mjSENS_RANGEFINDER:
                spec.delete(sensor)
    model = spec.compile()
    x, y = cell_centre(maze.start, scale)
    return World(spec=spec, model=model, maze=maze, scale=scale,
                 start_pose=(x, y, start_heading(maze)), reflectance=reflectance,
                 floor_grip=grip)
