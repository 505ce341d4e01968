"""Every run to a Rerun recording: what the mouse believed beside what was true.

Entity paths mirror the world:

- ``world/maze/walls``, ``world/maze/posts``, ``world/maze/floor`` (static boxes, to scale);
- ``world/mouse`` (ground-truth pose), ``world/mouse/body`` (a box),
  ``world/trail`` (the whole path, at the end);
- ``world/tof``: each ToF ray from its sensor, as long as its reading;
- ``mouse/tof`` (mm, one series per sensor; a gap where a part reads out of range),
  ``mouse/encoders`` (counts, left and right), ``mouse/wheel_speed`` (rad/s),
  ``mouse/speed`` (m/s, truth);
- ``firmware/pid/wall`` and ``firmware/pid/encoder``: the series error, p, i, d, output;
- ``firmware/state`` (text log of FSM changes, srTurning/srDriving included),
  ``firmware/turns`` (each turn decided while exploring and returning, with its
  cell), ``firmware/oled`` (the OLED lines);
- ``map/true_walls``, ``map/believed_walls`` (wrong walls in red),
  ``map/flood`` (flood values per cell), ``map/planned_path``, ``map/mouse``;
- ``mission/phase`` (text log), ``mission/report`` (the final run report).

Timeline ``sim_time`` (a duration) for live data; poses and plots at
``rate_hz``, buffered and sent as columns, states and walls at every change;
static data once. Everything of the firmware comes from its telemetry.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from controllers.hal import UNREACHABLE
from mousesim import output

TIMELINE = "sim_time"
FLUSH_SAMPLES = 100
"""Live samples buffered before they are sent as columns (2 s at 50 Hz)."""
PID_TERMS = ["error", "p", "i", "d", "output"]
GREY, WHITE, RED, GREEN = [90, 90, 90], [235, 235, 235], [230, 40, 40], [60, 200, 90]


def _layout(map_name: str, plots: list, logs: list) -> rrb.Blueprint:
    """3D maze and mouse over the top-down map; plots; text logs and documents."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="maze and mouse", origin="world"),
                rrb.Spatial2DView(name=map_name, origin="map"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(*plots),
            rrb.Vertical(*logs),
            column_shares=[3, 2, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE, play_state="following", state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def default_blueprint() -> rrb.Blueprint:
    """3D maze and mouse; top-down believed map; PID and speed plots; state log and OLED."""
    return _layout("believed walls and flood", [
        rrb.TimeSeriesView(name="wall-centering PID", origin="firmware/pid/wall"),
        rrb.TimeSeriesView(name="encoder PID", origin="firmware/pid/encoder"),
        rrb.TimeSeriesView(name="wheel speeds (rad/s)", origin="mouse/wheel_speed"),
        rrb.TimeSeriesView(name="ToF (mm)", origin="mouse/tof"),
        rrb.TimeSeriesView(name="encoders (counts)", origin="mouse/encoders"),
    ], [
        rrb.TextLogView(name="FSM state", origin="firmware/state"),
        rrb.TextLogView(name="turn decisions", origin="firmware/turns"),
        rrb.TextLogView(name="mission", origin="mission/phase"),
        rrb.TextDocumentView(name="OLED", origin="firmware/oled"),
        rrb.TextDocumentView(name="run report", origin="mission/report"),
    ])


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
        self._turns = 0
        self._trail: list[list[float]] = []
        self._samples: list[tuple] = []
        self._now = 0.0
        self._wall_segments_all = None
        self._wall_truth = None
        self._changes_key = None
        self._closed = False
        self._staged: output.Staged | None = None

    # -- the observer protocol ---------------------------------------------------

    def blueprint(self) -> rrb.Blueprint:
        """The default layout saved with the recording."""
        return default_blueprint()

    def start(self, sim, telemetry) -> None:
        blueprint = self.blueprint()
        if self.path is not None:
            # written beside the file and renamed onto it when complete
            self._staged = output.Staged(self.path)
            self.rec.save(self._staged.temp, default_blueprint=blueprint)
        if self.spawn:
            self.rec.spawn(default_blueprint=blueprint)
        self.sim = sim
        self.maze = sim.maze
        self.cell = sim.scale.cell
        self.rec.send_recording_name(f"{self.maze.name or 'maze'} {telemetry.strategy}")
        self._log_static(sim)
        self._now = sim.time_s
        self._log_changes(telemetry)
        self._sample(sim, telemetry, sim.readings())
        self._next_sample = sim.time_s + self.period_s

    def step(self, sim, telemetry, readings, command) -> None:
        t = sim.time_s
        self._now = t
        self._log_changes(telemetry)
        if t + 1e-9 < self._next_sample:
            return
        self._next_sample = t + self.period_s
        self._sample(sim, telemetry, readings)
        if len(self._samples) >= FLUSH_SAMPLES:
            self._flush_samples()

    def finish(self, report: dict) -> None:
        if self._closed:
            return
        self._flush_samples()
        self._time(report.get("sim_time_s") or 0.0)
        if self._trail:
            self.rec.log("world/trail", rr.LineStrips3D([self._trail], colors=[250, 200, 40],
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
        self._flush_samples()
        self._closed = True
        self.rec.flush()
        self.rec.disconnect()
        if self._staged is not None:
            self._staged.commit()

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
        self._mouse_body = model.body("mouse").id
        self._tof_sites = {n: model.site(f"tof_{n}").id for n in tof_names}
        self._tof_parts = {n: sim.config.tof.part(n) for n in tof_names}
        log("map/mouse", rr.Points2D.from_fields(radii=self.cell * 0.12, colors=[250, 200, 40]),
            static=True)
        log("world/tof", rr.LineStrips3D.from_fields(radii=0.0015), static=True)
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

    def _wall_segments(self, horizontal, vertical):
        """The segments of the walls present."""
        return [self._segment(axis, line, i)
                for axis, lines in (("h", horizontal), ("v", vertical))
                for line, walls in enumerate(lines) for i, wall in enumerate(walls) if wall]

    # -- on change ---------------------------------------------------------------------

    def _log_changes(self, t) -> None:
        """Log what changed in the telemetry: the snapshots inside it are the same
        objects until they change."""
        key = (t.state, t.sub_state, t.phase, t.oled, id(t.walls), id(t.visited), id(t.flood),
               t.cell, id(t.planned_path), len(t.turn_log))
        if key == self._changes_key:  # the common case: nothing changed this period
            return
        self._changes_key = key
        timed = False

        def log(path, archetype):
            nonlocal timed
            if not timed:  # the timeline is set only when something changed
                self._time(self._now)
                timed = True
            self.rec.log(path, archetype)

        state = (t.state, t.sub_state)
        if state != self._state:
            self._state = state
            log("firmware/state", rr.TextLog(" ".join(s for s in state if s)))
        if t.oled and t.oled != self._oled:
            self._oled = t.oled
            log("firmware/oled", rr.TextDocument("\n".join(t.oled)))
        if t.phase != self._phase:
            self._phase = t.phase
            log("mission/phase", rr.TextLog(t.phase))
        for cell, turn in t.turn_log[self._turns:]:
            log("firmware/turns", rr.TextLog(f"turn {turn} in cell ({cell[0]}, {cell[1]})"))
        self._turns = len(t.turn_log)
        walls = (id(t.walls), id(t.visited), id(t.flood), t.cell)
        if walls != self._walls:
            self._walls = walls
            self._time(self._now)
            timed = True
            self._log_belief(t)
        if t.planned_path != self._path:
            self._path = t.planned_path
            c = self.cell
            points = [[(x + 0.5) * c, (y + 0.5) * c] for x, y in self._path]
            log("map/planned_path", rr.LineStrips2D([points] if points else [], colors=GREEN,
                                                    radii=0.006))

    def _wall_table(self):
        """Every wall slot's segment and true state, in the order of the wall snapshot."""
        segments, truth = [], []
        for axis, lines in (("h", self.maze.horizontal), ("v", self.maze.vertical)):
            for line, walls in enumerate(lines):
                for i, wall in enumerate(walls):
                    segments.append(self._segment(axis, line, i))
                    truth.append(wall)
        return np.asarray(segments), np.asarray(truth, dtype=bool)

    def _log_belief(self, t) -> None:
        if self._wall_segments_all is None:
            self._wall_segments_all, self._wall_truth = self._wall_table()
        horizontal, vertical = t.walls
        believed = np.fromiter(
            (-1 if v is None else int(v) for rows in (horizontal, vertical) for r in rows
             for v in r), dtype=np.int8)
        known = believed >= 0
        correct = known & ((believed == 1) == self._wall_truth)
        right = self._wall_segments_all[correct & (believed == 1)]
        wrong = self._wall_segments_all[known & ~correct]
        self.rec.log("map/believed_walls", rr.LineStrips2D(right, colors=WHITE, radii=0.004))
        self.rec.log("map/wrong_walls", rr.LineStrips2D(wrong, colors=RED, radii=0.008))
        flood = t.flood
        if flood is not None and flood is not self._flood:
            self._flood = flood
            values = np.asarray(flood)
            xs, ys = np.nonzero(values < UNREACHABLE)
            c = self.cell
            self.rec.log("map/flood", rr.Points2D(
                np.column_stack(((xs + 0.5) * c, (ys + 0.5) * c)),
                labels=[str(v) for v in values[xs, ys]], radii=c * 0.05,
                colors=[[80, 120, 230]], show_labels=True))

    def _segment(self, axis: str, line: int, i: int):
        c = self.cell
        if axis == "h":
            return [[i * c, line * c], [(i + 1) * c, line * c]]
        return [[line * c, i * c], [line * c, (i + 1) * c]]

    # -- live ----------------------------------------------------------------------------

    def _sample(self, sim, telemetry, readings) -> None:
        """Buffer one sample of the live data; sent as columns every FLUSH_SAMPLES.

        The sample is built first and appended in one step, so that a Ctrl-C
        arriving half-way leaves no half-sample behind for the final flush."""
        truth = sim.truth()
        data = sim.data
        pos = data.xpos[self._mouse_body].copy()
        rays, colors, tof = [], [], []
        for name, mm in readings.tof_mm.items():
            site = self._tof_sites[name]
            origin = data.site_xpos[site].copy()
            direction = data.site_xmat[site].reshape(3, 3)[:, 2]
            part = self._tof_parts[name]
            out_of_range = mm >= part.out_of_range_mm
            rays.append([origin, origin + direction * min(mm / 1000, part.max_range_m)])
            colors.append(GREY + [255] if out_of_range else [255, 90, 90, 255])
            # an out-of-range code (8190 or 255 mm) would flatten the plot: a gap instead
            tof.append(math.nan if out_of_range else mm)
        sample = (sim.time_s, pos, _quat_xyzw(data.xquat[self._mouse_body]), rays, colors, tof,
                  readings.encoders, truth.wheel_speed, truth.speed,
                  telemetry.pid_wall, telemetry.pid_encoder)
        self._samples.append(sample)
        self._trail.append([float(pos[0]), float(pos[1]), 0.002])

    def _flush_samples(self) -> None:
        samples, self._samples = self._samples, []
        if not samples or self._closed:
            return
        (t, position, quaternion, rays, colors, tof, encoders, wheel_speed, speed, pid_wall,
         pid_encoder) = zip(*samples)
        n, k = len(samples), len(tof[0])
        times = [rr.TimeColumn(TIMELINE, duration=np.asarray(t))]
        send = self.rec.send_columns
        position = np.asarray(position)
        send("world/mouse", indexes=times, columns=rr.Transform3D.columns(
            translation=position, quaternion=np.asarray(quaternion)))
        send("map/mouse", indexes=times, columns=rr.Points2D.columns(positions=position[:, :2]))
        send("world/tof", indexes=times, columns=rr.LineStrips3D.columns(
            strips=np.asarray(rays).reshape(n * k, 2, 3),
            colors=np.asarray(colors, dtype=np.uint8).reshape(n * k, 4)).partition([k] * n))
        for values, entity in ((tof, "mouse/tof"), (encoders, "mouse/encoders"),
                               (wheel_speed, "mouse/wheel_speed"), (speed, "mouse/speed"),
                               (pid_wall, "firmware/pid/wall"),
                               (pid_encoder, "firmware/pid/encoder")):
            send(entity, indexes=times,
                 columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))

MMS_COLORS = {
    "k": [0, 0, 0], "b": [40, 80, 230], "a": [128, 128, 128], "c": [0, 200, 220],
    "g": [40, 180, 60], "o": [250, 150, 30], "r": [220, 40, 40], "w": [240, 240, 240],
    "y": [240, 220, 40], "B": [20, 30, 130], "C": [0, 110, 120], "A": [70, 70, 70],
    "G": [20, 100, 30], "R": [130, 20, 20], "Y": [150, 130, 10],
}
"""mms's cell colours by their letter, as RGB."""
TRANSLUCENT = 110
"""Alpha of the program's cell colours, so that the walls and the mouse show through."""


class MmsRecorder(Recorder):
    """The recording of an mms run: the physical run as for a mission, plus what mms's
    window shows (the program's walls, cell colours and texts as layers of the
    top-down map) and each protocol command with its response on the timeline:

    - ``map/program/walls``, ``map/program/colors``, ``map/program/text``;
    - ``mms/protocol`` (``command → response``), ``mms/stderr`` (the program's log).
    """

    def blueprint(self) -> rrb.Blueprint:
        return _layout("the program's maze, the mouse's walls", [
            rrb.TextLogView(name="protocol", origin="mms/protocol"),
            rrb.TextLogView(name="program log (stderr)", origin="mms/stderr"),
            rrb.TimeSeriesView(name="wall-centering PID", origin="firmware/pid/wall"),
            rrb.TimeSeriesView(name="ToF (mm)", origin="mouse/tof"),
        ], [
            rrb.TextLogView(name="FSM state", origin="firmware/state"),
            rrb.TextDocumentView(name="run report", origin="mission/report"),
        ])

    def protocol(self, command: str, response: str | None) -> None:
        if self._closed:
            return
        self._time(self._now)
        text = command if response is None else f"{command} \u2192 {response}"
        level = "WARN" if response == "crash" else "INFO"
        self.rec.log("mms/protocol", rr.TextLog(text, level=level))

    def program_log(self, line: str) -> None:
        if self._closed:
            return
        self._time(self._now)
        self.rec.log("mms/stderr", rr.TextLog(line))

    def program_map(self, drawing) -> None:
        """The program's walls, colours and texts, logged again at every change."""
        if self._closed:
            return
        self._time(self._now)
        c = self.cell
        ends = {0: ((0, 1), (1, 1)), 1: ((1, 0), (1, 1)), 2: ((0, 0), (1, 0)),
                3: ((0, 0), (0, 1))}
        segments = [[[(x + a) * c, (y + b) * c] for a, b in ends[d]]
                    for x, y, d in sorted(drawing.walls)]
        self.rec.log("map/program/walls", rr.LineStrips2D(segments, colors=[250, 120, 30],
                                                          radii=0.003))
        cells = sorted(drawing.colors)
        self.rec.log("map/program/colors", rr.Boxes2D(
            centers=[[(x + 0.5) * c, (y + 0.5) * c] for x, y in cells],
            half_sizes=[[0.45 * c, 0.45 * c]] * len(cells),
            colors=[MMS_COLORS[drawing.colors[cell]] + [TRANSLUCENT] for cell in cells],
            draw_order=-1.0))
        labelled = sorted(drawing.texts)
        self.rec.log("map/program/text", rr.Points2D(
            [[(x + 0.5) * c, (y + 0.5) * c] for x, y in labelled],
            labels=[drawing.texts[cell] for cell in labelled], radii=c * 0.02,
            colors=[[240, 240, 240]], show_labels=True))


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
