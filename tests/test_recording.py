"""The Rerun recording, read back with rerun's own reader."""

import pytest

from mousesim import mazegen
from mousesim.runner import Mission
from viz.recorder import Recorder, read_back


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    maze = mazegen.generate(7, 5, 5)
    mission = Mission(maze, seed=1, observer=Recorder(path))
    report = mission.run()
    return path, report, mission.telemetry


EXPECTED = {
    "/world/maze/walls": "rerun.archetypes.Boxes3D",
    "/world/mouse": "rerun.archetypes.Transform3D",
    "/world/trail": "rerun.archetypes.LineStrips3D",
    "/world/tof": "rerun.archetypes.LineStrips3D",
    "/mouse/tof": "rerun.archetypes.Scalars",
    "/mouse/encoders": "rerun.archetypes.Scalars",
    "/mouse/wheel_speed": "rerun.archetypes.Scalars",
    "/firmware/pid/wall": "rerun.archetypes.Scalars",
    "/firmware/pid/encoder": "rerun.archetypes.Scalars",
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
    path, _, _ = recorded
    archetypes = read_back(path)["archetypes"]
    for entity, archetype in EXPECTED.items():
        assert archetype in archetypes.get(entity, set()), entity
    # the plots name their series: the PID terms, the sensors
    assert "rerun.archetypes.SeriesLines" in archetypes["/firmware/pid/wall"]
    assert "rerun.archetypes.SeriesLines" in archetypes["/mouse/tof"]


def test_last_sim_time_matches_the_report(recorded):
    path, report, _ = recorded
    assert report["success"]
    assert read_back(path)["last_sim_time_s"] == pytest.approx(report["sim_time_s"], abs=1e-6)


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

    path, _, _ = recorded
    assert RrdReader(str(path)).blueprints(), "a default blueprint is saved with the recording"
    assert {"DRIVE", "ROTATE", "IDLE", "SPEEDRUN srDriving"} <= set(_texts(path,
                                                                          "/firmware/state"))


def test_every_turn_decision_is_on_the_timeline_with_its_cell(recorded):
    path, _, telemetry = recorded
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
