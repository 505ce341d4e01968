"""Every run to a Rerun recording: what the mouse believed beside what was true.

Entity paths mirror the world:

- ``world/maze/walls``, ``world/maze/posts``, ``world/maze/floor`` (static boxes, to scale);
- ``world/mouse`` (ground-truth pose), ``world/mouse/body`` (a box),
  ``world/trail/recent`` (the last 2 s), ``world/trail/full`` (at the end);
- ``world/tof``: each ToF ray from its sensor, as long as its reading;
- ``mouse/tof`` (mm, one series per sensor; a gap where a part reads out of range),
  ``mouse/encoders`` (counts, left and right), ``mouse/wheel_speed`` (rad/s),
  ``mouse/speed`` (m/s, truth);
- ``firmware/pid/wall`` and ``firmware/pid/encoder``: the series error, p, i, d, output;
- ``firmware/state`` (text log of FSM changes, srTurning/srDriving included),
  ``firmware/oled`` (the OLED lines);
- ``map/true_walls``, ``map/believed_walls`` (wrong walls in red),
  ``map/flood`` (flood values per cell), ``map/planned_path``, ``map/mouse``;
- ``mission/phase`` (text log), ``mission/report`` (the final run report).

Timeline ``sim_time`` (a duration) for live data; poses and plots at
``rate_hz``, states and walls at every change; static data once.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "sim_time"
PID_TERMS = ["error", "p", "i", "d", "output"]
GREY, WHITE, RED, GREEN = [90, 90, 90], [235, 235, 235], [230, 40, 40], [60, 200, 90]


def default_blueprint() -> rrb.Blueprint:
    """3D maze and mouse; top-down believed map; PID and speed plots; state log and OLED."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="maze and mouse", origin="world"),
                rrb.Spatial2DView(name="believed walls and flood", origin="map"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(name="wall-centering PID", origin="firmware/pid/wall"),
                rrb.TimeSeriesView(name="encoder PID", origin="firmware/pid/encoder"),
                rrb.TimeSeriesView(name="wheel speeds (rad/s)", origin="mouse/wheel_speed"),
                rrb.TimeSeriesView(name="ToF (mm)", origin="mouse/tof"),
                rrb.TimeSeriesView(name="encoders (counts)", origin="mouse/encoders"),
            ),
            rrb.Vertical(
                rrb.TextLogView(name="FSM state", origin="firmware/state"),
                rrb.TextLogView(name="mission", origin="mission/phase"),
                rrb.TextDocumentView(name="OLED", origin="firmware/oled"),
                rrb.TextDocumentView(name="run report", origin="mission/report"),
            ),
            column_shares=[3, 2, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE, play_state="following", state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def _quat_xyzw(wxyz) -> list[float]:
    """MuJoCo quaternions are w, x, y, z; Rerun's x, y, z, w."""
    w, x, y, z = wxyz
    return [x, y, z, w]


class Recorder:
    """A run observer (see ``mousesim.runner.Observer``) that writes a .rrd file.

    ``path`` is the .rrd file; ``spawn`` streams to a live viewer as well.
    """

    def __init__(self, path: str | Path | None = None, *, spawn: bool = False,
                 rate_hz: float = 50.0, application_id: str = "mousesim"):
        if rate_hz <= 0:
            raise ValueError(f"rate_hz must be positive, not {rate_hz}")
        self.path = None if path is None else Path(path)
        self.spawn = spawn
        self.period_s = 1.0 / rate_hz
        self.rec = rr.RecordingStream(application_id)
        self._next_sample = 0.0
        self._state = None
        self._oled = None
        self._phase = None
        self._walls = None
        self._flood = None
        self._path = None
        self._trail: list[list[float]] = []
        self._closed = False

    # -- the observer protocol ---------------------------------------------------

    def start(self, sim, firmware) -> None:
        blueprint = default_blueprint()
        if self.path is not None:
            self.rec.save(self.path, default_blueprint=blueprint)
        if self.spawn:
            self.rec.spawn(default_blueprint=blueprint)
        self.sim = sim
        self.maze = sim.maze
        self.cell = sim.scale.cell
        self.rec.send_recording_name(f"{self.maze.name or 'maze'} {firmware.config.strategy}")
        self._log_static(sim)
        self._time(sim.time_s)
        self._log_changes(firmware)
        self._log_live(sim, firmware, sim.readings())
        self._next_sample = sim.time_s + self.period_s

    def step(self, sim, firmware, readings, command) -> None:
        t = sim.time_s
        self._time(t)
        self._log_changes(firmware)
        if t + 1e-9 < self._next_sample:
            return
        self._next_sample = t + self.period_s
        self._log_live(sim, firmware, readings)

    def finish(self, report: dict) -> None:
        if self._closed:
            return
        self._time(report.get("sim_time_s") or 0.0)
        if self._trail:
            self.rec.log("world/trail/full", rr.LineStrips3D([self._trail], colors=[250, 200, 40],
                                                             radii=0.0015))
        self.rec.log("mission/report", rr.TextDocument(
            "```json\n" + json.dumps(report, indent=2) + "\n```", media_type="text/markdown"))
        outcome = "success" if report.get("success") else f"failed: {report.get('failure')}"
        level = "INFO" if report.get("success") else "ERROR"
        self.rec.log("mission/phase", rr.TextLog(f"end: {outcome}", level=level))
        self.close()

    def close(self) -> None:
        """Flush and close the file; safe to call more than once."""
        if self._closed:
            return
        self._closed = True
        self.rec.flush()
        self.rec.disconnect()

    # -- static ----------------------------------------------------------------------

    def _time(self, t: float) -> None:
        self.rec.set_time(TIMELINE, duration=t)

    def _log_static(self, sim) -> None:
        model = sim.model
        centres, sizes, post_centres, post_sizes = [], [], [], []
        floor = None
        for g in range(model.ngeom):
            name = model.geom(g).name
            if name.startswith("wall_"):
                centres.append(model.geom_pos[g])
                sizes.append(model.geom_size[g])
            elif name.startswith("post_"):
                post_centres.append(model.geom_pos[g])
                post_sizes.append(model.geom_size[g])
            elif name == "floor":
                floor = (model.geom_pos[g], model.geom_size[g])
        log = self.rec.log
        log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        if centres:
            log("world/maze/walls", rr.Boxes3D(centers=centres, half_sizes=sizes,
                                               colors=WHITE, fill_mode="solid"), static=True)
        if post_centres:
            log("world/maze/posts", rr.Boxes3D(centers=post_centres, half_sizes=post_sizes,
                                               colors=RED, fill_mode="solid"), static=True)
        if floor is not None:
            log("world/maze/floor", rr.Boxes3D(centers=[floor[0]], half_sizes=[floor[1]],
                                               colors=[30, 30, 30], fill_mode="solid"),
                static=True)
        body = model.geom("chassis_collision")
        log("world/mouse/body", rr.Boxes3D(centers=[body.pos], half_sizes=[body.size],
                                           colors=[40, 140, 60]), static=True)
        tof_names = list(self.sim.config.tof.sensors)
        log("mouse/tof", rr.SeriesLines(names=[f"{n} (mm)" for n in tof_names]), static=True)
        log("mouse/encoders", rr.SeriesLines(names=["left", "right"]), static=True)
        log("mouse/wheel_speed", rr.SeriesLines(names=["left", "right"]), static=True)
        for pid_name in ("wall", "encoder"):
            log(f"firmware/pid/{pid_name}", rr.SeriesLines(names=PID_TERMS), static=True)
        log("map/true_walls", rr.LineStrips2D(self._wall_segments(
            self.maze.horizontal, self.maze.vertical), colors=GREY, radii=0.002), static=True)
        c = self.cell
        goal = [[(x + 0.5) * c, (y + 0.5) * c] for x, y in self.maze.goals]
        log("map/goal", rr.Points2D(goal, radii=c * 0.3, colors=[[60, 160, 60, 90]]), static=True)

    def _wall_segments(self, horizontal, vertical, want=lambda v: bool(v)):
        c = self.cell
        segments = []
        for y, row in enumerate(horizontal):
            for x, wall in enumerate(row):
                if want(wall):
                    segments.append([[x * c, y * c], [(x + 1) * c, y * c]])
        for x, col in enumerate(vertical):
            for y, wall in enumerate(col):
                if want(wall):
                    segments.append([[x * c, y * c], [x * c, (y + 1) * c]])
        return segments

    # -- on change ---------------------------------------------------------------------

    def _log_changes(self, firmware) -> None:
        log = self.rec.log
        state = (firmware.state, firmware.sr_state)
        if state != self._state:
            self._state = state
            log("firmware/state", rr.TextLog(" ".join(s for s in state if s)))
        oled = firmware.oled_lines()
        if oled != self._oled:
            self._oled = oled
            log("firmware/oled", rr.TextDocument("\n".join(oled)))
        if firmware.phase != self._phase:
            self._phase = firmware.phase
            log("mission/phase", rr.TextLog(firmware.phase))
        walls = (len(firmware.walls.visited), firmware.leg_index, firmware.cell)
        if walls != self._walls:
            self._walls = walls
            self._log_belief(firmware)
        if firmware.planned_path != self._path:
            self._path = firmware.planned_path
            c = self.cell
            points = [[(x + 0.5) * c, (y + 0.5) * c] for x, y in self._path]
            log("map/planned_path", rr.LineStrips2D([points] if points else [], colors=GREEN,
                                                    radii=0.006))

    def _log_belief(self, firmware) -> None:
        horizontal, vertical = firmware.walls.snapshot()
        truth_h, truth_v = self.maze.horizontal, self.maze.vertical
        right, wrong = [], []
        for believed, truth, axis in ((horizontal, truth_h, "h"), (vertical, truth_v, "v")):
            for line, walls in enumerate(believed):
                for i, value in enumerate(walls):
                    if value is None:
                        continue
                    correct = value == truth[line][i]
                    if value or not correct:
                        seg = self._segment(axis, line, i)
                        (right if correct else wrong).append(seg)
        self.rec.log("map/believed_walls", rr.LineStrips2D(right, colors=WHITE, radii=0.004))
        self.rec.log("map/wrong_walls", rr.LineStrips2D(wrong, colors=RED, radii=0.008))
        flood = firmware.flood
        if flood is not None and flood is not self._flood:
            self._flood = flood
            c = self.cell
            cells = [(x, y) for x in range(len(flood)) for y in range(len(flood[0]))
                     if flood[x][y] < (1 << 20)]
            self.rec.log("map/flood", rr.Points2D(
                [[(x + 0.5) * c, (y + 0.5) * c] for x, y in cells],
                labels=[str(flood[x][y]) for x, y in cells], radii=c * 0.05,
                colors=[[80, 120, 230]], show_labels=True))

    def _segment(self, axis: str, line: int, i: int):
        c = self.cell
        if axis == "h":
            return [[i * c, line * c], [(i + 1) * c, line * c]]
        return [[line * c, i * c], [line * c, (i + 1) * c]]

    # -- live ----------------------------------------------------------------------------

    def _log_live(self, sim, firmware, readings) -> None:
        log = self.rec.log
        truth = sim.truth()
        data, model = sim.data, sim.model
        body = model.body("mouse").id
        pos = data.xpos[body]
        log("world/mouse", rr.Transform3D(translation=pos, quaternion=_quat_xyzw(data.xquat[body])))
        # The trail: the last 2 s live; the whole of it once, at the end.
        self._trail.append([float(pos[0]), float(pos[1]), 0.002])
        recent = self._trail[-round(2.0 / self.period_s):]
        log("world/trail/recent", rr.LineStrips3D([recent], colors=[250, 200, 40], radii=0.002))
        log("map/mouse", rr.Points2D([[pos[0], pos[1]]], radii=self.cell * 0.12,
                                     colors=[250, 200, 40]))
        strips, colors, values = [], [], []
        for name, mm in readings.tof_mm.items():
            site = model.site(f"tof_{name}").id
            origin = data.site_xpos[site]
            direction = data.site_xmat[site].reshape(3, 3)[:, 2]
            part = sim.config.tof.part(name)
            out_of_range = mm >= part.out_of_range_mm
            strips.append([origin, origin + direction * min(mm / 1000, part.max_range_m)])
            colors.append(GREY if out_of_range else [255, 90, 90])
            # an out-of-range code (8190 or 255 mm) would flatten the plot: a gap instead
            values.append(math.nan if out_of_range else mm)
        log("world/tof", rr.LineStrips3D(strips, colors=colors, radii=0.0015))
        log("mouse/tof", rr.Scalars(values))
        log("mouse/encoders", rr.Scalars(readings.encoders))
        log("mouse/wheel_speed", rr.Scalars(truth.wheel_speed))
        log("mouse/speed", rr.Scalars(truth.speed))
        for pid_name, pid in (("wall", firmware.wall_pid), ("encoder", firmware.enc_pid)):
            log(f"firmware/pid/{pid_name}", rr.Scalars(list(pid.terms().values())))

def read_back(path: str | Path) -> dict:
    """Entity paths, their archetypes and the last sim_time of a recording (for tests)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    schema = reader.store().schema()
    archetypes: dict[str, set[str]] = {}
    for column in schema.component_columns():
        archetypes.setdefault(column.entity_path, set()).add(column.archetype)
    last = 0.0
    for chunk in reader.stream().to_chunks():
        if TIMELINE in chunk.timeline_names:
            batch = chunk.to_record_batch()
            values = batch.column(TIMELINE).to_numpy(zero_copy_only=False)
            if len(values):
                last = max(last, float(np.max(values.astype("timedelta64[ns]").astype(np.int64)))
                           / 1e9)
    return {"archetypes": archetypes, "last_sim_time_s": last}
