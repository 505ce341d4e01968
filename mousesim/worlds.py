"""Named worlds: sets of imperfections a config starts from (``--world NAME``).

- ``ideal``: the config's own defaults (``MissionConfig()``), a clean world for
  debugging: one ray per sensor, no lost rangings, readings without latency.
- ``contest``: the parts and the maze as a contest shows them: the ToF parts' 25-degree
  cone, range-status failures that grow with distance and incidence, occasional
  crosstalk and lost rangings, and the ranging window's latency; a maze built to a
  workshop's tolerances (walls and posts off their lines, gaps, floor panels of
  uneven height and grip, walls not all equally white); a battery that sags under
  load, wheels of slightly different size, gearboxes of uneven drag and some play.
  The figures and their
  sources are in models/README.md ("The contest world").

A config file's own values apply on top of the world's. ``contest`` is the default
world of the command line (``run``, ``batch``, ``tune``, ``mms``, ``drive``, ``world
export``), so that the figures it gives are those of a real maze and real parts.
"""

from __future__ import annotations

WORLDS: dict[str, dict[str, dict]] = {
    "ideal": {},
    "contest": {
        "sim": {
            "battery_resistance_ohm": 0.3,
            "wheel_radius_spread": 0.004,
            "gearbox_drag_spread": 0.2,
            "backlash_deg": 1.0,
            "tof": {
            "rays": 5,
            "status_fail_at_max": 0.3,
            "status_fail_grazing": 0.2,
            "crosstalk_probability": 0.002,
            "dropout_probability": 0.005,
            "latency": True,
        }, "maze": {
            "wall_offset_mm": 1.0,
            "wall_angle_deg": 0.5,
            "post_offset_mm": 1.0,
            "wall_thickness_mm": 0.5,
            "wall_height_mm": 1.0,
            "gap_mm": 1.0,
            "floor_step_mm": 0.5,
            "floor_friction_spread": 0.2,
            "reflectance_spread": 0.3,
        }},
    },
}
DEFAULT_WORLD = "contest"


def world_tables(name: str) -> dict[str, dict]:
    """The config tables of the world ``name``, as a TOML file would give them."""
    if name not in WORLDS:
        raise ValueError(f"unknown world {name!r}; valid: {', '.join(WORLDS)}")
    return WORLDS[name]


def merged(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``, table by table."""
    out = dict(base)
    for key, value in over.items():
        out[key] = (merged(out[key], value) if isinstance(value, dict)
                    and isinstance(out.get(key), dict) else value)
    return out
