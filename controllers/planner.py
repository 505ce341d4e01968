"""What to do next: the strategy's legs over the wall map, and the speedrun's moves.

The :class:`Planner` walks the strategy's legs (to the goal, the proof, home),
floods the wall map towards each leg's targets (optimistic or pessimistic, as
the leg says), picks the direction downhill from the believed cell, moves on
when a leg ends, and asks the :class:`~controllers.budget.TimeBudget` whether a
proof may go on. For the speedrun it turns the pessimistic shortest path into a
queue of moves for the motion layer: a straight per run of cells, smooth turns
between them (or stops and turns in place).
"""

from __future__ import annotations

from .budget import TimeBudget
from .config import FirmwareConfig
from .hal import EXPLORE, RETURN
from .motion import MotionStats, SmoothTurn, Spin, Straight
from .odometry import Odometry
from .strategies import Leg, legs, unproven_cells
from .wallmap import UNREACHABLE, Cell, WallMap, step, straight_runs

ARRIVED = "arrived"
"""What :meth:`Planner.next_direction` says when the leg's target is reached."""
TURN_NAMES = {1: "right", 2: "around", 3: "left"}


class Planner:
    """The legs of the search, the flood behind each decision, the speedrun plan."""

    def __init__(self, config: FirmwareConfig, walls: WallMap, odometry: Odometry,
                 stats: MotionStats, turn_size_m: float, race_turn_pwm: int | None = None):
        g = config.geometry
        self.config, self.walls, self.odometry = config, walls, odometry
        self.start: Cell = tuple(g.start)
        self.goals: tuple[Cell, ...] = tuple(tuple(c) for c in g.goals)
        self.goal_set = set(self.goals)
        self.legs = legs(config.strategy)
        self.leg_index = 0
        self.phase = EXPLORE
        """The mission's phase as the firmware sees its own progress (PHASES)."""
        self.flood: list[list[int]] | None = None
        """The flood behind the last decision (``flood[x][y]``)."""
        self.turn_log: list[tuple[Cell, str]] = []
        """The turns decided while exploring and returning, with the cell of each."""
        self.cell_moves = 0
        self.proof_given_up = False
        """The proof leg ended for want of time, not because the path was proven."""
        self._proven_revision: int | None = None
        """The walls' revision when the proof leg found the path proven."""
        self.planned_path: tuple[Cell, ...] = ()
        self.race_turn_pwm = config.search_turn_pwm if race_turn_pwm is None else race_turn_pwm
        """The PWM the speedrun's smooth turns are entered at (the search's unless
        ``speedrun_turn_lateral_mps2`` is set)."""
        self.budget = TimeBudget(config, walls, stats, turn_size_m, self.race_turn_pwm)
        self.smooth_turns = turn_size_m > 0
        self._flood_snapshot: tuple[list | None, tuple | None] = (None, None)
        self._turn_log_snapshot: tuple = ()

    def flood_snapshot(self) -> tuple[tuple[int, ...], ...] | None:
        """The last decision's flood as tuples, the same object until the next flood."""
        flood, snapshot = self._flood_snapshot
        if flood is not self.flood:
            snapshot = None if self.flood is None else tuple(map(tuple, self.flood))
            self._flood_snapshot = (self.flood, snapshot)
        return snapshot

    def turn_log_snapshot(self) -> tuple[tuple[Cell, str], ...]:
        """The turn log as a tuple, the same object until a turn is logged."""
        if len(self._turn_log_snapshot) != len(self.turn_log):
            self._turn_log_snapshot = tuple(self.turn_log)
        return self._turn_log_snapshot

    @property
    def leg(self) -> Leg | None:
        return self.legs[self.leg_index] if self.leg_index < len(self.legs) else None

    def _targets(self, leg: Leg) -> set[Cell]:
        if leg.target == "goal":
            return self.goal_set
        if leg.target == "start":
            return {self.start}
        return self._unproven()

    def _unproven(self) -> set[Cell]:
        """The cells left to prove, but the believed one: standing in it, the mouse has
        nothing to go to there (it logs a cell's walls on the way in)."""
        return unproven_cells(self.walls, self.start, self.goals) - {self.odometry.cell}

    def next_direction(self) -> int | None | str:
        """The direction to go from the believed cell, ARRIVED, or None without a path.

        Moves on to the next leg as legs end (a proof leg ends when nothing is left
        to prove, or when the contest's time no longer allows it)."""
        odo = self.odometry
        while True:
            leg = self.leg
            if leg is None:
                return ARRIVED
            self.phase = RETURN if leg.target == "start" else EXPLORE
            targets = self._targets(leg)
            if (leg.target == "proof" and targets
                    and self.budget.out_of_time(odo.t, odo.cell, self.cell_moves)):
                self.proof_given_up = True
                targets = set()
            if leg.target == "proof" and not targets:
                self._proven_revision = self.walls.revision
                self.leg_index += 1
                continue
            if leg.target == "start" and self._proof_reopened():
                self.leg_index -= 1  # back to the proof
                continue
            if odo.cell in targets and leg.target != "proof":
                return ARRIVED
            self.flood = self.walls.flood(targets, leg.optimistic)
            if self.flood[odo.cell[0]][odo.cell[1]] >= UNREACHABLE:
                return None
            return self.walls.best_direction(odo.cell, odo.heading, self.flood, leg.optimistic)

    def known_run(self) -> int:
        """The cells ahead of the believed one that the plan goes straight on through,
        each visited with every wall known and none a leg's target: nothing is left to
        see in them, so the last decision's flood holds through them (a known cell is
        never a proof's target: those lie beside unknown walls)."""
        leg, flood, walls = self.leg, self.flood, self.walls
        if leg is None or flood is None:
            return 0
        targets = set() if leg.target == "proof" else self._targets(leg)
        cell, heading, run = self.odometry.cell, self.odometry.heading, 0
        while True:
            cell = step(cell, heading)
            if (not walls.contains(cell) or cell not in walls.visited or cell in targets
                    or not walls.known(cell)
                    or walls.best_direction(cell, heading, flood, leg.optimistic) != heading):
                return run
            run += 1

    def _proof_reopened(self) -> bool:
        """On the way home from a proof, a wall seen otherwise than believed (a pass's
        correction, a doubt) has left the path unproven again: the proof goes on, if
        the contest's time allows it."""
        if self._proven_revision in (None, self.walls.revision):
            return False
        self._proven_revision = self.walls.revision
        if not self._unproven():
            return False
        odo = self.odometry
        if self.budget.out_of_time(odo.t, odo.cell, self.cell_moves):
            self.proof_given_up = True
            return False
        return True

    def end_leg(self) -> Leg:
        """The leg under way has reached its target: on to the next."""
        leg = self.legs[self.leg_index]
        self.leg_index += 1
        return leg

    def log_turn(self, turn: int) -> None:
        """A turn decided in the believed cell (logged while exploring and returning)."""
        if self.phase in (EXPLORE, RETURN):
            self.turn_log.append((self.odometry.cell, TURN_NAMES[turn]))

    def speedrun_path(self) -> list[Cell] | None:
        """The shortest path from the start through cells seen open, or None."""
        return self.walls.path(self.start, self.odometry.heading, self.goals,
                               optimistic=False)

    def speedrun_moves(self, path: list[Cell]) -> list:
        """The moves that race ``path`` from the start: a straight per run, braking
        into a smooth turn to the next (or to a stop and a turn in place); a staircase's
        steps at the search's speed (STAIRCASE_STEP_CELLS)."""
        cfg, cell_m = self.config, self.config.geometry.cell_m
        profile = cfg.speedrun_profile()
        ramp = cfg.pwm_rate_for(profile.accel_mps2)
        runs = straight_runs(path)
        heading, rolling = self.odometry.heading, False
        moves: list = []
        at = 0  # the index in ``path`` of the cell the run starts from
        for i, (direction, cells) in enumerate(runs):
            turn = (direction - heading) % 4
            if turn and not rolling:
                moves.append(Spin(turn))
            rolled_in, rolling = rolling, i + 1 < len(runs) and self.smooth_turns
            if cfg.staircase_step(cells, rolled_in and rolling):
                moves.append(Straight(cfg.base_pwm, cfg.accel_pwm_per_s, end_m=cells * cell_m,
                                      into_turn=rolling, turn_pwm=self.race_turn_pwm,
                                      search=False))
            else:
                open_cells = self.walls.open_stretch(path[at], direction, cells)
                moves.append(Straight(cfg.speedrun_cruise_pwm(open_cells), ramp,
                                      decel_mps2=profile.decel_mps2, end_m=cells * cell_m,
                                      into_turn=rolling, turn_pwm=self.race_turn_pwm,
                                      search=False, by_heading=True))
            if rolling:
                moves.append(SmoothTurn((runs[i + 1][0] - direction) % 4,
                                        max_pwm=self.race_turn_pwm))
            heading = direction
            at += cells
        return moves
