"""Fuzz cases for the command line, each drawn from its own seed, and the check of one.

A case is an argument vector and the files it reads, written into an empty
folder. :func:`run_case` runs it through the command line's entry point in this
process and returns what went wrong, if anything:

- an exit status other than 0, 1 or 2, or a traceback on stderr;
- for exit 2, anything but one stderr line, or a line that does not name the
  file at fault (the maze or the config the case broke);
- a file created, changed or removed on failure (exit 2), or a temporary file
  left behind at all;
- a hang: no answer within :data:`HANG_S`.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import random
import signal
import stat
from dataclasses import dataclass, field
from pathlib import Path

from mousesim import cli, mazegen
from mousesim import maze as mazes

HANG_S = 60
"""A case that takes longer than this is a hang."""
RUN_LIMIT = ["--time-limit", "0.05"]
"""Missions in the fuzz run for 50 simulated milliseconds: long enough to start."""


@dataclass
class Case:
    kind: str
    argv: list[str]
    files: dict[str, bytes] = field(default_factory=dict)
    at_fault: str | None = None
    """The file an exit-2 message must name, when the case broke one."""


# -- mazes ---------------------------------------------------------------------


def _source_mazes() -> list[tuple[str, bytes]]:
    sources = [(f"{name}.txt", path.read_bytes()) for name, path in mazes.bundled().items()]
    for seed in range(3):
        maze = mazegen.generate(seed, 5 + 2 * seed, 5 + seed)
        sources.append(("gen.txt", mazes.dumps(maze, ".txt")))
        sources.append(("gen.num", mazes.dumps(maze, ".num")))
    sources.append(("gen.maz", mazes.dumps(mazegen.generate(5, 16, 16), ".maz")))
    return sources


SOURCES = _source_mazes()


def _mutate(data: bytes, rng: random.Random) -> bytes:
    """One or more of: truncation, byte flips, lines deleted, duplicated or made ragged,
    wrong characters, another encoding."""
    for _ in range(rng.choice((1, 1, 2, 3))):
        how = rng.choice(("truncate", "flip", "delete", "duplicate", "ragged", "char",
                          "encoding", "blank", "keep"))
        lines = data.split(b"\n")
        if how == "truncate" and data:
            data = data[:rng.randrange(len(data))]
        elif how == "flip" and data:
            i = rng.randrange(len(data))
            data = data[:i] + bytes([data[i] ^ (1 << rng.randrange(8))]) + data[i + 1:]
        elif how == "delete" and len(lines) > 1:
            del lines[rng.randrange(len(lines))]
            data = b"\n".join(lines)
        elif how == "duplicate" and lines:
            i = rng.randrange(len(lines))
            lines.insert(i, lines[i])
            data = b"\n".join(lines)
        elif how == "ragged" and lines:
            i = rng.randrange(len(lines))
            lines[i] = lines[i][:rng.randrange(len(lines[i]) + 1)] + b"x" * rng.randrange(3)
            data = b"\n".join(lines)
        elif how == "char" and data:
            i = rng.randrange(len(data))
            data = data[:i] + rng.choice([b"#", b"\t", b"\r", b"9", b"-1", b"\xff", b"\x00",
                                          "é".encode()]) + data[i:]
        elif how == "encoding":
            text = data.decode("latin-1")
            data = rng.choice([b"\xef\xbb\xbf" + data, text.encode("utf-16"),
                               data.replace(b"\n", b"\r\n")])
        elif how == "blank":
            data = rng.choice([b"", b"\n\n", b"   "])
    return data


def maze_case(rng: random.Random) -> Case:
    name, data = rng.choice(SOURCES)
    data = _mutate(data, rng)
    command = rng.choice([["maze", "show", "{f}"], ["maze", "check", "{f}"],
                          ["maze", "info", "--json", "{f}"],
                          ["maze", "convert", "{f}", "{d}/out.num"],
                          ["run", "--maze", "{f}", "--json", "{d}/r.json", *RUN_LIMIT],
                          ["batch", "{f}", "--jobs", "1", "--json", "{d}/b.json", *RUN_LIMIT],
                          ["world", "export", "--maze", "{f}", "-o", "{d}/w.xml"]])
    return Case("maze", command, {name: data}, at_fault=name)


# -- configs ---------------------------------------------------------------------

TABLE_KEYS = {
    "run": ["time_limit_s", "button_delay_s"],
    "sim": ["physics_period_s", "control_period_s", "battery_voltage", "motor_mismatch",
            "tyre_friction", "scale"],
    "mouse": ["mass_kg", "wheel_diameter_m", "track_m", "gear_ratio",
              "encoder_counts_per_rev", "motor_no_load_rpm"],
    "sim.tof": ["sensors", "front_part", "side_part", "noise_scale", "bias_mm",
                "dropout_probability", "rays"],
    "firmware": ["strategy", "base_pwm", "speedrun_speed_mps", "turn_pwm", "min_pwm", "wall_kp",
                 "wall_ki", "wall_limit_pwm", "enc_kp", "heading_trust", "celebration_s",
                 "search_turn_radius_cells", "front_reliable_mm", "geometry"],
    "halfsize": ["base_pwm", "turn_pwm", "accel_pwm_per_s"],
    "bogus": ["x"],
}
VALUES = ["1", "0", "-1", "0.002", "70", "255", "300", "1e9", "-1e9", "inf", "-inf", "nan",
          "1e-7", "true", '"proven"', '"x"', '""', "[]", '["front", "left", "right"]',
          '["front", "front"]', '["front", "left", "right", "bogus"]', "[1, 2]", "{}",
          "{ a = 1 }", "2026-12-14", "0.5", "5"]


def _toml_line(table: str, key: str, value: str, rng: random.Random) -> tuple[str, str]:
    """A header and a line setting ``key``, written one of the ways TOML allows."""
    style = rng.choice(("plain", "plain", "dotted", "quoted", "inline"))
    if style == "dotted":
        return "", f"{table}.{key} = {value}"
    if style == "quoted":
        return f"[{table}]", f'"{key}" = {value}'
    if style == "inline" and "." not in table:
        return "", f"{table} = {{ {key} = {value} }}"
    return f"[{table}]", f"{key} = {value}"


def _default_value(table: str, key: str) -> str | None:
    """The key's default written as TOML (a value that must be accepted), if it has one."""
    from mousesim.runner import MissionConfig

    obj = MissionConfig()
    for part in table.split("."):
        obj = getattr(obj, part, None)
    value = getattr(obj, key, None)
    if isinstance(value, bool) or value is None or hasattr(value, "__dataclass_fields__"):
        return None
    if isinstance(value, (int, float)):
        return repr(value)
    return json.dumps(list(value) if isinstance(value, tuple) else value)


