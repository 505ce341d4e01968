"""Physics checked against the motor model, the geometry and the ground truth."""

import math

import mujoco
import pytest
from helpers import encoder_distance, open_maze, run_pwm

from controllers.hal import Command
from mousesim import config as cfg
from mousesim import mazegen
from mousesim.maze import parse_text
from mousesim.mouse import MouseDescription
from mousesim.sim import VL53L0X, SimConfig, Simulator, ToFConfig


@pytest.mark.parametrize("pwm", [40, 120, 255])
def test_steady_wheel_speed_matches_the_motor_model(pwm):
    sim = Simulator(open_maze(), SimConfig(motor_mismatch=0.0))
    sim.model.opt.gravity[:] = 0  # wheels in the air: no load but the gearbox's
    sim.data.qpos[2] += 0.05
    run_pwm(sim, pwm, pwm, 1.5)
    predicted = sim.predicted_wheel_speed(pwm)
    for speed in sim.truth().wheel_speed:
        assert speed == pytest.approx(predicted, rel=0.05)
    # and against the datasheet line: no-load 16 000 rpm at the motor at 6 V
    volts = 7.4 * pwm / 255
    assert predicted < volts / 6 * 16000 * 2 * math.pi / 60 / 20


def test_equal_pwm_veers_with_mismatch_and_not_without():
    def heading_change(mismatch, seed):
        sim = Simulator(open_maze(), SimConfig(motor_mismatch=mismatch), seed=seed)
        run_pwm(sim, 60, 60, 1.5)
        truth = sim.truth()
        assert sim.touches == 0
        return math.degrees(truth.yaw - math.pi / 2), sim.motor_factors

    straight, _ = heading_change(0.0, 1)
    assert abs(straight) < 0.5
    veer, factors = heading_change(0.03, 1)
    assert abs(factors[0] - factors[1]) > 0.01
    assert abs(veer) > 3
    # the faster motor's side runs ahead: a stronger right motor turns left (+yaw)
    assert math.copysign(1, veer) == math.copysign(1, factors[1] - factors[0])


def wall_distance_ahead(sim, name):
    """Distance (m) from a ToF site to the first wall along its axis, from the maze geometry."""
    maze, c, t = sim.maze, sim.scale.cell, sim.scale.wall_thickness
    site = sim.model.site(f"tof_{name}").id
    origin = sim.data.site_xpos[site].copy()
    direction = sim.data.site_xmat[site].reshape(3, 3)[:, 2]
    best = math.inf
    # horizontal wall lines cross the ray at y = line * c, vertical ones at x = line * c
    for lines, across, along in ((maze.horizontal, 1, 0), (maze.vertical, 0, 1)):
        if abs(direction[across]) < 1e-9:
            continue
        for line, walls in enumerate(lines):
            face = line * c - math.copysign(t / 2, direction[across])
            s = (face - origin[across]) / direction[across]
            hit = origin[along] + s * direction[along]
            for i, wall in enumerate(walls):
                if wall and s > 0 and i * c - t / 2 <= hit <= (i + 1) * c + t / 2:
                    best = min(best, s)
    return best


@pytest.mark.parametrize("pose", [(0.09, 0.09, 90), (0.5, 0.3, 0), (0.7, 1.1, 200),
                                  (1.0, 0.2, -60)])
def test_tof_matches_the_geometry(pose):
    sim = Simulator(open_maze(), SimConfig(tof=ToFConfig(
        sensors=("front", "left", "right", "front_left", "front_right"))), seed=7)
    x, y, yaw = pose
    q = sim.data.qpos
    q[0], q[1] = x, y
    q[3:7] = [math.cos(math.radians(yaw) / 2), 0, 0, math.sin(math.radians(yaw) / 2)]
    mujoco.mj_forward(sim.model, sim.data)
    sim._update_tof(force=True)
    readings = sim.readings()
    for name, part in zip(sim.tof_names, sim._tof_parts):
        expected = wall_distance_ahead(sim, name)
        if expected > part.max_range_m:
            assert readings.tof_mm[name] == part.out_of_range_mm, name
            continue
        sigma = max(part.sigma_floor_m, part.sigma_fraction * expected)
        assert abs(readings.tof_mm[name] / 1000 - expected) < 4 * sigma + 0.0005, name


