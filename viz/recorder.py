"""Every run to a Rerun recording: what the mouse believed beside what was true.

Entity paths mirror the world:

- ``world/maze/walls``, ``world/maze/posts`` (every lattice point's post),
  ``world/maze/floor`` (static boxes, to scale);
- ``world/mouse`` (ground-truth pose), ``world/mouse/body`` (a box),
  ``world/trail`` (the path driven, growing with time), ``world/touches``;
- ``world/tof``: each ToF ray from its sensor, as long as its reading;
- ``mouse/tof`` (mm, one series per sensor; a gap where a part reads out of range),
  ``mouse/encoders`` (counts), ``mouse/wheel_speed`` (rad/s), ``mouse/speed`` (m/s, truth);
- ``mouse/motors/pwm`` (the command, -255..255), ``mouse/motors/voltage`` (V across
  each motor), ``mouse/motors/current`` (A), ``mouse/battery`` (V under load);
- ``firmware/pid/wall`` and ``firmware/pid/encoder``: the series error, p, i, d, output;
- ``firmware/motor_gains``: each motor's speed per PWM against the pair's mean, as the
  firmware measured it and trims the duties for (left, right; 1 until measured);
- ``firmware/pose_error``: the firmware's pose less the true one, along the true
  heading and across it (mm, + ahead and + left) and in heading (degrees, + anticlockwise);
- ``firmware/state`` (text log of FSM changes, srTurning/srDriving included),
  ``firmware/turns`` (each turn decided while exploring and returning, with its
  cell), ``firmware/oled`` (the OLED lines);
- ``map/true_walls``, ``map/believed_walls`` (wrong walls in red), ``map/flood``,
  ``map/planned_path``, ``map/mouse`` (the truth) and ``map/believed_mouse`` (the
  firmware's pose), each a dot with an arrow along its heading, ``map/trail``,
  ``map/touches``, ``map/goal``; the map is drawn north up, as the maze files are;
- ``events/touches``: each touch of a wall or post, a warning on the timeline;
- ``speedrun/profile``: the speedrun's speed (m/s, up) against the distance driven
  (m, right) up to the goal, ``speedrun/cells`` marks each cell entered on the way,
  ``speedrun/grid`` its scale;
- ``mission/phase`` (text log), ``mission/report`` (the final run report).

Timeline ``sim_time`` (a duration) for live data; plots at ``rate_hz``, poses,
the trail and the rays at every SPATIAL_EVERY-th sample (and at the end), all
buffered and sent as columns with the states and walls that changed; static data
once. Everything of the firmware comes from its telemetry.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from controllers.hal import RACE, UNREACHABLE
from mousesim import output

TIMELINE = "sim_time"
APPLICATION_ID = "mousesim"
"""The recordings' application: a saved layout (.rbl) applies to the recordings of its own."""
FLUSH_SAMPLES = 250
"""Live samples buffered before they are sent as columns (5 s at 50 Hz), with the
changes since the last send."""
SPATIAL_EVERY = 2
"""The poses, the trail and the rays are drawn at every this many samples (25 Hz at the
default rate, smooth enough to watch), the plots at every sample: the recording's cost
is in its rows."""
LIVE_FLUSH_SAMPLES = 25
"""The same for a live viewer, which should not lag by seconds."""
PID_TERMS = ["error", "p", "i", "d", "output"]
GREY, WHITE, RED, GREEN = [90, 90, 90], [235, 235, 235], [230, 40, 40], [60, 200, 90]
LEFT, RIGHT = [70, 140, 255], [255, 140, 40]
"""The left and the right wheel, motor and sensor, in every plot."""
TRUTH, BELIEF = [250, 200, 40], [60, 220, 230]
"""Where the mouse is (yellow) and where the firmware believes it is (cyan)."""
SENSOR_COLORS = {"front": [120, 220, 120], "left": LEFT, "right": RIGHT,
                 "front_left": [150, 110, 255], "front_right": [255, 110, 170]}
