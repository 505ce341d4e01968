"""The Rerun recording, read back with rerun's own reader; its values checked against
the run (the report, the telemetry, the simulator) and computed here."""

import math

import numpy as np
import pytest

from mousesim import mazegen
from mousesim.runner import Mission, load_config
from viz.recorder import Recorder, read_back

CELL = 0.18


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    maze = mazegen.generate(7, 5, 5)
    mission = Mission(maze, seed=1, observer=Recorder(path))
    report = mission.run()
    return path, report, mission.telemetry, mission.sim


@pytest.fixture(scope="module")
def touching(tmp_path_factory):
    """A run whose motors differ by 30%, untrimmed: it touches walls."""
    folder = tmp_path_factory.mktemp("touching")
    config = folder / "mismatch.toml"
    config.write_text("[sim]\nmotor_factors = [1.15, 0.85]\n[run]\ntime_limit_s = 40\n"
                      "[firmware]\nlearn_motor_balance = false\n")
    path = folder / "run.rrd"
    mission = Mission(mazegen.generate(7, 5, 5), load_config(config, "ideal"), seed=1,
                      observer=Recorder(path))
    report = mission.run()
    return path, report, mission.sim


EXPECTED = {
    "/world/maze/walls": "rerun.archetypes.Boxes3D",
    "/world/mouse": "rerun.archetypes.Transform3D",
    "/world/trail": "rerun.archetypes.LineStrips3D",
    "/world/tof": "rerun.archetypes.LineStrips3D",
    "/world/maze/posts": "rerun.archetypes.Boxes3D",
    "/mouse/motors/pwm": "rerun.archetypes.Scalars",
    "/mouse/motors/voltage": "rerun.archetypes.Scalars",
    "/mouse/motors/current": "rerun.archetypes.Scalars",
    "/mouse/battery": "rerun.archetypes.Scalars",
    "/firmware/pose_error": "rerun.archetypes.Scalars",
    "/map": "rerun.archetypes.Transform3D",
    "/map/mouse": "rerun.archetypes.Arrows2D",
    "/map/believed_mouse": "rerun.archetypes.Points2D",
    "/map/trail": "rerun.archetypes.LineStrips2D",
    "/speedrun/profile": "rerun.archetypes.LineStrips2D",
    "/speedrun/cells": "rerun.archetypes.LineStrips2D",
    "/mouse/tof": "rerun.archetypes.Scalars",
    "/mouse/encoders": "rerun.archetypes.Scalars",
    "/mouse/wheel_speed": "rerun.archetypes.Scalars",
    "/firmware/pid/wall": "rerun.archetypes.Scalars",
    "/firmware/pid/encoder": "rerun.archetypes.Scalars",
    "/firmware/motor_gains": "rerun.archetypes.Scalars",
    "/firmware/state": "rerun.archetypes.TextLog",
    "/firmware/turns": "rerun.archetypes.TextLog",
    "/firmware/oled": "rerun.archetypes.TextDocument",
    "/map/believed_walls": "rerun.archetypes.LineStrips2D",
    "/map/true_walls": "rerun.archetypes.LineStrips2D",
    "/map/flood": "rerun.archetypes.Points2D",
    "/map/planned_path": "rerun.archetypes.LineStrips2D",
    "/mission/phase": "rerun.archetypes.TextLog",
    "/mission/report": "rerun.archetypes.TextDocument",
}


def test_entity_paths_and_archetypes(recorded):
    path = recorded[0]
    archetypes = read_back(path)["archetypes"]
    for entity, archetype in EXPECTED.items():
        assert archetype in archetypes.get(entity, set()), entity
    # the plots name their series: the PID terms, the sensors
    assert "rerun.archetypes.SeriesLines" in archetypes["/firmware/pid/wall"]
    assert "rerun.archetypes.SeriesLines" in archetypes["/mouse/tof"]


def test_last_sim_time_matches_the_report(recorded):
    path, report = recorded[:2]
    assert report["success"]
    assert read_back(path)["last_sim_time_s"] == pytest.approx(report["sim_time_s"], abs=1e-6)