def test_tof_update_period_and_hold():
    sim = Simulator(open_maze(), SimConfig(), seed=2)
    values, changes = [], 0
    for _ in range(500):  # 1 s
        r = sim.step(Command(pwm_left=60, pwm_right=60))
        if values and r.tof_mm["front"] != values[-1]:
            changes += 1
        values.append(r.tof_mm["front"])
    # a new front reading every 33 ms at most: 30 in one second
    assert 15 <= changes <= 1 / VL53L0X.update_period_s + 1


def test_tof_out_of_range_code_and_dropouts():
    sim = Simulator(open_maze(16, 16), SimConfig(tof=ToFConfig(dropout_probability=1.0)))
    assert sim.readings().tof_mm == {"front": 8190, "left": 255, "right": 255}
    sim = Simulator(open_maze(16, 16), SimConfig())
    # 16 cells ahead, far beyond the side part's 200 mm: the side reads its code
    assert sim.readings().tof_mm["left"] < 255  # the start wall is near
    sim.data.qpos[0] += 0.5
    mujoco.mj_forward(sim.model, sim.data)
    sim._update_tof(force=True)
    assert sim.readings().tof_mm["left"] == 255


def test_encoders_match_truth_at_search_speed():
    sim = Simulator(open_maze(), SimConfig(motor_mismatch=0.0), seed=3)
    readings = run_pwm(sim, 70, 70, 1.0)
    truth = sim.truth()
    true_distance = math.hypot(truth.x - 0.09, truth.y - 0.09)
    assert 0.4 > truth.speed > 0.3  # about search speed
    assert encoder_distance(sim, readings) == pytest.approx(true_distance, rel=0.02)


def test_full_pwm_from_standstill_slips():
    sim = Simulator(open_maze(), SimConfig(motor_mismatch=0.0), seed=3)
    readings = run_pwm(sim, 255, 255, 0.2)
    truth = sim.truth()
    true_distance = math.hypot(truth.x - 0.09, truth.y - 0.09)
    assert encoder_distance(sim, readings) > 1.1 * true_distance


def test_encoder_resolution():
    sim = Simulator(open_maze(), SimConfig(mouse=MouseDescription(encoder_counts_per_rev=12)))
    assert sim.counts_per_wheel_rev == 12 * 20
    sim.data.qpos[sim._wheel_qpos[0]] = 2 * math.pi * 1.5
    sim.data.qpos[sim._wheel_qpos[1]] = -2 * math.pi / 240 * 0.5
    assert sim.encoder_counts() == (360, -1)


def test_touch_counted_once_per_contact_episode():
    sim = Simulator(open_maze(2, 2), SimConfig(motor_mismatch=0.0))
    run_pwm(sim, 60, 60, 1.5)  # into the north wall and stay there
    assert sim.touches == 1
    run_pwm(sim, -60, -60, 0.5)  # back off
    run_pwm(sim, 60, 60, 1.0)  # and hit it again
    assert sim.touches == 2


def test_same_seed_is_bit_for_bit():
    def trace(seed):
        sim = Simulator(mazegen.generate(6), SimConfig(), seed=seed)
        out = []
        for i in range(400):
            r = sim.step(Command(pwm_left=50 + i % 30, pwm_right=60))
            out.append((r.t_ms, tuple(r.tof_mm.values()), r.encoders, sim.data.qpos.tobytes()))
        return out

    assert trace(4) == trace(4)
    assert trace(4) != trace(5)


def test_the_maze_left_out_of_the_steps_kinematics_changes_nothing():
    """The simulator turns MuJoCo's sleeping on so that the maze's static geoms (walls,
    posts and floor panels, each its own geom in a maze built to tolerances) are left
    out of each step's kinematics; the mouse itself never sleeps. Driving, at rest
    for a while (when a body would fall asleep) and off again, into a wall: the same
    run, bit for bit, as with sleeping off."""
    from mousesim.runner import load_config

    config = load_config(None, "contest").sim
    maze = mazegen.generate(6)

    def trace(sleeping):
        sim = Simulator(maze, config, seed=3)
        assert bool(sim.model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_SLEEP)
        if not sleeping:
            sim.model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        out = []
        for pwm, seconds in ((70, 1.0), (0, 1.5), (90, 1.5)):
            for _ in range(round(seconds / sim.config.control_period_s)):
                r = sim.step(Command(pwm_left=pwm, pwm_right=pwm))
                out.append((r.tof_mm, r.encoders, sim.data.qpos.tobytes()))
        return out, sim.touches

    with_sleep, touches = trace(True)
    assert touches >= 1  # it drove into a wall: contacts with the maze's geoms count
    assert (with_sleep, touches) == trace(False)


