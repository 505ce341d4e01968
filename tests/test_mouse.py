"""The builder's own mouse: a [mouse] description changes the built model as stated, the
firmware follows it, and the model's own values rebuild today's model exactly."""

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from helpers import encoder_distance, open_maze

from controllers.config import FirmwareConfig
from controllers.hal import PWM_MAX, Command
from controllers.sensing import WallSensing
from mousesim import maze as mazes
from mousesim import mazegen, world
from mousesim.config import ConfigError
from mousesim.mouse import RPM_TO_RAD_S, MouseDescription
from mousesim.runner import Mission, MissionConfig, RunConfig, geometry_for, load_config
from mousesim.sim import SimConfig, Simulator, ToFConfig

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
MAZE = mazegen.generate(2, 6, 6)


def sim_of(mouse: MouseDescription, maze=MAZE, **sim) -> Simulator:
    return Simulator(maze, SimConfig(mouse=mouse, **sim), seed=0)


def test_the_models_own_values_rebuild_it_exactly():
    """examples/mouse-classic.toml gives every field the model's value: the same world,
    byte for byte, and the same run."""
    config = load_config(EXAMPLES / "mouse-classic.toml", "contest")
    assert config.mouse.described and config.sim.mouse == config.mouse
    plain = load_config(None, "contest")
    assert (world.build(MAZE, mouse=config.mouse).to_xml()
            == world.build(MAZE).to_xml())
    limit = RunConfig(time_limit_s=30)
    reports = [Mission(MAZE, MissionConfig(run=limit, sim=c.sim, mouse=c.mouse), seed=1).run()
               for c in (config, plain)]
    for report in reports:
        report.pop("wall_time_s"), report.pop("real_time_factor")
    assert reports[0] == reports[1]


def test_the_half_size_example_rebuilds_the_half_size_mouse():
    config = load_config(EXAMPLES / "mouse-halfsize.toml", "contest")
    maze = mazegen.generate(2, 32, 32)
    assert (world.build(maze, mouse=config.mouse).to_xml() == world.build(maze).to_xml())


def test_geometry_wheels_and_track_as_described_and_the_firmware_follows():
    mouse = MouseDescription(wheel_diameter_m=0.040, wheel_width_m=0.010, track_m=0.084)
    sim = sim_of(mouse, open_maze(16, 16))
    m = sim.model
    assert sim.wheel_radius == pytest.approx(0.020)
    assert m.geom("wheel_right_rim").size[1] == pytest.approx(0.005)
    assert sim.track == pytest.approx(0.084)
    assert sim.truth().x == pytest.approx(0.09)  # where it starts is the maze's business
    # the body rides on the larger wheels: the axle 20 mm up, the skids still clear
    root = m.jnt_qposadr[m.joint("mouse_root").id]
    assert sim.data.qpos[root + 2] == pytest.approx(0.020, abs=5e-4)
    skid = m.geom("front_skid")
    assert 0 < 0.020 + m.geom_pos[skid.id][2] - m.geom_size[skid.id][0] < 0.002
    geometry = geometry_for(sim, open_maze(16, 16))
    assert geometry.track_m == pytest.approx(0.084)
    # the firmware's rolling radius is what a measured straight gives, within 0.1%
    readings, y0 = sim.readings(), sim.truth().y
    for _ in range(3000):
        steer = 1.5 * (readings.encoders[1] - readings.encoders[0])
        readings = sim.step(Command(pwm_left=round(70 + steer), pwm_right=round(70 - steer)))
        if sim.truth().y - y0 > 6.5 * sim.scale.cell:
            break
    rolled = (sim.truth().y - y0) / encoder_distance(sim, readings) * sim.wheel_radius
    assert geometry.wheel_radius_m == pytest.approx(rolled, rel=0.001)


def test_encoders_as_described_and_the_firmware_counts_them():
    """A 7-pole disc read in quadrature (28 counts per motor turn) on 30:1: 840 counts
    per wheel turn, for the simulator's encoders and the firmware's odometry alike; a
    wheel turned by hand one turn reads as much."""
    sim = sim_of(MouseDescription(encoder_counts_per_rev=28, gear_ratio=30))
    assert sim.counts_per_wheel_rev == 840
    assert geometry_for(sim, MAZE).counts_per_wheel_rev == 840
    sim.data.qpos[sim._wheel_qpos[0]] += 2 * math.pi
    assert sim.encoder_counts()[0] == 840