def _rows(path, entity, component):
    """Each row of ``component`` (e.g. "Scalars:scalars") of ``entity``, with its
    sim_time (s; None for static data), in time order."""
    from rerun.chunk import RrdReader

    rows = []
    for chunk in RrdReader(str(path)).stream().to_chunks():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        if component not in batch.schema.names:
            continue
        times = ([None] * batch.num_rows if "sim_time" not in batch.schema.names else
                 batch.column("sim_time").to_numpy(zero_copy_only=False)
                 .astype("timedelta64[ns]").astype(np.int64) / 1e9)
        rows.extend(zip(times, batch.column(component).to_pylist()))
    return sorted(rows, key=lambda row: -1 if row[0] is None else row[0])


def _texts(path, entity):
    """Every TextLog line of ``entity`` in the recording, in order."""
    from rerun.chunk import RrdReader

    texts = []
    for chunk in RrdReader(str(path)).stream().to_chunks():
        if chunk.entity_path == entity:
            batch = chunk.to_record_batch()
            column = [c for c in batch.schema.names if c.endswith("TextLog:text")][0]
            for values in batch.column(column).to_pylist():
                texts.extend(values)
    return texts


def test_recording_holds_the_blueprint_and_the_state_log(recorded):
    from rerun.chunk import RrdReader

    path = recorded[0]
    assert RrdReader(str(path)).blueprints(), "a default blueprint is saved with the recording"
    assert {"DRIVE", "ROTATE", "IDLE", "SPEEDRUN srDriving"} <= set(_texts(path,
                                                                          "/firmware/state"))


def test_every_turn_decision_is_on_the_timeline_with_its_cell(recorded):
    path, _, telemetry, _ = recorded
    assert telemetry.turn_log
    expected = [f"turn {turn} in cell ({x}, {y})" for (x, y), turn in telemetry.turn_log]
    assert _texts(path, "/firmware/turns") == expected


def test_rate_knob_and_bad_rate(tmp_path):
    with pytest.raises(ValueError, match="rate_hz"):
        Recorder(tmp_path / "x.rrd", rate_hz=0)
    maze = mazegen.generate(7, 5, 5)
    sizes = []
    for rate in (10, 100):
        path = tmp_path / f"r{rate}.rrd"
        Mission(maze, seed=1, observer=Recorder(path, rate_hz=rate)).run()
        sizes.append(path.stat().st_size)
    assert sizes[1] > 2 * sizes[0]


def test_the_pose_error_at_the_end_is_the_telemetrys_pose_against_the_truth(recorded):
    path, report, telemetry, sim = recorded
    rows = _rows(path, "/firmware/pose_error", "Scalars:scalars")
    t, (along_mm, cross_mm, heading_deg) = rows[-1]
    assert t == pytest.approx(report["sim_time_s"], abs=1e-6)
    truth = sim.truth()
    x, y, yaw = telemetry.pose
    dx, dy = x - truth.x, y - truth.y
    # the error in the frame of the true heading: ahead, and to its left
    assert along_mm == pytest.approx(1000 * (dx * math.cos(truth.yaw) + dy * math.sin(truth.yaw)),
                                     abs=1e-3)
    assert cross_mm == pytest.approx(1000 * (dy * math.cos(truth.yaw) - dx * math.sin(truth.yaw)),
                                     abs=1e-3)
    wrapped = (math.degrees(yaw - truth.yaw) + 180) % 360 - 180
    assert heading_deg == pytest.approx(wrapped, abs=1e-4)
    # a clean run: the firmware knows where it is to within a few millimetres all along
    errors = np.array([values for _, values in rows])
    assert np.abs(errors[:, :2]).max() < 0.15 * CELL * 1000
    assert np.abs(errors[:, 2]).max() < 10


def test_the_map_is_north_up_with_both_markers_and_their_headings(recorded):
    path = recorded[0]
    (_, scale), = _rows(path, "/map", "Transform3D:scale")
    assert scale == [[1.0, -1.0, 1.0]]  # the 2D view's y-down, flipped
    truth = _rows(path, "/map/mouse", "Points2D:positions")
    believed = _rows(path, "/map/believed_mouse", "Points2D:positions")
    assert len(truth) == len(believed) > 100
    # the run starts at (0, 0)'s centre facing north: y grows as it drives off
    assert truth[0][1][0] == pytest.approx([CELL / 2, CELL / 2], abs=1e-6)
    first_second = [xy[0] for t, xy in truth if t <= 0.6]
    assert first_second[-1][1] > CELL / 2 + 0.05 and abs(first_second[-1][0] - CELL / 2) < 0.01
    _, (arrow,) = _rows(path, "/map/mouse", "Arrows2D:vectors")[0]
    assert arrow[0] == pytest.approx(0, abs=1e-6) and arrow[1] > 0  # north