def test_button():
    sim = Simulator(open_maze(2, 2))
    assert not sim.readings().button
    sim.press_button(0.01)
    assert sim.step(Command()).button
    run_pwm(sim, 0, 0, 0.02)
    assert not sim.readings().button


def test_config_validation_and_toml(tmp_path):
    with pytest.raises(ValueError, match="whole multiple"):
        SimConfig(control_period_s=0.0015, physics_period_s=0.001)
    with pytest.raises(ValueError, match="valid: front"):
        ToFConfig(sensors=("back",))
    path = tmp_path / "c.toml"
    path.write_text("[sim]\nmotor_mismatch = 0.1\n\n[sim.tof]\nrays = 5\nnoise_scale = 0\n")
    loaded = cfg.load_tables(path, {"sim": SimConfig})["sim"]
    assert loaded.motor_mismatch == 0.1 and loaded.tof.rays == 5 and loaded.tof.noise_scale == 0
    round_trip = tmp_path / "d.toml"
    round_trip.write_text(cfg.to_toml({"sim": loaded}))
    assert cfg.load_tables(round_trip, {"sim": SimConfig})["sim"] == loaded
    path.write_text("[sim]\nmotor_mismatch = 0.1\nbattery = 3\n")
    with pytest.raises(cfg.ConfigError, match=r"line 3.*unknown key 'battery'.*battery_voltage"):
        cfg.load_tables(path, {"sim": SimConfig})
    path.write_text("[sim]\n\nmotor_mismatch = 0.9\n")
    with pytest.raises(cfg.ConfigError, match=r"line 3.*motor_mismatch"):
        cfg.load_tables(path, {"sim": SimConfig})
    path.write_text("[sim]\nmotor_mismatch = 'x'\n")
    with pytest.raises(cfg.ConfigError, match=r"line 2.*number"):
        cfg.load_tables(path, {"sim": SimConfig})
    path.write_text("[sim\n")
    with pytest.raises(cfg.ConfigError, match=r"line 1.*TOML"):
        cfg.load_tables(path, {"sim": SimConfig})