NORTH_UP = rr.Transform3D(scale=[1.0, -1.0, 1.0])
"""A 2D view draws y down; the map and the speed profile are flipped to draw it up."""
POST_MARGIN_M = 0.0002
"""Posts drawn this much larger than the walls they join, so that they show on them."""
TOUCH_RADIUS_M = 0.006
MARKER_CELLS, ARROW_CELLS = 0.12, 0.35
"""The map's mouse markers: the dot's radius and the heading arrow's length, in cells."""
GRID_SPEED_MPS = 0.2
"""The speed profile's horizontal grid lines, every this many m/s."""
GRID_LABEL_OFFSET_M, GRID_LABEL_RISE_MPS = 0.15, 0.04
REPORT_ROUNDING_M = 5e-5
"""The run report gives distances to 0.1 mm: the goal's tick may lie this far past the
speedrun distance the profile is cut at."""
"""Their labels: this far right of the start, this much above their lines."""
MM_PER_M = 1000.0
SITE_Z_AXIS = [2, 5, 8]
"""A site's +z axis (a ToF sensor's beam) in its row-major rotation matrix."""
RAY_RANGED, RAY_OUT_OF_RANGE = [255, 90, 90, 255], GREY + [255]
TRAIL_HEIGHT_M = 0.002
"""The trail is drawn on the floor."""
UP_TO_CURSOR = rrb.VisibleTimeRanges(timeline=TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                     end=rrb.TimeRangeBoundary.cursor_relative())
"""A trail shows everything logged up to the time cursor, so that it grows as it plays."""


def north_up_view(name: str, *roots: str, trail: str | None = None) -> rrb.Spatial2DView:
    """A 2D view of ``roots`` (flipped north up by their NORTH_UP transform, which a
    view applies only to entities below its origin); ``trail`` accumulates."""
    return rrb.Spatial2DView(name=name, origin="/", contents=[f"/{r}/**" for r in roots],
                             overrides={f"/{trail}": UP_TO_CURSOR} if trail else None)


def _layout(map_name: str, plots: list, logs: list) -> rrb.Blueprint:
    """3D maze and mouse over the top-down map; plots; text logs and documents."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="the maze and the mouse", origin="world",
                                  overrides={"/world/trail": UP_TO_CURSOR}),
                north_up_view(map_name, "map", trail="map/trail"),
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
    """The 3D maze and the map; the questions a builder asks first, as plots; the logs."""
    return _layout("the map: what it believed (cyan) and where it was (yellow)", [
        rrb.TimeSeriesView(name="where did it think it was? error (mm, degrees)",
                           origin="firmware/pose_error"),
        rrb.Tabs(
            rrb.TimeSeriesView(name="motors: PWM", origin="mouse/motors/pwm"),
            rrb.TimeSeriesView(name="motors: volts", origin="mouse/motors/voltage"),
            rrb.TimeSeriesView(name="motors: amps", origin="mouse/motors/current"),
            rrb.TimeSeriesView(name="battery (V)", origin="mouse/battery"),
        ),
        rrb.Tabs(
            rrb.TimeSeriesView(name="wall-centering PID", origin="firmware/pid/wall"),
            rrb.TimeSeriesView(name="encoder PID", origin="firmware/pid/encoder"),
            rrb.TimeSeriesView(name="motor balance (speed per PWM / mean)",
                               origin="firmware/motor_gains"),
        ),
        rrb.Tabs(
            rrb.TimeSeriesView(name="ToF (mm)", origin="mouse/tof"),
            rrb.TimeSeriesView(name="wheel speeds (rad/s)", origin="mouse/wheel_speed"),
            rrb.TimeSeriesView(name="speed (m/s)", origin="mouse/speed"),
            rrb.TimeSeriesView(name="encoders (counts)", origin="mouse/encoders"),
        ),
        north_up_view("speedrun: speed (m/s) against distance (m)", "speedrun"),
    ], [
        rrb.TextLogView(name="FSM state", origin="firmware/state"),
        rrb.TextLogView(name="touches", origin="events/touches"),
        rrb.TextLogView(name="turn decisions", origin="firmware/turns"),
        rrb.TextLogView(name="mission", origin="mission/phase"),
        rrb.TextDocumentView(name="OLED", origin="firmware/oled"),
        rrb.TextDocumentView(name="run report", origin="mission/report"),
    ])


def _quat_xyzw(wxyz) -> list[float]:
    """MuJoCo quaternions are w, x, y, z; Rerun's x, y, z, w."""
    w, x, y, z = wxyz
    return [x, y, z, w]


