"""Every model and scene steps under random PWM with no MuJoCo warning."""

import mujoco
import numpy as np
import pytest
from helpers import open_maze

from models import MOUSE_XML, SCENE_XML
from mousesim import mazegen, world


def step_randomly(model: mujoco.MjModel, seconds: float = 2.0, seed: int = 0) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(seed)
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    steps_per_change = round(0.05 / model.opt.timestep)
    for i in range(round(seconds / model.opt.timestep)):
        if i % steps_per_change == 0:
            data.ctrl[:] = rng.uniform(low, high) * 7.4 / 12  # within the battery's voltage
        mujoco.mj_step(model, data)
    for w in data.warning:
        assert w.number == 0, f"MuJoCo warning {w}"
    assert np.all(np.isfinite(data.qpos))
    return data


@pytest.mark.parametrize("path", [MOUSE_XML, SCENE_XML], ids=["mouse", "scene"])
def test_model_files_step_without_warnings(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    step_randomly(model)


@pytest.mark.parametrize("maze", [mazegen.generate(1), mazegen.generate(2, 32), open_maze(4, 4)],
                         ids=["classic16", "half32", "open4"])
def test_worlds_step_without_warnings(maze):
    data = step_randomly(world.build(maze).model, seed=3)
    assert data.time > 1.9


def test_names_for_everything():
    model = mujoco.MjModel.from_xml_path(str(MOUSE_XML))
    for kind, count in (("body", model.nbody), ("geom", model.ngeom), ("joint", model.njnt),
                        ("site", model.nsite), ("actuator", model.nu),
                        ("sensor", model.nsensor)):
        for i in range(count):
            name = getattr(model, kind)(i).name
            assert name or (kind == "body" and i == 0), f"unnamed {kind} {i}"


def test_mass_and_geometry_match_the_readme():
    model = mujoco.MjModel.from_xml_path(str(MOUSE_XML))
    mass = model.body_subtreemass[model.body("mouse").id]
    assert 0.100 <= mass <= 0.150  # 100 to 150 g
    radius = model.geom("wheel_left_tyre").size[0]
    track = model.body("wheel_left").pos[1] - model.body("wheel_right").pos[1]
    assert radius == pytest.approx(0.016) and track == pytest.approx(0.074)


def test_tof_rays_clear_the_wheels():
    """Each ToF ray from its site, in the bare mouse model, hits nothing of the mouse."""
    model = mujoco.MjModel.from_xml_path(str(MOUSE_XML))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    for i in range(model.nsensor):
        if model.sensor_type[i] == mujoco.mjtSensor.mjSENS_RANGEFINDER:
            assert data.sensordata[model.sensor_adr[i]] == -1, model.sensor(i).name


def test_export_loads_with_plain_mujoco(tmp_path):
    built = world.build(mazegen.generate(5))
    path = tmp_path / "world.xml"
    path.write_text(built.to_xml())
    loaded = mujoco.MjModel.from_xml_path(str(path))
    assert loaded.nsensor == built.model.nsensor and loaded.ngeom == built.model.ngeom
    assert [loaded.sensor(i).name for i in range(loaded.nsensor)] == [
        built.model.sensor(i).name for i in range(built.model.nsensor)]
