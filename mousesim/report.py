"""The run report's summary table, for people."""

from __future__ import annotations


def _fmt(value, unit: str = "", digits: int = 1) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}{unit}"
    return f"{value}{unit}"


def format_summary(report: dict, world: str | None = None) -> str:
    """A few aligned lines: outcome, exploration, speedrun, quality, cost; ``world``:
    the named world the config started from, if it is known."""
    explore, speedrun = report["explore"], report["speedrun"]
    outcome = "SUCCESS" if report["success"] else f"FAILED: {report['failure']}"
    w, h = report["size"]
    rows = [
        ("maze", f"{report['maze'] or '(unnamed)'} ({w}x{h}), strategy {report['strategy']}, "
                 f"seed {report['seed']}" + (f", world {world}" if world else "")),
        ("outcome", outcome),
        ("explore", "skipped: the walls remembered ([run] speedrun_only)"
                    if report.get("speedrun_only") else
                    f"{_fmt(explore['sim_time_s'], ' s')}, {explore['steps']} cell moves, "
                    f"{explore['cells_visited']} cells, {_fmt(explore['distance_m'], ' m', 2)}"),
        ("speedrun", f"{_fmt(speedrun['sim_time_s'], ' s', 2)}, "
                     f"{max(len(speedrun['path']) - 1, 0)} cell moves, "
                     f"{_fmt(speedrun.get('distance_m'), ' m', 2)}, "
                     f"top speed {_fmt(speedrun['max_speed_mps'], ' m/s', 2)}, "
                     f"goal {'reached' if speedrun['reached_goal'] else 'not reached'}"),
        ("path", _moves(speedrun.get("moves"))),
        ("bound", _bound(speedrun)),
        ("touches", str(report["touches"])),
        ("wall errors", str(report["wall_map_errors"])),
        ("motors", _motors(report.get("motors"))),
        ("time", f"{_fmt(report['sim_time_s'], ' s simulated')} in "
                 f"{_fmt(report['wall_time_s'], ' s', 1)} "
                 f"({_fmt(report['real_time_factor'], 'x real time')}), "
                 f"{report['physics_steps']} physics steps"),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:>{width}}  {text}" for name, text in rows)


def _moves(moves: dict | None) -> str:
    if moves is None:
        return "-"
    return (f"{moves['straights']} straights, {moves['right_turns']} right and "
            f"{moves['left_turns']} left quarter turns, {moves['turns_back']} turns back, "
            f"{moves['diagonals']} diagonals")


def _bound(speedrun: dict) -> str:
    least, took = speedrun.get("lower_bound_s"), speedrun["sim_time_s"]
    if least is None or took is None:
        return "-"
    return (f"{least:.2f} s for a point mass with the mouse's top speed, motors and "
            f"grip on this path: the speedrun took {took / least:.2f}x that")


def _motors(motors: dict | None) -> str:
    if motors is None:
        return "-"
    (fl, fr), (gl, gr) = motors["drive_factors"], motors["measured_gains"]
    return (f"drive factors {fl:.3f} / {fr:.3f} (left / right), speed per PWM as the "
            f"firmware measured it {gl:.3f} / {gr:.3f} of their mean")


def format_mms_summary(report: dict) -> str:
    """The summary of an mms run: outcome, moves, crashes and touches, mms's score."""
    stats = report["stats"]
    w, h = report["size"]
    outcome = "SUCCESS: reached the goal" if report["success"] else f"FAILED: {report['failure']}"
    rows = [
        ("maze", f"{report['maze'] or '(unnamed)'} ({w}x{h}), walls {report['walls']}, "
                 f"seed {report['seed']}"),
        ("outcome", outcome),
        ("ended", report["ended"]),
        ("moves", f"{stats['total-distance']:g} cells, {stats['total-turns']:g} turns, "
                  f"{_fmt(report['distance_m'], ' m', 2)} driven, "
                  f"top speed {_fmt(report['max_speed_mps'], ' m/s', 2)}"),
        ("crashes", f"{report['crashes']}, touches {report['touches']}, "
                    f"sensed wall errors {report['sensed_wall_errors']}"),
        ("protocol", f"{report['commands']} commands, {report['invalid_commands']} invalid"),
        ("mms score", f"{stats['score']:g}"),
        ("time", f"{_fmt(report['sim_time_s'], ' s simulated')} in "
                 f"{_fmt(report['wall_time_s'], ' s', 1)}"),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:>{width}}  {text}" for name, text in rows)
