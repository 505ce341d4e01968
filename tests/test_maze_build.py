"""The maze as built: walls, posts and floor panels off the rules' figures, within the
stated bounds, drawn from the seed."""

import math

import mujoco
import numpy as np
import pytest
from helpers import open_maze

from controllers.hal import PWM_MAX, Command
from mousesim import mazegen, world
from mousesim.sim import SimConfig, Simulator, ToFConfig
from mousesim.world import CLASSIC, MazeBuild

BUILT = MazeBuild(wall_offset_mm=1.0, wall_angle_deg=0.5, post_offset_mm=1.0,
                  wall_thickness_mm=0.5, wall_height_mm=1.0, gap_mm=1.0, floor_step_mm=0.5,
                  floor_friction_spread=0.2, reflectance_spread=0.3)
MM = 1e-3


def _geoms(built, prefix):
    m = built.model
    return {m.geom(i).name: i for i in range(m.ngeom) if m.geom(i).name.startswith(prefix)}


def _yaw(quat) -> float:
    return 2 * math.atan2(quat[3], quat[0])


def test_every_wall_and_post_lies_within_its_bounds():
    maze = mazegen.generate(3)
    built = world.build(maze, build=BUILT, seed=5)
    m, c, t, h = built.model, CLASSIC.cell, CLASSIC.wall_thickness, CLASSIC.wall_height
    posts = _geoms(built, "post_")
    assert len(posts) == (maze.width + 1) * (maze.height + 1)  # every post, walls or not
    for name, i in posts.items():
        px, py = map(int, name.split("_")[1:])
        assert abs(m.geom_pos[i][0] - px * c) <= 1.0 * MM + 1e-12
        assert abs(m.geom_pos[i][1] - py * c) <= 1.0 * MM + 1e-12
        assert abs(2 * m.geom_size[i][0] - t) <= 0.5 * MM + 1e-12
    walls = _geoms(built, "wall_")
    count = sum(map(sum, maze.horizontal)) + sum(map(sum, maze.vertical))
    assert len(walls) == count  # one box per wall, between its posts
    gaps = []
    for name, i in walls.items():
        axis, line = name[5], int(name.split("_")[1][1:])
        index = int(name.split("_")[2])
        pos, size = m.geom_pos[i], m.geom_size[i]
        length, thickness = (size[0], size[1]) if axis == "h" else (size[1], size[0])
        across, along = (pos[1], pos[0]) if axis == "h" else (pos[0], pos[1])
        assert abs(across - line * c) <= 1.0 * MM + 1e-12
        assert abs(2 * thickness - t) <= 0.5 * MM + 1e-12
        assert abs(2 * size[2] - h) <= 1.0 * MM + 1e-12
        assert abs(math.degrees(_yaw(m.geom_quat[i]))) <= 0.5 + 1e-9
        # the two gaps to its posts: the wall's ends inside the span between them
        near = along - length - (index * c + t / 2)
        far = (index + 1) * c - t / 2 - (along + length)
        assert -1e-12 <= near <= 1.0 * MM + 1e-12 and -1e-12 <= far <= 1.0 * MM + 1e-12
        gaps += [near, far]
    # the draws fill the bounds: gaps of nearly 1 mm and of nearly none
    assert max(gaps) > 0.9 * MM and min(gaps) < 0.1 * MM
    assert np.mean(gaps) == pytest.approx(0.5 * MM, abs=0.05 * MM)


def test_the_same_seed_builds_the_same_maze():
    maze = mazegen.generate(3)
    first, again = (world.build(maze, build=BUILT, seed=5) for _ in range(2))
    other = world.build(maze, build=BUILT, seed=6)
    assert np.array_equal(first.model.geom_pos, again.model.geom_pos)
    assert first.reflectance == again.reflectance and first.floor_grip == again.floor_grip
    assert not np.array_equal(first.model.geom_pos, other.model.geom_pos)


def test_an_exact_build_is_the_merged_maze():
    maze = mazegen.generate(3)
    exact = world.build(maze, build=MazeBuild(reflectance_spread=0.3, floor_step_mm=0.5))
    plain = world.build(maze)
    assert len(_geoms(exact, ("wall_", "post_"))) == len(_geoms(plain, ("wall_", "post_")))