def test_mass_scales_every_part_alike():
    sim = sim_of(MouseDescription(mass_kg=0.150))
    m = sim.model
    assert m.body_subtreemass[m.body("mouse").id] == pytest.approx(0.150)
    assert m.body_mass[m.body("wheel_left").id] == pytest.approx(0.004 * 0.150 / 0.112)


def test_motors_from_the_datasheet_turn_the_wheels_as_it_says():
    """A 12,000 rpm 6 V motor on a 30:1 gearbox: K = 6 V / 1,257 rad/s; at full duty on
    the 7.4 V battery the wheels turn at 7.4 V / (G K) = 52 rad/s (0.83 m/s), less what
    the gearbox's drag takes (under 1% here), measured driving on the floor."""
    mouse = MouseDescription(gear_ratio=30, motor_rated_voltage_v=6.0,
                             motor_no_load_rpm=12_000, motor_stall_torque_nm=0.03,
                             gearbox_drag_nm=0.0002)
    sim = sim_of(mouse, open_maze(16, 16), motor_factors=(1.0, 1.0))
    k = 6.0 / (12_000 * RPM_TO_RAD_S)
    a = sim.model.actuator("motor_left")
    assert a.gear[0] == 30 and a.gainprm[1] == pytest.approx(k)
    assert a.gainprm[0] == pytest.approx(30 * k * 6.0 / 0.03)  # stall torque at 6 V
    no_load = 7.4 / (30 * k)
    speeds = []
    for _ in range(150):  # 0.3 s: the wheels at speed, 0.4 m of the column
        sim.step(Command(pwm_left=PWM_MAX, pwm_right=PWM_MAX))
        speeds.append(sum(sim.truth().wheel_speed) / 2)
    assert max(speeds) == pytest.approx(no_load, rel=0.04)
    assert max(speeds) < no_load


def test_a_gear_ratio_alone_keeps_the_motor_and_its_rotor():
    base, geared = sim_of(MouseDescription()), sim_of(MouseDescription(gear_ratio=40))
    for sim in (base, geared):
        assert sim.model.actuator("motor_left").gainprm[1] == pytest.approx(0.00358)
    ratio = (geared.model.dof_armature[geared._wheel_dof[0]]
             / base.model.dof_armature[base._wheel_dof[0]])
    assert ratio == pytest.approx(4.0)  # the rotor's inertia seen through twice the ratio
    # twice the ratio: half the no-load wheel speed (a little more: the gearbox's drag at
    # the wheel takes a smaller share of twice the torque)
    half = base.predicted_wheel_speed(PWM_MAX) / 2
    assert half < geared.predicted_wheel_speed(PWM_MAX) < 1.03 * half


@pytest.mark.parametrize("text, line, words", [
    ("[mouse]\nmass_kg = 0\n", 2, "mass_kg must be within"),
    ("[mouse]\nwheel_width_m = 0.008\ntrack_m = 0.05\n", 3, "inside the body"),
    ("[sim]\nscale = 'halfsize'\n[mouse]\ntrack_m = 0.05\n", None, None),  # fits the small body
    ("[mouse]\nmotor_no_load_rpm = 16000\n", 2, "needs motor_rated_voltage_v"),
    ("[mouse]\nfront_sensor_x_m = 0.03\n", 2, "inside the body"),
    ("[mouse]\nside_sensor_y_m = 0.01\n", 2, "inside the body"),
    ("[mouse]\nbody_width_m = 0.07\n", 2, "inside the body"),
    ("[mouse]\nbody_front_m = 0.01\nbody_rear_m = 0.005\n", 3, "no room for its skids"),
    ("[mouse]\nmotor_k_v_s_per_rad = 0.004\nmotor_rated_voltage_v = 6\n"
     "motor_no_load_rpm = 16000\nmotor_stall_torque_nm = 0.02\n", 3, "not both"),
])
def test_a_mouse_that_cannot_be_built_is_an_error_at_its_line(tmp_path, text, line, words):
    path = tmp_path / "mouse.toml"
    path.write_text(text)
    if words is None:
        assert load_config(path).mouse.track_m == 0.05
        return
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert f"line {line}" in str(error.value) and words in str(error.value)
    assert "mouse.toml" in str(error.value)