def _placed(sim, x, y, yaw=0.0):
    q = sim.data.qpos
    q[0], q[1] = x, y
    q[3:7] = [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
    mujoco.mj_forward(sim.model, sim.data)
    sim._update_tof(force=True)
    return sim


def test_the_cone_reads_the_signal_weighted_mean_of_what_it_meets():
    """A post just off the axis pulls the cone's reading in by its share of the light;
    a single ray does not see it. Expected figures worked out from the geometry."""
    maze = open_maze(3, 3)
    one = _placed(Simulator(maze, SimConfig(tof=ToFConfig(rays=1, noise_scale=0))),
                  0.27, 0.192)
    five = _placed(Simulator(maze, SimConfig(tof=ToFConfig(rays=5, noise_scale=0))),
                   0.27, 0.192)
    # facing east, the front sensor at x = 0.33 m, 6 mm north of the post at (0.36, 0.18):
    # the axis meets the outer wall's face at x = 0.534 m; the ray 12.5 degrees south meets
    # the post's north face 6 mm aside (27 mm on, inside its 0.354..0.366 m span), edge-on;
    # the ray north meets the outer wall; the upper ray passes over it, the lower one
    # meets only the floor, which the part does not see
    edge = math.radians(12.5)
    centre_share = 1 - math.exp(-0.5)  # a Gaussian beam, 1/e^2 at the cone's edge
    edge_share = (1 - centre_share) / 4
    returns = [(0.204, centre_share * 1.0),
               (0.006 / math.sin(edge), edge_share * math.sin(edge)),
               (0.204 / math.cos(edge), edge_share * math.cos(edge))]
    signals = [share / d**2 for d, share in returns]
    expected_m = sum(s * d for s, (d, _) in zip(signals, returns)) / sum(signals)
    assert one.true_tof_m()["front"] == pytest.approx(0.204, abs=1e-6)
    assert five.true_tof_m()["front"] == pytest.approx(expected_m, abs=1e-6)
    assert five.readings().tof_mm["front"] == round(expected_m * 1000)


def test_the_cone_does_not_read_the_floor():
    """In open floor, with no wall within a side sensor's range, the five-ray cone reads
    out of range as the single ray does: its lower rays meet the floor, which the part
    does not report."""
    five = _placed(Simulator(open_maze(5, 5), SimConfig(tof=ToFConfig(rays=5, noise_scale=0))),
                   0.45, 0.45)
    # a lower ray would meet the floor about 130 mm out (these sensors read 129 mm while
    # the rays saw the floor)
    assert five.readings().tof_mm["left"] == five.readings().tof_mm["right"] == 255


def test_a_wall_at_the_cone_edge_alone_is_too_weak_to_read():
    """Beside an open side, the cone's forward edge ray meets the corner of the
    neighbour's cross wall edge-on, 65 mm out: too little light for the VL6180X (the
    axis meets a wall beyond its 200 mm), which reads out of range. Read as the nearest
    hit, it would be a wall of this cell."""
    maze = parse_text("""\
o---o---o
|   |   |
o   o---o
|       |
o---o---o
""")
    # facing east in cell (0, 0), its north side open; the left sensor 14 mm short of the
    # west face (x = 0.174 m) of the wall between (0, 1) and (1, 1)
    sim = Simulator(maze, SimConfig(tof=ToFConfig(rays=5, noise_scale=0)))
    sensor = sim.model.site("tof_left").pos
    _placed(sim, 0.160 - sensor[0], 0.09)
    edge = math.radians(12.5)
    edge_ray_m = 0.014 / math.sin(edge)
    assert 0.09 + sensor[1] + edge_ray_m * math.cos(edge) > 0.174  # on that wall's face
    axis_m = 0.354 - (0.09 + sensor[1])  # to the north wall of (0, 1)
    assert axis_m > 0.2 and edge_ray_m * 1000 < 146  # 146 mm: the firmware's wall limit
    assert sim.readings().tof_mm["left"] == 255


def _share_lost(tof, true_m, incidence=1.0, draws=20000):
    sim = Simulator(open_maze(4, 4), SimConfig(tof=tof))
    part = tof.part("left")  # the VL6180X: 200 mm
    lost = sum(sim._tof_model(true_m, part, tof, incidence) == part.out_of_range_mm
               for _ in range(draws))
    return lost / draws


@pytest.mark.parametrize("true_m, incidence, expected", [
    (0.05, 1.0, 0.4 * 0.25 ** 2),  # a quarter of the range: a sixteenth of the figure
    (0.10, 1.0, 0.4 * 0.5 ** 2),
    (0.18, 1.0, 0.4 * 0.9 ** 2),
    (0.10, 0.5, 1 - (1 - 0.1) * (1 - 0.2 * 0.5)),  # 60 degrees off the normal
])
def test_range_status_failures_grow_with_distance_and_incidence(true_m, incidence, expected):
    tof = ToFConfig(status_fail_at_max=0.4, status_fail_grazing=0.2)
    share = _share_lost(tof, true_m, incidence)
    sigma = math.sqrt(expected * (1 - expected) / 20000)
    assert share == pytest.approx(expected, abs=4 * sigma + 1e-4)
    assert _share_lost(ToFConfig(), true_m, incidence, draws=2000) == 0.0


def test_crosstalk_reads_short_as_often_as_stated():
    tof = ToFConfig(crosstalk_probability=0.05, noise_scale=0.0)
    sim = Simulator(open_maze(4, 4), SimConfig(tof=tof))
    part = tof.part("front")
    readings = [sim._tof_model(0.5, part, tof) for _ in range(20000)]
    short = sum(r < 490 for r in readings) / len(readings)
    # a spurious return anywhere between 30 mm and 500 mm: 98% of them below 490 mm
    expected = 0.05 * (490 - 30) / (500 - 30)
    assert short == pytest.approx(expected, abs=4 * math.sqrt(expected / 20000))
    assert sorted(set(readings))[-1] == 500 and min(readings) >= 30


def test_latency_reports_the_distance_at_the_middle_of_the_window():
    """Driving at a wall at a steady speed, each front reading is of where the mouse was
    half a ranging period before it, so it reads long by speed x period / 2."""
    gaps = {}
    for latency in (False, True):
        sim = Simulator(open_maze(1, 10), SimConfig(motor_mismatch=0.0, tof=ToFConfig(
            noise_scale=0.0, latency=latency)))
        run_pwm(sim, 60, 60, 1.5)  # up to a steady speed
        speed, last, gap = sim.truth().speed, None, []
        for _ in range(300):
            reading = run_pwm(sim, 60, 60, 0.002).tof_mm["front"]
            if reading != last:
                gap.append(reading / 1000 - sim.true_tof_m()["front"])
                last = reading
        gaps[latency] = sum(gap[1:]) / len(gap[1:])
    expected = speed * VL53L0X.update_period_s / 2
    assert abs(gaps[False]) < 0.001
    assert gaps[True] == pytest.approx(expected, abs=0.0015)
