"""mms's Stats tab: distances and turns, overall and per start-to-goal run, and the score.

The rules are mms's: a forward move of more than two cells counts each cell
beyond the second as half (a faster straight), a run starts with a move from the
start cell and ends in a goal cell, ackReset costs the next run 15, and
``score = best run turns + best run effective distance + 0.1 * (total turns +
total effective distance)``, 2000 while the goal has not been reached.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

RESET_PENALTY = 15.0
"""mms adds this to the next run's effective distance after ackReset."""
UNSOLVED_SCORE = 2000.0
"""mms's score when the mouse never reached the goal."""
STAT_NAMES = ("total-distance", "total-turns", "best-run-distance", "best-run-turns",
              "current-run-distance", "current-run-turns", "total-effective-distance",
              "best-run-effective-distance", "current-run-effective-distance", "score")


@dataclass
class MmsStats:
    """mms's Stats tab: distances and turns, overall and per start-to-goal run, and the
    score (lower is better)."""

    total_distance: float = 0.0
    total_turns: int = 0
    total_effective_distance: float = 0.0
    current_run_distance: float = 0.0
    current_run_turns: int = 0
    current_run_effective_distance: float = 0.0
    best_run_distance: float | None = None
    best_run_turns: int | None = None
    best_run_effective_distance: float | None = None
    started_run: bool = False
    solved: bool = False
    penalty: float = 0.0

    def start_run(self) -> None:
        self.current_run_distance = self.current_run_turns = 0
        self.current_run_effective_distance = self.penalty
        self.total_effective_distance += self.penalty
        self.penalty = 0.0
        self.started_run = True

    def add_distance(self, cells: float) -> None:
        """A forward move of ``cells``: beyond two cells each counts half (a faster run)."""
        effective = cells / 2 + 1 if cells > 2 else cells
        self.total_distance += cells
        self.total_effective_distance += effective
        if self.started_run:
            self.current_run_distance += cells
            self.current_run_effective_distance += effective

    def add_turn(self) -> None:
        self.total_turns += 1
        if self.started_run:
            self.current_run_turns += 1

    def finish_run(self) -> None:
        """At the goal: the run counts as the best if its turns and distance are fewer."""
        self.started_run, self.solved = False, True
        current = self.current_run_turns + self.current_run_effective_distance
        best = (math.inf if self.best_run_turns is None
                else self.best_run_turns + self.best_run_effective_distance)
        if current < best:
            self.best_run_turns = self.current_run_turns
            self.best_run_distance = self.current_run_distance
            self.best_run_effective_distance = self.current_run_effective_distance

    def end_unfinished_run(self) -> None:
        self.started_run = False

    @property
    def score(self) -> float:
        if not self.solved:
            return UNSOLVED_SCORE
        return (self.best_run_effective_distance + self.best_run_turns
                + 0.1 * (self.total_effective_distance + self.total_turns))

    def stat(self, name: str) -> str | None:
        """``getStat NAME`` as mms answers it (-1 where there is no value yet); None for
        an unknown name."""
        integer = {"total-distance": self.total_distance, "total-turns": self.total_turns,
                   "best-run-distance": self.best_run_distance,
                   "best-run-turns": self.best_run_turns,
                   "current-run-distance": self.current_run_distance,
                   "current-run-turns": self.current_run_turns}
        real = {"total-effective-distance": self.total_effective_distance,
                "best-run-effective-distance": self.best_run_effective_distance,
                "current-run-effective-distance": self.current_run_effective_distance,
                "score": self.score}
        if name in integer:
            value = integer[name]
            return "-1" if value is None else str(int(value))
        if name in real:
            value = real[name]
            return "-1" if value is None else f"{value:.6g}"
        return None

    def as_dict(self) -> dict[str, float]:
        """Every stat by its mms name (-1 where there is no value yet)."""
        return {name: float(self.stat(name)) for name in STAT_NAMES}
