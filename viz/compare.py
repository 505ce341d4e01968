"""Two recordings in one: each run under its own label, their plots overlaid on one
timeline, their maps side by side, their speed profiles on one plot.

``python -m mousesim compare A.rrd B.rrd -o both.rrd`` (see ``mousesim.cli``). Every
entity of run A is kept under ``/A/...`` (its label), of run B under ``/B/...``;
the series of B are drawn in lighter colours and every series is named with its
run's label, so that an overlaid plot tells the two apart.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from mousesim import output
from mousesim.errors import InputError

from .recorder import TIMELINE, north_up_view

SECOND_RUN_SPEED_PROFILE = [230, 80, 230]
"""The second run's speed profile (the first keeps the recorder's yellow)."""
LIGHTER = 0.45
"""How far the second run's series colours are moved towards white."""
OVERLAID = [
    ("speed (m/s)", "mouse/speed"),
    ("where did it think it was? error (mm, degrees)", "firmware/pose_error"),
    ("motors: PWM", "mouse/motors/pwm"),
    ("ToF (mm)", "mouse/tof"),
]
"""The plots overlaid for both runs: (title, entity in each run)."""
REPORT_ROWS = [
    ("success", lambda r: "yes" if r["success"] else f"no: {r['failure']}"),
    ("explore (s)", lambda r: r["explore"]["sim_time_s"]),
    ("explore (cell moves)", lambda r: r["explore"]["steps"]),
    ("speedrun (s)", lambda r: r["speedrun"]["sim_time_s"]),
    ("speedrun (m)", lambda r: r["speedrun"].get("distance_m")),
    ("top speed (m/s)", lambda r: r["speedrun"]["max_speed_mps"]),
    ("touches", lambda r: r["touches"]),
    ("wall errors", lambda r: r["wall_map_errors"]),
]


def labels_for(paths: list[Path], labels: list[str] | None) -> list[str]:
    """The runs' labels: as given, else the files' names (A and B when they clash), each
    made a single entity-path part."""
    names = labels or [p.stem for p in paths]
    names = [re.sub(r"[^A-Za-z0-9_-]+", "_", n).strip("_") or "run" for n in names]
    if len(set(names)) < len(names):
        names = ["A", "B"]
    return names


def _read(path: Path):
    """The recording's chunks, or an InputError naming the file."""
    from rerun.chunk import RrdReader

    if not path.is_file():
        raise InputError(path, None, "no such recording")
    try:
        return list(RrdReader(str(path)).stream().to_chunks())
    except Exception as error:  # the reader's errors are Rust's: any one means unreadable
        raise InputError(path, None, f"not a Rerun recording: {error}") from None


def _report(chunks, label: str) -> dict | None:
    """The run report the recording ends with (its ``mission/report`` document)."""
    for chunk in chunks:
        if chunk.entity_path != f"/{label}/mission/report":
            continue
        batch = chunk.to_record_batch()
        column = next(c for c in batch.schema.names if c.endswith("TextDocument:text"))
        for texts in batch.column(column).to_pylist():
            text = texts[0]
            return json.loads(text.split("```json\n", 1)[1].rsplit("```", 1)[0])
    return None


def _restyled_series(chunks, label: str, lighter: float):
    """Each static SeriesLines of the run again, its names headed by the run's label and
    its colours moved ``lighter`` towards white; logged after the run's own, it wins."""
    for chunk in chunks:
        if not chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        names = next((c for c in batch.schema.names if c.endswith("SeriesLines:names")), None)
        if names is None:
            continue
        colors = next((c for c in batch.schema.names if c.endswith("SeriesLines:colors")), None)
        row_names = batch.column(names).to_pylist()[-1]
        restyled = {"names": [f"{label}: {n}" for n in row_names]}
        if colors is not None:
            restyled["colors"] = [_lighten(c, lighter)
                                  for c in batch.column(colors).to_pylist()[-1]]
        yield chunk.entity_path, rr.SeriesLines(**restyled)


def _lighten(rgba: int, share: float) -> list[int]:
    """A packed 0xRRGGBBAA colour moved ``share`` of the way towards white, as RGB."""
    channels = [(rgba >> shift) & 0xFF for shift in (24, 16, 8)]
    return [round(c + share * (255 - c)) for c in channels]


def blueprint(first: str, second: str) -> rrb.Blueprint:
    """The two maps side by side; the plots and the speed profiles overlaid; the reports."""
    runs = (first, second)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*[north_up_view(f"{run}: the map", f"{run}/map", trail=f"{run}/map/trail")
                           for run in runs]),
            rrb.Vertical(
                *[rrb.TimeSeriesView(name=title, origin="/",
                                     contents=[f"/{run}/{entity}" for run in runs])
                  for title, entity in OVERLAID],
                north_up_view("speedrun: speed (m/s) against distance (m)",
                              *[f"{run}/speedrun" for run in runs]),
            ),
            rrb.Vertical(*[rrb.TextDocumentView(name=f"{run}: run report",
                                                origin=f"/{run}/mission/report")
                           for run in runs]),
            column_shares=[2, 3, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def compare(paths: list[Path], out: Path | None, *, labels: list[str] | None = None,
            spawn: bool = False) -> tuple[list[str], list[dict | None]]:
    """Write (to ``out``) or show (``spawn``) the two recordings as one; return the
    runs' labels and their reports (None for a recording that has none)."""
    names = labels_for(paths, labels)
    runs = [[chunk.with_entity_path(f"/{name}{chunk.entity_path}") for chunk in _read(path)]
            for name, path in zip(names, paths)]
    rec = rr.RecordingStream("mousesim-compare")
    layout = blueprint(*names)
    staged = None
    if out is not None:
        staged = output.Staged(out)
        rec.save(staged.temp, default_blueprint=layout)
    if spawn:
        rec.spawn(default_blueprint=layout)
    try:
        rec.send_recording_name(" vs ".join(names))
        for index, (name, chunks) in enumerate(zip(names, runs)):
            rec.send_chunks(chunks)
            for entity, series in _restyled_series(chunks, name, LIGHTER * index):
                rec.log(entity, series, static=True)
        rec.log(f"/{names[1]}/speedrun/profile",
                rr.LineStrips2D.from_fields(colors=SECOND_RUN_SPEED_PROFILE), static=True)
        rec.flush()
        rec.disconnect()
    except BaseException:
        if staged is not None:
            staged.discard()
        raise
    if staged is not None:
        staged.commit()
    return names, [_report(chunks, name) for name, chunks in zip(names, runs)]


def format_reports(names: list[str], reports: list[dict | None]) -> str:
    """The two runs' reports side by side, a row per figure."""
    rows = [("", *names)]
    for title, value in REPORT_ROWS:
        rows.append((title, *("-" if r is None else _cell(value, r) for r in reports)))
    widths = [max(len(str(row[i])) for row in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(f"{str(cell):>{w}}" for cell, w in zip(row, widths))
                     for row in rows)


def _cell(value, report: dict) -> str:
    try:
        result = value(report)
    except (KeyError, TypeError):  # an mms run's report has no speedrun
        return "-"
    return "-" if result is None else str(result)