class Changes:
    """What changed in the telemetry since the last send, by entity, each change with its
    time: sent as columns in one call per entity, which costs far less than a call per
    change."""

    def __init__(self):
        self._texts: dict[str, list[tuple[float, str]]] = {}
        self._documents: dict[str, list[tuple[float, str]]] = {}
        self._strips: dict[str, list[tuple[float, object]]] = {}
        self._flood: list[tuple[float, np.ndarray, np.ndarray]] = []

    def text(self, entity: str, t: float, text: str) -> None:
        self._texts.setdefault(entity, []).append((t, text))

    def document(self, entity: str, t: float, text: str) -> None:
        self._documents.setdefault(entity, []).append((t, text))

    def strips(self, entity: str, t: float, strips) -> None:
        self._strips.setdefault(entity, []).append((t, strips))

    def flood(self, t: float, positions: np.ndarray, labels: np.ndarray) -> None:
        self._flood.append((t, positions, labels))

    def send(self, rec: rr.RecordingStream) -> None:
        def times(rows):
            return [rr.TimeColumn(TIMELINE, duration=np.asarray([row[0] for row in rows]))]

        for entity, rows in self._texts.items():
            rec.send_columns(entity, indexes=times(rows),
                             columns=rr.TextLog.columns(text=[text for _, text in rows]))
        for entity, rows in self._documents.items():
            rec.send_columns(entity, indexes=times(rows),
                             columns=rr.TextDocument.columns(text=[text for _, text in rows]))
        for entity, rows in self._strips.items():
            batches = [batch for _, batch in rows]
            if all(isinstance(b, np.ndarray) and b.shape[1:] == (2, 2) for b in batches):
                strips = np.concatenate(batches)  # segments: Rerun's one-array fast path
            else:
                strips = [strip for batch in batches for strip in batch]
            rec.send_columns(entity, indexes=times(rows), columns=rr.LineStrips2D.columns(
                strips=strips).partition([len(batch) for _, batch in rows]))
        if self._flood:
            rows = self._flood
            rec.send_columns("map/flood", indexes=times(rows), columns=rr.Points2D.columns(
                positions=np.concatenate([positions for _, positions, _ in rows]),
                labels=np.concatenate([labels for _, _, labels in rows])).partition(
                    [len(positions) for _, positions, _ in rows]))
        self.__init__()


