import mujoco
import numpy as np
import pytest
from helpers import open_maze

from mousesim import mazegen, world
from mousesim.maze import Maze


def test_wall_runs_merge_collinear_walls():
    maze = open_maze(5, 3)
    runs = world.wall_runs(maze)
    # the closed boundary is four runs: one per side
    assert sorted(runs) == [("h", 0, 0, 4), ("h", 3, 0, 4), ("v", 0, 0, 2), ("v", 5, 0, 2)]
    # every interior post of an open maze is bare
    assert len(world.bare_posts(maze)) == 4 * 2


def test_runs_cover_every_wall_exactly_once():
    maze = mazegen.generate(9)
    covered = {}
    for axis, line, first, last in world.wall_runs(maze):
        for i in range(first, last + 1):
            covered[(axis, line, i)] = covered.get((axis, line, i), 0) + 1
    expected = {("h", y, x) for y, row in enumerate(maze.horizontal)
                for x, w in enumerate(row) if w}
    expected |= {("v", x, y) for x, col in enumerate(maze.vertical) for y, w in enumerate(col) if w}
    assert set(covered) == expected and set(covered.values()) == {1}


def test_wall_geometry_to_the_rules():
    maze = mazegen.generate(3)
    built = world.build(maze)
    m = built.model
    walls = [i for i in range(m.ngeom) if m.geom(i).name.startswith(("wall_", "post_"))]
    assert len(walls) == len(world.wall_runs(maze)) + len(world.bare_posts(maze))
    for i in walls:
        size = m.geom_size[i]
        assert min(size[:2]) == pytest.approx(0.006)  # 12 mm thick
        assert size[2] == pytest.approx(0.025)  # 50 mm high
    south = m.geom("wall_h0_0_15")
    assert south.pos[0] == pytest.approx(8 * 0.18) and south.size[0] == pytest.approx(
        (16 * 0.18 + 0.012) / 2)


def test_default_and_overridden_scale():
    assert world.build(mazegen.generate(1, 16)).scale is world.CLASSIC
    assert world.build(mazegen.generate(1, 32)).scale is world.HALF_SIZE
    built = world.build(mazegen.generate(1, 16), world.HALF_SIZE)
    assert built.model.geom("wall_h0_0_15").size[2] == pytest.approx(0.0125)
    # the half-size mouse fits: narrower than the 84 mm passage
    d = mujoco.MjData(built.model)
    mujoco.mj_resetDataKeyframe(built.model, d, 0)
    mujoco.mj_forward(built.model, d)
    width = abs(d.xpos[built.model.body("wheel_left").id][1]
                - d.xpos[built.model.body("wheel_right").id][1]) + 2 * 0.002
    assert width < 0.090 - 0.006


def test_mouse_starts_centred_facing_north():
    built = world.build(mazegen.generate(4))
    d = mujoco.MjData(built.model)
    mujoco.mj_resetDataKeyframe(built.model, d, 0)
    mujoco.mj_forward(built.model, d)
    pos = d.xpos[built.model.body("mouse").id]
    assert pos[:2] == pytest.approx([0.09, 0.09])
    forward = d.xmat[built.model.body("mouse").id].reshape(3, 3)[:, 0]
    assert forward == pytest.approx([0, 1, 0], abs=1e-9)


def test_a_32x32_build_has_one_box_per_collinear_wall_run():
    maze = Maze.replace(mazegen.generate(2, 32))
    built = world.build(maze)
    names = [built.model.geom(g).name for g in range(built.model.ngeom)]
    boxes = sorted(n for n in names if n.startswith("wall_"))
    # the maximal collinear runs, counted here independently of world.wall_runs
    runs = []
    for axis, lines in (("h", maze.horizontal), ("v", maze.vertical)):
        for line, walls in enumerate(lines):
            i = 0
            while i < len(walls):
                if walls[i]:
                    j = i
                    while j + 1 < len(walls) and walls[j + 1]:
                        j += 1
                    runs.append(f"wall_{axis}{line}_{i}_{j}")
                    i = j
                i += 1
    assert boxes == sorted(runs)
    walls = sum(map(sum, maze.horizontal)) + sum(map(sum, maze.vertical))
    assert len(boxes) < walls / 2  # merged: far fewer boxes than walls
    assert np.isfinite(built.model.geom_size).all()


@pytest.mark.parametrize("size", (16, 32))
def test_the_skids_stand_half_a_millimetre_clear_of_the_floor_at_either_scale(size):
    """The rules' floor steps are the same height in a half-size maze: its mouse's skids
    keep the classic mouse's clearance, not half of it."""
    built = world.build(mazegen.generate(0, size, size))
    m = built.model
    tyre = m.geom("wheel_left_tyre").size[0]
    for name in ("front_skid", "rear_skid"):
        skid = m.geom(name)
        assert skid.pos[2] - skid.size[0] + tyre == pytest.approx(0.0005, abs=1e-9)