@pytest.mark.parametrize("example, maze", [
    ("mouse-classic.toml", "AAMC15Maze"), ("mouse-fast.toml", "AAMC15Maze"),
    ("mouse-halfsize.toml", "taiwan2017hef")])
def test_each_example_mouse_completes_a_contest_maze(example, maze):
    """In the contest world: success, no touch, an exact map, a shortest speedrun; the
    fast mouse's straights faster than the model's top speed."""
    contest = mazes.load(mazes.find(maze))
    config = load_config(EXAMPLES / example, "contest")
    report = Mission(contest, config, seed=0).run()
    assert report["success"], report["failure"]
    assert report["touches"] == 0 and report["wall_map_errors"] == 0
    assert len(report["speedrun"]["path"]) - 1 == contest.shortest_path_length()
    if example == "mouse-fast.toml":
        assert report["speedrun"]["max_speed_mps"] > 0.8


def test_a_described_mouse_completes_a_contest_maze():
    """Larger wheels on a wider track: 25% more speed per PWM; the firmware, reading the
    mouse off the model, still maps the maze and races a shortest path."""
    maze = mazegen.generate(5, 8, 8)
    mouse = MouseDescription(wheel_diameter_m=0.040, wheel_width_m=0.010, track_m=0.080,
                             mass_kg=0.120)
    report = Mission(maze, MissionConfig(mouse=mouse), seed=0).run()
    assert report["success"], report["failure"]
    assert len(report["speedrun"]["path"]) - 1 == maze.shortest_path_length()
    assert report["touches"] == 0 and report["wall_map_errors"] == 0
    assert math.isclose(Simulator(maze, MissionConfig(mouse=mouse).sim).wheel_radius, 0.02)


def test_the_body_as_described_and_its_parts_on_its_edges():
    mouse = MouseDescription(body_front_m=0.040, body_rear_m=0.025, body_width_m=0.050,
                             centre_of_mass_x_m=0.010)
    sim = sim_of(mouse)
    m = sim.model
    chassis = m.geom("chassis_collision")
    assert chassis.pos[0] + chassis.size[0] == pytest.approx(0.040)
    assert chassis.pos[0] - chassis.size[0] == pytest.approx(-0.025)
    assert chassis.size[1] == pytest.approx(0.025)
    assert m.site("tof_front").pos[0] == pytest.approx(0.040)  # on the nose
    assert m.site("tof_left").pos[1] == pytest.approx(0.028 - 0.005)  # 2 mm in, as before
    for skid in ("front_skid", "rear_skid"):  # still under the chassis
        assert -0.025 < m.geom(skid).pos[0] < 0.040
    assert m.body("mouse").ipos[0] == pytest.approx(0.010)
    geometry = geometry_for(sim, MAZE)
    assert geometry.front_sensor_x_m == pytest.approx(0.040)
    assert geometry.side_sensor_y_m == pytest.approx(0.023)
    # settled on its tyres and the skids moved in under it, the mouse stands level
    for _ in range(200):
        sim.step(Command())
    up = sim.data.xmat[m.body("mouse").id].reshape(3, 3)[2, 2]
    assert up > math.cos(math.radians(3))


def test_sensors_where_described_and_the_firmware_reads_them_there():
    mouse = MouseDescription(front_sensor_x_m=0.064, side_sensor_x_m=0.020,
                             side_sensor_y_m=0.031, sensor_z_m=0.020, sensor_tilt_deg=5.0)
    sim = sim_of(mouse)
    m = sim.model
    assert m.site_pos[m.site("tof_front").id] == pytest.approx([0.064, 0, 0.020])
    assert m.site_pos[m.site("tof_right").id] == pytest.approx([0.020, -0.031, 0.020])
    beam = sim.data.site_xmat[m.site("tof_left").id].reshape(3, 3)[:, 2]
    assert beam[2] == pytest.approx(-math.sin(math.radians(5)))  # tilted down
    geometry = geometry_for(sim, MAZE)
    assert (geometry.front_sensor_x_m, geometry.side_sensor_x_m, geometry.side_sensor_y_m) == (
        pytest.approx(0.064), pytest.approx(0.020), pytest.approx(0.031))