class Recorder:
    """A run observer (see ``mousesim.runner.Observer``) that writes a .rrd file.

    ``path`` is the .rrd file; ``spawn`` streams to a live viewer as well.
    """

    def __init__(self, path: str | Path | None = None, *, spawn: bool = False,
                 rate_hz: float = 50.0, application_id: str = APPLICATION_ID):
        if rate_hz <= 0:
            raise ValueError(f"rate_hz must be positive, not {rate_hz}")
        self.path = None if path is None else Path(path)
        self.spawn = spawn
        self.period_s = 1.0 / rate_hz
        self._flush_samples_every = LIVE_FLUSH_SAMPLES if spawn else FLUSH_SAMPLES
        self.rec = rr.RecordingStream(application_id)
        self._next_sample = 0.0
        self._state = None
        self._oled = None
        self._phase = None
        self._walls = None
        self._flood = None
        self._path = None
        self._turns = 0
        self._touches = 0
        self._last_position = None
        self._latest = None
        self._samples_taken = 0
        """The last period's telemetry, readings and command."""
        self._samples: list[tuple] = []
        self._now = 0.0
        self._wall_segments_all = None
        self._wall_truth = None
        self._believed = None
        """The believed walls last logged: -1 unknown, 0 open, 1 wall, per wall slot."""
        self._changes_key = None
        self._changes = Changes()
        self._closed = False
        self._staged: output.Staged | None = None
        self._profile: list[tuple[float, float]] = []
        """The speedrun's (distance m, speed m/s) samples so far."""
        self._profile_cells: list[tuple[float, tuple[int, int]]] = []
        self._profile_start_m: float | None = None
        self._profile_cell = None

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
        self._sample(sim, telemetry, sim.readings(), sim.command)
        self._next_sample = sim.time_s + self.period_s

    def step(self, sim, telemetry, readings, command) -> None:
        t = sim.time_s
        self._now = t
        self._latest = (telemetry, readings, command)
        self._log_changes(telemetry)
        if telemetry.phase == RACE:
            self._track_profile_cell(sim)
        if len(sim.touch_log) > self._touches:
            self._log_touches(sim.touch_log)
        if t + 1e-9 < self._next_sample:
            return
        self._next_sample = t + self.period_s
        self._sample(sim, telemetry, readings, command)
        if len(self._samples) >= self._flush_samples_every:
            self._flush_samples()

    def finish(self, report: dict) -> None:
        if self._closed:
            return
        if self._latest is not None and self._next_sample - self.period_s < self._now - 1e-9:
            self._sample(self.sim, *self._latest, last=True)  # the end, whatever the rate
        self._flush_samples()
        self._time(report.get("sim_time_s") or 0.0)
        if "speedrun" in report:  # a mission's (an mms run has none)
            self._log_profile(report["speedrun"]["distance_m"])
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
        centres, sizes, posts = [], [], {}
        floor = None
        for g in range(model.ngeom):
            name = model.geom(g).name
            if name.startswith("wall_"):
                centres.append(model.geom_pos[g])
                sizes.append(model.geom_size[g])
            elif name.startswith("post_"):
                posts[name] = (model.geom_pos[g], model.geom_size[g])
            elif name == "floor":
                floor = (model.geom_pos[g], model.geom_size[g])
        log = self.rec.log
        log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        if centres:
            log("world/maze/walls", rr.Boxes3D(centers=centres, half_sizes=sizes,
                                               colors=WHITE, fill_mode="solid"), static=True)
        post_centres, post_sizes = self._posts(posts)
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
        parts = [sim.config.tof.part(n) for n in tof_names]
        self._tof_names = tof_names
        self._tof_site_ids = np.array([model.site(f"tof_{n}").id for n in tof_names])
        self._tof_out_of_range_mm = np.array([part.out_of_range_mm for part in parts])
        self._tof_max_range_m = np.array([part.max_range_m for part in parts])
        c = self.cell
        for entity, color in (("map/mouse", TRUTH), ("map/believed_mouse", BELIEF)):
            log(entity, rr.Points2D.from_fields(radii=c * MARKER_CELLS, colors=color),
                static=True)
            log(entity, rr.Arrows2D.from_fields(radii=c * MARKER_CELLS / 4, colors=color),
                static=True)
        log("world/trail", rr.LineStrips3D.from_fields(colors=TRUTH, radii=0.0015), static=True)
        log("map/trail", rr.LineStrips2D.from_fields(colors=TRUTH, radii=c * 0.01), static=True)
        log("world/tof", rr.LineStrips3D.from_fields(radii=0.0015), static=True)
        log("mouse/tof", rr.SeriesLines(names=[f"{n} (mm)" for n in tof_names],
                                        colors=[SENSOR_COLORS.get(n, GREY) for n in tof_names]),
            static=True)
        for entity, unit in (("mouse/encoders", "counts"), ("mouse/wheel_speed", "rad/s"),
                             ("mouse/motors/pwm", "PWM"), ("mouse/motors/voltage", "V"),
                             ("mouse/motors/current", "A")):
            log(entity, rr.SeriesLines(names=[f"left ({unit})", f"right ({unit})"],
                                       colors=[LEFT, RIGHT]), static=True)
        log("mouse/battery", rr.SeriesLines(names="battery (V)", colors=[GREEN]), static=True)
        log("mouse/speed", rr.SeriesLines(names="speed (m/s)", colors=[TRUTH]), static=True)
        log("firmware/pose_error", rr.SeriesLines(
            names=["along-track (mm, + ahead)", "cross-track (mm, + left)",
                   "heading (degrees, + anticlockwise)"],
            colors=[[230, 90, 90], [90, 200, 120], [160, 130, 255]]), static=True)
        for pid_name in ("wall", "encoder"):
            log(f"firmware/pid/{pid_name}", rr.SeriesLines(names=PID_TERMS), static=True)
        log("firmware/motor_gains", rr.SeriesLines(names=["left", "right"], colors=[LEFT, RIGHT]),
            static=True)
        for root in ("map", "speedrun"):
            log(root, NORTH_UP, static=True)
        log("speedrun/profile", rr.LineStrips2D.from_fields(colors=TRUTH, radii=0.004),
            static=True)
        for entity, color, radius in (("map/believed_walls", WHITE, 0.004),
                                      ("map/wrong_walls", RED, 0.008),
                                      ("map/planned_path", GREEN, 0.006)):
            log(entity, rr.LineStrips2D.from_fields(colors=color, radii=radius), static=True)
        log("map/flood", rr.Points2D.from_fields(radii=c * 0.05, colors=[[80, 120, 230]],
                                                 show_labels=True), static=True)
        log("map/true_walls", rr.LineStrips2D(self._wall_segments(
            self.maze.horizontal, self.maze.vertical), colors=GREY, radii=0.002), static=True)
        goal = [[(x + 0.5) * c, (y + 0.5) * c] for x, y in self.maze.goals]
        log("map/goal", rr.Points2D(goal, radii=c * 0.3, colors=[[60, 160, 60, 90]]), static=True)

    def _posts(self, built: dict) -> tuple[list, list]:
        """Every lattice point's post: as built where it is a geom of its own, else (in
        a wall box that runs through it) at its lattice point, a little larger than the
        wall."""
        c, t = self.cell, self.sim.scale.wall_thickness
        h = self.sim.scale.wall_height
        half = [t / 2 + POST_MARGIN_M] * 2 + [h / 2 + POST_MARGIN_M]
        centres, sizes = [], []
        for px in range(self.maze.width + 1):
            for py in range(self.maze.height + 1):
                post = built.get(f"post_{px}_{py}")
                centres.append(post[0] if post else [px * c, py * c, h / 2])
                sizes.append(post[1] if post else half)
        return centres, sizes
    def _wall_segments(self, horizontal, vertical):
        """The segments of the walls present."""
        return [self._segment(axis, line, i)
                for axis, lines in (("h", horizontal), ("v", vertical))
                for line, walls in enumerate(lines) for i, wall in enumerate(walls) if wall]

    # -- on change ---------------------------------------------------------------------

    def _log_changes(self, t) -> None:
        """Buffer what changed in the telemetry (sent as columns with the samples): the
        snapshots inside it are the same objects until they change."""
        key = (t.state, t.sub_state, t.phase, t.oled, id(t.walls), id(t.visited), id(t.flood),
               id(t.planned_path), len(t.turn_log))
        if key == self._changes_key:  # the common case: nothing changed this period
            return
        self._changes_key = key
        now, changes = self._now, self._changes
        state = (t.state, t.sub_state)
        if state != self._state:
            self._state = state
            changes.text("firmware/state", now, " ".join(s for s in state if s))
        if t.oled and t.oled != self._oled:
            self._oled = t.oled
            changes.document("firmware/oled", now, "\n".join(t.oled))
        if t.phase != self._phase:
            self._phase = t.phase
            changes.text("mission/phase", now, t.phase)
        for cell, turn in t.turn_log[self._turns:]:
            changes.text("firmware/turns", now, f"turn {turn} in cell ({cell[0]}, {cell[1]})")
        self._turns = len(t.turn_log)
        walls = (id(t.walls), id(t.visited), id(t.flood))
        if walls != self._walls:
            self._walls = walls
            self._log_belief(t)
        if t.planned_path != self._path:
            self._path = t.planned_path
            c = self.cell
            points = [[(x + 0.5) * c, (y + 0.5) * c] for x, y in self._path]
            changes.strips("map/planned_path", now, [points] if points else [])

    def _wall_table(self):
        """Every wall slot's segment and true state, in the order of the wall snapshot."""
        segments, truth = [], []
        for axis, lines in (("h", self.maze.horizontal), ("v", self.maze.vertical)):
            for line, walls in enumerate(lines):
                for i, wall in enumerate(walls):
                    segments.append(self._segment(axis, line, i))
                    truth.append(wall)
        # float32: what Rerun stores, converted in one step
        return np.asarray(segments, dtype=np.float32), np.asarray(truth, dtype=bool)

    def _log_belief(self, t) -> None:
        if self._wall_segments_all is None:
            self._wall_segments_all, self._wall_truth = self._wall_table()
        horizontal, vertical = t.walls
        believed = np.fromiter(
            (-1 if v is None else int(v) for rows in (horizontal, vertical) for r in rows
             for v in r), dtype=np.int8)
        if self._believed is None or not np.array_equal(believed, self._believed):
            self._believed = believed  # a new cell's walls, or a wall corrected
            known = believed >= 0
            correct = known & ((believed == 1) == self._wall_truth)
            now = self._now
            self._changes.strips("map/believed_walls", now,
                                 self._wall_segments_all[correct & (believed == 1)])
            self._changes.strips("map/wrong_walls", now,
                                 self._wall_segments_all[known & ~correct])
        flood = t.flood
        if flood is not None and flood is not self._flood:
            self._flood = flood
            values = np.asarray(flood)
            xs, ys = np.nonzero(values < UNREACHABLE)
            c = self.cell
            self._changes.flood(self._now, np.column_stack(((xs + 0.5) * c, (ys + 0.5) * c)),
                                values[xs, ys].astype(str))

    def _segment(self, axis: str, line: int, i: int):
        c = self.cell
        if axis == "h":
            return [[i * c, line * c], [(i + 1) * c, line * c]]
        return [[line * c, i * c], [line * c, (i + 1) * c]]

    # -- live ----------------------------------------------------------------------------

    def _sample(self, sim, telemetry, readings, command, last: bool = False) -> None:
        """Buffer one sample of the live data, as read (the arithmetic is done on the
        columns); sent every FLUSH_SAMPLES.

        The sample is built first and appended in one step, so that a Ctrl-C
        arriving half-way leaves no half-sample behind for the final flush."""
        truth = sim.truth()
        data = sim.data
        pos = (truth.x, truth.y, data.xpos[self._mouse_body][2])  # x, y as of this period
        tof = readings.tof_mm
        spatial = last or self._samples_taken % SPATIAL_EVERY == 0
        self._samples_taken += 1
        sample = (sim.time_s, spatial, pos, _quat_xyzw(data.xquat[self._mouse_body]), truth.yaw,
                  telemetry.pose, data.site_xpos[self._tof_site_ids],
                  data.site_xmat[self._tof_site_ids][:, SITE_Z_AXIS],
                  [tof[name] for name in self._tof_names], readings.encoders,
                  truth.wheel_speed, truth.speed, (command.pwm_left, command.pwm_right),
                  sim.motor_volts, sim.motor_currents, sim.supply_v, telemetry.pid_wall,
                  telemetry.pid_encoder, telemetry.motor_gains)
        self._samples.append(sample)
        if telemetry.phase == RACE:
            self._sample_profile(sim, truth.speed)

    def _sample_profile(self, sim, speed: float) -> None:
        """The speedrun's speed against the distance driven since it began."""
        self._profile.append((self._speedrun_m(sim), speed))

    def _speedrun_m(self, sim) -> float:
        if self._profile_start_m is None:
            self._profile_start_m = sim.distance_m
        return sim.distance_m - self._profile_start_m

    def _track_profile_cell(self, sim) -> None:
        """Every period of the speedrun: the distance at which each cell is entered."""
        if self._profile_start_m is None:  # the period it starts in: the profile's start
            self._profile.append((self._speedrun_m(sim), sim.truth().speed))
        cell = sim.cell_at(*sim.position())
        if cell != self._profile_cell:
            self._profile_cell = cell
            self._profile_cells.append((self._speedrun_m(sim), cell))

    def _flush_samples(self) -> None:
        if self._closed:
            return
        self._changes.send(self.rec)
        samples, self._samples = self._samples, []
        if not samples:
            return
        (t, spatial, position, quaternion, yaw, believed, tof_origin, tof_direction, tof_mm,
         encoders, wheel_speed, speed, pwm, volts, amps, battery, pid_wall,
         pid_encoder, motor_gains) = zip(*samples)
        n, k = len(samples), len(self._tof_names)
        times = [rr.TimeColumn(TIMELINE, duration=np.asarray(t))]
        send = self.rec.send_columns
        position, believed, yaw = np.asarray(position), np.asarray(believed), np.asarray(yaw)
        # each ToF ray from its sensor as long as its reading; an out-of-range code
        # (8190 or 255 mm) would flatten the plot: a gap there instead
        tof_mm = np.asarray(tof_mm, dtype=float)
        out_of_range = tof_mm >= self._tof_out_of_range_mm
        length = np.minimum(tof_mm / MM_PER_M, self._tof_max_range_m)[:, :, None]
        origin = np.asarray(tof_origin)
        rays = np.stack((origin, origin + np.asarray(tof_direction) * length), axis=2)
        ray_colors = np.where(out_of_range[:, :, None], RAY_OUT_OF_RANGE, RAY_RANGED)
        tof = np.where(out_of_range, np.nan, tof_mm)
        # the believed pose less the true one, in the frame of the true heading
        dx, dy = believed[:, 0] - position[:, 0], believed[:, 1] - position[:, 1]
        cos, sin = np.cos(yaw), np.sin(yaw)
        error = np.column_stack(((dx * cos + dy * sin) * MM_PER_M,
                                 (dy * cos - dx * sin) * MM_PER_M,
                                 np.degrees(np.remainder(believed[:, 2] - yaw + math.pi,
                                                         2 * math.pi) - math.pi)))
        # the poses and rays at the spatial rate
        drawn = np.asarray(spatial)
        plots, times = times, [rr.TimeColumn(TIMELINE, duration=np.asarray(t)[drawn])]
        position, believed, yaw = position[drawn], believed[drawn], yaw[drawn]
        rays, ray_colors, n = rays[drawn], ray_colors[drawn], int(drawn.sum())
        send("world/mouse", indexes=times, columns=rr.Transform3D.columns(
            translation=position, quaternion=np.asarray(quaternion)[drawn]))
        arrow = ARROW_CELLS * self.cell
        for entity, xy, heading in (("map/mouse", position[:, :2], yaw),
                                    ("map/believed_mouse", believed[:, :2], believed[:, 2])):
            vectors = arrow * np.column_stack((np.cos(heading), np.sin(heading)))
            send(entity, indexes=times, columns=[
                *rr.Points2D.columns(positions=xy),
                *rr.Arrows2D.columns(origins=xy, vectors=vectors)])
        ends = position.copy()
        ends[:, 2] = TRAIL_HEIGHT_M
        starts = np.vstack((ends[:1] if self._last_position is None else self._last_position,
                            ends[:-1]))
        self._last_position = ends[-1:]
        trail = np.stack((starts, ends), axis=1)  # a segment from each sample to the next
        send("world/trail", indexes=times, columns=rr.LineStrips3D.columns(strips=trail))
        send("map/trail", indexes=times, columns=rr.LineStrips2D.columns(strips=trail[:, :, :2]))
        send("world/tof", indexes=times, columns=rr.LineStrips3D.columns(
            strips=rays.reshape(n * k, 2, 3),
            colors=ray_colors.astype(np.uint8).reshape(n * k, 4)).partition([k] * n))
        for values, entity in ((tof, "mouse/tof"), (encoders, "mouse/encoders"),
                               (wheel_speed, "mouse/wheel_speed"), (speed, "mouse/speed"),
                               (pwm, "mouse/motors/pwm"), (volts, "mouse/motors/voltage"),
                               (amps, "mouse/motors/current"), (battery, "mouse/battery"),
                               (error, "firmware/pose_error"),
                               (pid_wall, "firmware/pid/wall"),
                               (pid_encoder, "firmware/pid/encoder"),
                               (motor_gains, "firmware/motor_gains")):
            send(entity, indexes=plots,
                 columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))
        if self._profile:
            self._log_profile()

    def _log_touches(self, touch_log) -> None:
        """Each new touch as a warning on the timeline, and every touch so far as markers
        on the map and in 3D."""
        for number, (t, x, y) in enumerate(touch_log[self._touches:], self._touches + 1):
            self._time(t)
            cell = self.sim.cell_at(x, y)
            self.rec.log("events/touches", rr.TextLog(
                f"touch {number} at x {x * MM_PER_M:.0f} mm, y {y * MM_PER_M:.0f} mm, "
                f"cell ({cell[0]}, {cell[1]})", level="WARN"))
        self._touches = len(touch_log)
        xy = [[x, y] for _, x, y in touch_log]
        self.rec.log("map/touches", rr.Points2D(xy, radii=TOUCH_RADIUS_M, colors=RED))
        self.rec.log("world/touches", rr.Points3D([[x, y, 0.01] for x, y in xy],
                                                  radii=TOUCH_RADIUS_M, colors=RED))

    def _log_profile(self, goal_m: float | None = None) -> None:
        """The speedrun's profile so far; at the end (``goal_m`` given) up to the goal,
        the last point put there exactly."""
        points = self._profile
        if goal_m is not None:
            kept = [p for p in points if p[0] < goal_m]
            after = next((p for p in points if p[0] >= goal_m), None)
            if after is not None and kept:  # the speed at the goal, between its samples
                (d0, v0), (d1, v1) = kept[-1], after
                share = (goal_m - d0) / (d1 - d0) if d1 > d0 else 1.0
                kept.append((goal_m, v0 + share * (v1 - v0)))
            points = kept
        if not points:
            return
        self.rec.log("speedrun/profile", rr.LineStrips2D([points]))
        top = max(GRID_SPEED_MPS, max(v for _, v in points))
        end = points[-1][0]
        cells = [(d, cell) for d, cell in self._profile_cells if d <= end + REPORT_ROUNDING_M]
        self.rec.log("speedrun/cells", rr.LineStrips2D(
            [[[d, 0.0], [d, top]] for d, _ in cells], colors=[[120, 120, 120]], radii=0.001,
            labels=[f"({x}, {y})" for _, (x, y) in cells], show_labels=False))
        levels = np.arange(0.0, top + GRID_SPEED_MPS, GRID_SPEED_MPS)
        self.rec.log("speedrun/grid", rr.LineStrips2D(
            [[[0.0, v], [end, v]] for v in levels], colors=[[70, 70, 70]], radii=0.001))
        # each label just above its line, inside the plot's left edge (the view's bounds
        # are the data's: a label centred on the edge would be cut in half)
        self.rec.log("speedrun/grid/labels", rr.Points2D(
            [[GRID_LABEL_OFFSET_M, v + GRID_LABEL_RISE_MPS] for v in levels], radii=0.001,
            colors=[[150, 150, 150]], labels=[f"{v:.1f} m/s" for v in levels],
            show_labels=True))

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
