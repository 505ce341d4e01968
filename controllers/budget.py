"""The proof's time budget: does the contest's time still allow exploring on?

The proven strategy explores until the shortest path is proven, and the contest
gives the whole mission ten minutes. Before each cell of the proof,
:class:`TimeBudget` prices what must still follow: the way home at the mission's
own pace so far (time per cell move, turns and the celebration included) with
a margin, and a speedrun along the path planned now, each straight run driven
as a trapezoid between rest or the turns' speed and the cruise speed, with the
turns as long as the longest timed so far.
"""

from __future__ import annotations

from .config import (
    BUDGET_MIN_MOVES,
    BUDGET_SPARE_S,
    CRUISE_MIN_SAMPLES,
    HOME_PACE_MARGIN,
    SPEEDRUN_SETTLE_S,
    FirmwareConfig,
)
from .motion import MotionStats
from .profile import trapezoid_s
from .wallmap import UNREACHABLE, Cell, WallMap, straight_runs


class TimeBudget:
    """Prices the rest of the mission from what the mouse has measured of itself."""

    def __init__(self, config: FirmwareConfig, walls: WallMap, stats: MotionStats,
                 turn_size_m: float, race_turn_pwm: int | None = None):
        self.config, self.walls, self.stats = config, walls, stats
        self.race_turn_pwm = config.search_turn_pwm if race_turn_pwm is None else race_turn_pwm
        """The PWM the speedrun's smooth turns are entered at."""
        self.turn_size_m = turn_size_m
        """A smooth turn's size (m); 0 when the mouse turns in place."""
        self.goals = tuple(tuple(c) for c in config.geometry.goals)

    def out_of_time(self, t: float, cell: Cell, cell_moves: int) -> bool:
        """Would the way home and a speedrun still fit in the contest's time after
        exploring one more cell, at ``t`` seconds into the mission in ``cell`` after
        ``cell_moves`` moves?"""
        if cell_moves < BUDGET_MIN_MOVES:
            return False
        g = self.config.geometry
        start = tuple(g.start)
        home = self.walls.flood([start], False)[cell[0]][cell[1]]
        run = self.walls.path(start, g.start_heading, self.goals, optimistic=False)
        if home >= UNREACHABLE or run is None:
            return False  # no known way yet: exploring is the only way on
        per_cell = t / cell_moves
        # the speedrun's estimate errs long already; the pace home may differ from the
        # pace so far
        needed = ((home + 1) * per_cell * HOME_PACE_MARGIN + self.speedrun_estimate(run)
                  + BUDGET_SPARE_S)
        return t + needed > g.contest_time_s

    def speedrun_estimate(self, path: list[Cell]) -> float:
        """Seconds a speedrun along ``path`` takes: each straight run accelerating and
        braking at the speedrun's rates (a staircase's steps at the search's) between
        rest or the turns' speed and its cruise speed, and the longest turn timed so far
        at each corner (smooth, or in place when the speedrun turns in place). The
        speeds are the ones measured cruising at the base PWM, scaled to the PWM."""
        cfg, g, stats = self.config, self.config.geometry, self.stats
        runs = straight_runs(path)
        if not runs:
            return 0.0
        per_pwm = (stats.cruise_rad_s_per_pwm if stats.cruise_samples >= CRUISE_MIN_SAMPLES
                   else 1 / cfg.pwm_per_wheel_rad_s) * g.wheel_radius_m  # m/s per PWM
        profile = cfg.speedrun_profile()
        accel = cfg.pwm_rate_for(profile.accel_mps2) * per_pwm
        search_accel = cfg.accel_pwm_per_s * per_pwm  # a staircase's steps
        smooth = self.turn_size_m > 0
        corner = (self.race_turn_pwm - cfg.speed_offset_pwm) * per_pwm if smooth else 0.0
        turn_s = stats.longest_arc_s if smooth else stats.longest_spin_s
        total = turn_s * (len(runs) - 1) + SPEEDRUN_SETTLE_S * len(runs)  # corners, settling
        if runs[0][0] != g.start_heading:
            total += stats.longest_spin_s
        at = 0  # the index in ``path`` of the cell the run starts from
        for i, (direction, cells) in enumerate(runs):
            first, last = i == 0, i == len(runs) - 1
            distance = cells * g.cell_m - self.turn_size_m * smooth * ((not first) + (not last))
            if cfg.staircase_step(cells, smooth and not first and not last):
                cruise_pwm, ramp, decel = cfg.base_pwm, search_accel, cfg.decel_mps2
            else:
                open_cells = self.walls.open_stretch(path[at], direction, cells)
                cruise_pwm, ramp, decel = (cfg.speedrun_cruise_pwm(open_cells), accel,
                                           profile.decel_mps2)
            cruise = (cruise_pwm - cfg.speed_offset_pwm) * per_pwm
            total += trapezoid_s(distance, 0.0 if first else corner, 0.0 if last else corner,
                                 cruise, ramp, decel)
            at += cells
        return total