def test_the_trail_grows_one_joined_segment_a_sample(recorded):
    path = recorded[0]
    segments = [strip[0] for _, strip in _rows(path, "/world/trail", "LineStrips3D:strips")]
    positions = [xy[0] for _, xy in _rows(path, "/map/mouse", "Points2D:positions")]
    assert len(segments) == len(positions)
    for (_, b), (c, _), xy in zip(segments, segments[1:], positions):
        assert c == pytest.approx(b)  # each segment starts where the last ended
        assert b[:2] == pytest.approx(xy, abs=1e-6)


def test_every_post_is_in_the_3d_maze(recorded):
    path = recorded[0]
    (_, centres), = _rows(path, "/world/maze/posts", "Boxes3D:centers")
    lattice = {(round(x / CELL), round(y / CELL)) for x, y, _ in centres}
    assert lattice == {(i, j) for i in range(6) for j in range(6)}


def test_the_motors_voltage_is_the_battery_times_the_duty(recorded):
    path, _, _, sim = recorded
    pwm = _rows(path, "/mouse/motors/pwm", "Scalars:scalars")
    volts = _rows(path, "/mouse/motors/voltage", "Scalars:scalars")
    battery = _rows(path, "/mouse/battery", "Scalars:scalars")
    assert len(pwm) == len(volts) == len(battery)
    factors = sim.motor_factors
    driven = 0
    for (_, duty), (_, v), (_, supply) in zip(pwm, volts, battery):
        assert supply[0] == pytest.approx(sim.config.battery_voltage)  # the ideal world's
        for side in (0, 1):
            assert v[side] == pytest.approx(supply[0] * factors[side] * duty[side] / 255,
                                            abs=1e-5)
            driven += abs(duty[side]) > 50
    assert driven > 100
    amps = np.array([a for _, a in _rows(path, "/mouse/motors/current", "Scalars:scalars")])
    # an N20 of this class stalls at well under an amp at 7.4 V
    assert 0.02 < np.abs(amps).max() < 1.0


def test_the_motor_gains_plotted_end_on_the_reports(recorded):
    path, report = recorded[:2]
    gains = [g for _, g in _rows(path, "/firmware/motor_gains", "Scalars:scalars")]
    assert gains[0] == [1.0, 1.0]  # not measured yet
    assert gains[-1] == pytest.approx(report["motors"]["measured_gains"], abs=1e-4)
    assert gains[-1] != [1.0, 1.0]


def test_the_speed_profile_runs_to_the_reports_speedrun_distance(recorded):
    path, report = recorded[:2]
    (_, strips), = [row for row in _rows(path, "/speedrun/profile", "LineStrips2D:strips")
                    if row[0] is not None][-1:]
    profile = np.array(strips[0])
    distance = report["speedrun"]["distance_m"]
    assert profile[-1, 0] == pytest.approx(distance, abs=1e-5)
    assert profile[0, 0] == pytest.approx(0.0, abs=1e-6)
    assert np.all(np.diff(profile[:, 0]) >= -1e-9)  # distance only grows
    assert 0.9 * report["speedrun"]["max_speed_mps"] < profile[:, 1].max() <= (
        report["speedrun"]["max_speed_mps"] + 5e-5)  # the report rounds to 0.1 mm/s
    # a tick for each cell entered on the way, the start's included
    (_, ticks), = [row for row in _rows(path, "/speedrun/cells", "LineStrips2D:strips")][-1:]
    assert len(ticks) == len(report["speedrun"]["path"])


def test_every_touch_is_an_event_on_the_timeline_and_a_marker_where_it_was(touching):
    path, report, sim = touching
    assert report["touches"] >= 2
    events = _rows(path, "/events/touches", "TextLog:text")
    assert len(events) == report["touches"]
    assert [t for t, _ in events] == pytest.approx([t for t, _, _ in sim.touch_log], abs=1e-6)
    (_, markers), = _rows(path, "/map/touches", "Points2D:positions")[-1:]
    assert len(markers) == report["touches"]
    thickness = 0.012
    for x, y in markers:  # on a wall's face: half a wall from a lattice line
        off_line = min(abs(x - round(x / CELL) * CELL), abs(y - round(y / CELL) * CELL))
        assert off_line <= thickness / 2 + 0.001