def test_sensors_that_see_only_the_floor_end_the_run_cleanly():
    """Tilted 80 degrees down, every beam meets the floor within 5 mm ahead of its part,
    which the parts do not range: the firmware stops, NO TOF, within seconds."""
    maze = mazes.load(mazes.find("AAMC15Maze"))
    report = Mission(maze, MissionConfig(mouse=MouseDescription(sensor_tilt_deg=80)),
                     seed=0).run()
    assert report["failure"] == "firmware: NO TOF (during the explore)"
    assert report["sim_time_s"] < 10


def _beam(sim: Simulator, name: str) -> list[float]:
    """A ToF's beam (its site's +z) in the mouse's frame."""
    frame = np.empty(9)
    mujoco.mju_quat2Mat(frame, sim.model.site(f"tof_{name}").quat)
    return [frame[2], frame[5], frame[8]]


def test_side_and_diagonal_beams_at_the_described_angles_and_places():
    mouse = MouseDescription(side_sensor_angle_deg=60, diagonal_sensor_x_m=0.050,
                             diagonal_sensor_y_m=0.022, diagonal_sensor_angle_deg=30)
    sim = sim_of(mouse, tof=ToFConfig(sensors=("front", "left", "right", "front_left",
                                                "front_right")))
    a60, a30 = math.radians(60), math.radians(30)
    assert _beam(sim, "left") == pytest.approx([math.cos(a60), math.sin(a60), 0])
    assert _beam(sim, "right") == pytest.approx([math.cos(a60), -math.sin(a60), 0])
    assert _beam(sim, "front_left") == pytest.approx([math.cos(a30), math.sin(a30), 0])
    assert _beam(sim, "front_right") == pytest.approx([math.cos(a30), -math.sin(a30), 0])
    m = sim.model
    assert m.site_pos[m.site("tof_front_right").id] == pytest.approx([0.050, -0.022, 0.012])
    assert geometry_for(sim, MAZE).side_sensor_angle_rad == pytest.approx(a60)
    assert geometry_for(sim_of(MouseDescription()), MAZE).side_sensor_angle_rad == math.pi / 2


def test_side_beams_that_look_ahead_are_read_as_the_distance_square_to_the_wall():
    """At the start, between the start cell's west wall and its east wall, a beam 60
    degrees off the heading travels 1 / sin 60 of the way across; the firmware reads it
    back as the square distance, the one its thresholds are for."""
    sim = sim_of(MouseDescription(side_sensor_angle_deg=60), maze=open_maze(4, 4),
                 tof=ToFConfig(noise_scale=0.0))
    across_mm = (sim.scale.cell - sim.scale.wall_thickness) / 2 * 1000 - 28.0
    raw = sim.readings()
    assert raw.tof_mm["left"] == pytest.approx(across_mm / math.sin(math.radians(60)), abs=1.5)
    config = FirmwareConfig(geometry=geometry_for(sim, sim.maze))
    sensing = WallSensing(config)
    squared = sensing.square(raw)
    assert squared.tof_mm["left"] == pytest.approx(sensing.side_nominal_mm, abs=1.5)
    assert squared.tof_mm["front"] == raw.tof_mm["front"]
    # where the beam meets the wall: ahead of the sensor by the square distance / tan 60
    assert sensing.side_sensor_x_m == pytest.approx(
        0.034 + sensing.side_nominal_mm / 1000 / math.tan(math.radians(60)))


def test_a_mouse_whose_side_beams_look_ahead_completes_a_contest_maze():
    maze = mazes.load(mazes.find("AAMC15Maze"))
    config = dataclasses.replace(load_config(None, "contest"),
                                 mouse=MouseDescription(side_sensor_angle_deg=60))
    report = Mission(maze, config, seed=0).run()
    assert report["success"], report["failure"]
    assert report["touches"] == 0 and report["wall_map_errors"] == 0
    assert len(report["speedrun"]["path"]) - 1 == maze.shortest_path_length()
