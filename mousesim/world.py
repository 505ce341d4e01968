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
from dataclasses import dataclass

import mujoco
import numpy as np

from models import MOUSE_XML

from .maze import Cell, Maze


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


CLASSIC = MazeScale(name="classic", cell=0.180, wall_thickness=0.012, wall_height=0.050,
                    mouse_scale=1.0)
# A half-size mouse: the classic one at half the length (8 mm wheels, 37 mm track).
HALF_SIZE = MazeScale(name="halfsize", cell=0.090, wall_thickness=0.006, wall_height=0.025,
                      mouse_scale=0.5)
SCALES = {s.name: s for s in (CLASSIC, HALF_SIZE)}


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
MAZE_BODY = "maze"
"""The body that holds every wall and post (the floor is the world's)."""
TOUCH_SENSOR = "wall_contacts"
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
    torque_factor = mass_factor * factor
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

    def to_xml(self) -> str:
        return self.spec.to_xml()


def build_spec(maze: Maze, scale: MazeScale | None = None) -> tuple[mujoco.MjSpec, MazeScale]:
    """The MjSpec of the mouse in ``maze``, facing north in the start cell."""
    scale = scale or default_scale(maze)
    spec = mujoco.MjSpec.from_file(str(MOUSE_XML))
    spec.modelname = f"mousesim {maze.name or 'maze'} {maze.width}x{maze.height}"
    scale_mouse(spec, scale.mouse_scale)
    c, t, h = scale.cell, scale.wall_thickness, scale.wall_height

    spec.add_material(name="maze_floor", rgba=[0.1, 0.1, 0.1, 1])
    spec.add_material(name="maze_wall", rgba=[0.92, 0.92, 0.9, 1])
    spec.add_material(name="maze_post", rgba=[0.8, 0.15, 0.1, 1])
    spec.worldbody.add_light(name="sun", pos=[maze.width * c / 2, maze.height * c / 2, 3],
                             dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    # Floor friction is low: MuJoCo takes the larger of two geoms' friction, so
    # the tyre sets tyre-floor friction and the skid sets skid-floor friction.
    half = [maze.width * c / 2 + t, maze.height * c / 2 + t, 0.005]
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_BOX, size=half,
                  pos=[maze.width * c / 2, maze.height * c / 2, -0.005],
                  friction=[0.1, 0.005, 0.0001], material="maze_floor", group=FLOOR_GROUP,
                  contype=FLOOR_CONTACT, conaffinity=FLOOR_CONTACT)
    body = spec.worldbody.add_body(name=MAZE_BODY)
    for axis, line, first, last in wall_runs(maze):
        length = (last - first + 1) * c + t
        middle = (first + last + 1) / 2 * c
        if axis == "h":
            pos, size = [middle, line * c, h / 2], [length / 2, t / 2, h / 2]
        else:
            pos, size = [line * c, middle, h / 2], [t / 2, length / 2, h / 2]
        body.add_geom(name=f"wall_{axis}{line}_{first}_{last}", type=mujoco.mjtGeom.mjGEOM_BOX,
                      pos=pos, size=size, friction=[0.3, 0.005, 0.0001],
                      material="maze_wall", group=WALL_GROUP,
                      contype=WALL_CONTACT, conaffinity=WALL_CONTACT)
    for px, py in bare_posts(maze):
        body.add_geom(name=f"post_{px}_{py}", type=mujoco.mjtGeom.mjGEOM_BOX,
                      pos=[px * c, py * c, h / 2], size=[t / 2, t / 2, h / 2],
                      friction=[0.3, 0.005, 0.0001], material="maze_post", group=WALL_GROUP,
                      contype=WALL_CONTACT, conaffinity=WALL_CONTACT)

    # Contacts between the mouse and the walls or posts: the touch count's source.
    spec.add_sensor(name=TOUCH_SENSOR, type=mujoco.mjtSensor.mjSENS_CONTACT,
                    objtype=mujoco.mjtObj.mjOBJ_XBODY, objname="mouse",
                    reftype=mujoco.mjtObj.mjOBJ_BODY, refname=MAZE_BODY,
                    intprm=[1, 1, 1])  # data="found", reduce="mindist", num=1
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
    return spec, scale


def start_heading(maze: Maze) -> float:
    """The yaw (rad, 0 = east, pi/2 = north) that faces the start cell's opening.

    North for a start cell open to the north (the rules' start), else the first
    open side in the order N, E, S, W.
    """
    for d, yaw in ((0, math.pi / 2), (1, 0.0), (2, -math.pi / 2), (3, math.pi)):
        if not maze.has_wall(maze.start, d):
            return yaw
    return math.pi / 2


def build(maze: Maze, scale: MazeScale | None = None, *, rangefinders: bool = True) -> World:
    """Compile the world for ``maze``.

    ``rangefinders=False`` leaves out the ToF ``rangefinder`` sensors, which MuJoCo
    would cast at every physics step: the simulator casts the same rays itself,
    only when a part takes a new reading (every 20 to 33 ms).
    """
    spec, scale = build_spec(maze, scale)
    if not rangefinders:
        for sensor in list(spec.sensors):
            if sensor.type == mujoco.mjtSensor.mjSENS_RANGEFINDER:
                spec.delete(sensor)
    model = spec.compile()
    x, y = cell_centre(maze.start, scale)
    return World(spec=spec, model=model, maze=maze, scale=scale,
                 start_pose=(x, y, start_heading(maze)))