def config_case(rng: random.Random) -> Case:
    lines: list[str] = []
    valid_share = rng.random()  # some configs are all defaults, some all faults
    for _ in range(rng.randint(1, 4)):
        table = rng.choice(list(TABLE_KEYS))
        key = rng.choice(TABLE_KEYS[table] + ["unknown_key"])
        value = _default_value(table, key) if rng.random() < valid_share else None
        header, line = _toml_line(table, key, value or rng.choice(VALUES), rng)
        if header:
            lines.append(header)
        lines.append(line)
    if rng.random() < 0.1:
        lines.insert(rng.randrange(len(lines) + 1), rng.choice(["[[run]]", "[sim", "= 1",
                                                                 "x = ", "[firmware.geometry]"]))
    text = "\n".join(lines) + "\n"
    command = ["run", "--seed", "1", "--size", "5x5", "--config", "{d}/c.toml", "--json",
               "{d}/r.json", *RUN_LIMIT]
    return Case("config", command, {"c.toml": text.encode()}, at_fault="c.toml")


# -- argument vectors ------------------------------------------------------------

TOKENS = ["--seed", "--size", "--maze", "--json", "--rrd", "--csv", "--time-limit",
          "--strategy", "--config", "--jobs", "--pwm", "--seconds", "--loops",
          "--straightness", "-o", "--scale", "--rrd-rate", "--walls", "--help-me", "-x",
          "1", "0", "-1", "3", "16", "32", "5x5", "0x0", "33x33", "inf", "nan", "-inf", "1e9",
          "0.5", "", " ", "é", "proven", "random", "classic", "sensed", "AAMC15Maze",
          "{d}", "{d}/out.json", "{d}/no/such/dir/x.json", "{d}/m.txt", "/dev/null",
          "{d}/out.maz", "{d}/out.txt"]