def test_floor_panels_step_and_grip_within_bounds():
    maze = open_maze(16, 16)
    sim = Simulator(maze, SimConfig(maze=BUILT, tyre_friction=1.5), seed=2)
    panels = _geoms(sim.world, "floor_")
    assert len(panels) == 4 * 4  # 4-cell panels on a 16-cell side
    m = sim.model
    tops = [m.geom_pos[i][2] + m.geom_size[i][2] for i in panels.values()]
    assert max(tops) - min(tops) <= 0.5 * MM and max(tops) - min(tops) > 0.25 * MM
    for name, i in panels.items():
        grip = sim.world.floor_grip[name]
        assert 0.8 <= grip <= 1.2
        assert m.geom_friction[i][0] == pytest.approx(1.5 * grip)
    # the panels reach under the outer walls and meet edge to edge
    left = min(m.geom_pos[i][0] - m.geom_size[i][0] for i in panels.values())
    right = max(m.geom_pos[i][0] + m.geom_size[i][0] for i in panels.values())
    assert left == pytest.approx(-CLASSIC.wall_thickness)
    assert right == pytest.approx(16 * CLASSIC.cell + CLASSIC.wall_thickness)
    area = sum(4 * m.geom_size[i][0] * m.geom_size[i][1] for i in panels.values())
    assert area == pytest.approx((right - left) ** 2)


def test_the_tyres_grip_as_their_panel_does():
    """On a panel of low grip, full power spins the wheels: the mouse covers less ground
    than the wheels turn, more so than on a panel of high grip."""
    slips = []
    for seed in range(4):
        sim = Simulator(open_maze(4, 4), SimConfig(
            maze=MazeBuild(floor_friction_spread=0.6, panel_cells=8),
            tyre_friction=0.3, motor_mismatch=0.0), seed=seed)
        x0, y0 = sim.position()
        for _ in range(100):
            sim.step(Command(PWM_MAX, PWM_MAX))
        ground = math.hypot(sim.position()[0] - x0, sim.position()[1] - y0)
        wheel = sim.data.qpos[sim._wheel_qpos[0]] * sim.wheel_radius
        slips.append((sim.world.floor_grip["floor_0_0"], 1 - ground / wheel))
    slips.sort()
    assert slips[-1][0] - slips[0][0] > 0.2  # the draws differ enough to tell
    assert slips[0][1] > slips[-1][1] + 0.05
    assert all(a[1] >= b[1] for a, b in zip(slips, slips[1:]) if b[0] - a[0] > 0.1)


def test_a_dim_wall_reads_out_of_range_sooner():
    """The part sees a wall while its return is at least a white wall's at the maximum
    range: a wall of reflectance r is seen out to max x sqrt(r), 190 mm only for
    r >= 0.9025 with the VL6180X's 200 mm."""
    maze = open_maze(3, 3)
    seen = {}
    for seed in range(12):
        sim = Simulator(maze, SimConfig(maze=MazeBuild(reflectance_spread=0.2),
                                        tof=ToFConfig(noise_scale=0)), seed=seed)
        dim = sim.world.reflectance["wall_v3_0_2"]  # the east outer wall
        q = sim.data.qpos
        q[3:7] = [math.cos(-math.pi / 4), 0, 0, math.sin(-math.pi / 4)]  # facing south
        # the left sensor, facing east, 190 mm from the east wall's face
        q[0] = 3 * CLASSIC.cell - CLASSIC.wall_thickness / 2 - 0.190 - sim.model.site(
            "tof_left").pos[1]
        q[1] = 1.5 * CLASSIC.cell
        mujoco.mj_forward(sim.model, sim.data)
        sim._update_tof(force=True)
        assert 0.8 <= dim <= 1.0
        seen[dim >= (0.190 / 0.200) ** 2] = sim.readings().tof_mm["left"]
    assert seen == {True: 190, False: 255}  # both kinds drawn, each read as stated