COMMANDS = [["maze", "show"], ["maze", "info"], ["maze", "check"], ["maze", "convert"],
            ["maze", "generate"], ["maze", "list"], ["maze"], ["world", "export"], ["drive"],
            ["run"], ["batch"], ["bogus"], []]


VALID_COMMANDS = [["maze", "show", "{d}/m.txt"], ["maze", "list"],
                  ["maze", "generate", "--seed", "3", "--size", "5x5"],
                  ["maze", "convert", "{d}/m.txt", "{d}/m.num"], ["run", "--maze", "{d}/m.txt"],
                  ["world", "export", "--maze", "{d}/m.txt", "-o", "{d}/w.xml"],
                  ["drive", "--maze", "{d}/m.txt", "--pwm", "40", "40"]]


def argv_case(rng: random.Random) -> Case:
    # a command that works, or none, and some tokens drawn at random
    start = rng.choice(VALID_COMMANDS) if rng.random() < 0.4 else rng.choice(COMMANDS)
    argv = list(start) + [rng.choice(TOKENS) for _ in range(rng.randint(0, 3 if start in
                                                                        VALID_COMMANDS else 7))]
    if argv[:1] in (["run"], ["batch"]) and "--help" not in argv:
        argv += ["--jobs", "1"] * (argv[0] == "batch") + RUN_LIMIT
    if argv[:1] == ["drive"]:
        argv += ["--seconds", "0.02"]
    maze = mazes.dumps(mazegen.generate(rng.randrange(5), 5, 5), ".txt")
    return Case("argv", argv, {"m.txt": maze})


KINDS = {"maze": maze_case, "config": config_case, "argv": argv_case}


def make_case(kind: str, seed: int) -> Case:
    return KINDS[kind](random.Random(f"{kind}-{seed}"))


# -- running one --------------------------------------------------------------------


def _snapshot(folder: Path) -> dict[str, tuple]:
    out = {}
    for path in sorted(folder.rglob("*")):
        st = path.lstat()
        digest = hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None
        out[str(path.relative_to(folder))] = (stat.S_IFMT(st.st_mode), st.st_mode, digest)
    return out


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang()


def run_case(case: Case, folder: Path) -> tuple[int | None, list[str]]:
    """Run ``case`` in the empty ``folder``; its exit status and the problems found."""
    for name, data in case.files.items():
        (folder / name).write_bytes(data)
    first = folder / next(iter(case.files), "")
    argv = [a.replace("{d}", str(folder)).replace("{f}", str(first)) for a in case.argv]
    before = _snapshot(folder)
    out, err = io.StringIO(), io.StringIO()
    problems: list[str] = []
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(HANG_S)
    status = None
    try:
        # a relative path drawn as an argument ("--json 32") lands in the case's folder
        with contextlib.chdir(folder), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            status = cli.main(argv)
    except Hang:
        problems.append(f"hang: no answer in {HANG_S} s")
    except SystemExit as stop:  # argparse's --help
        status = stop.code if isinstance(stop.code, int) else 2
    except BaseException as error:  # noqa: BLE001 - any escape is the defect looked for
        problems.append(f"traceback: {type(error).__name__}: {error}")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    stderr = err.getvalue()
    if status not in (0, 1, 2) and not problems:
        problems.append(f"exit status {status}")
    if "Traceback" in stderr:
        problems.append("traceback on stderr")
    if status == 2:
        lines = stderr.splitlines()
        if len(lines) != 1:
            problems.append(f"{len(lines)} stderr lines for exit 2")
        elif case.at_fault and case.at_fault not in lines[0] and not lines[0].startswith(
                "mousesim: error: argument"):
            problems.append(f"the message does not name {case.at_fault}: {lines[0]}")
        if _snapshot(folder) != before:
            problems.append("a file was created or changed on failure")
    left = [p.name for p in folder.rglob(".*.tmp")]
    if left:
        problems.append(f"temporary files left: {left}")
    return status, problems
