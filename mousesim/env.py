"""The simulator as a ``dm_env.Environment``, for agents that drive the mouse themselves.

Same world, simulator and sensor models as ``python -m mousesim run``; the
agent stands where the firmware stands.

Observations (exactly the HAL's :class:`controllers.Readings`):

=============  ==================  =======================================================
key            spec                meaning
=============  ==================  =======================================================
``t_ms``       int64 scalar        milliseconds since the start
``tof_mm``     int32 (n,) 0..8190  ToF distances (mm) in the order of ``env.tof_names``;
                                   a sensor out of range reads its part's code (8190, 255)
``encoders``   int64 (2,)          left and right encoder counts (positive forward)
``button``     bool scalar         SW41 pressed
=============  ==================  =======================================================

Action: float64 (2,) in -255..255, the left and right PWM duties (rounded to
whole counts). One step is one firmware control period (2 ms by default).

Episodes end at the goal (the mouse's true cell is a goal cell), at a touch
if ``end_on_touch``, or at ``time_limit_s`` (a truncation). The reward is
``reward_fn(env, touched, reached_goal)``, 0.0 without one; see
:func:`goal_quickly_reward` for an example.

Ground truth is the simulator's business: ``env.truth()`` answers only for an
environment made with ``cheat=True``, for evaluation, never as an observation.
"""

from __future__ import annotations

from collections.abc import Callable

import dm_env
import numpy as np
from dm_env import specs

from controllers.hal import PWM_MAX, TOF_OUT_OF_RANGE_MM, Command, Readings

from .maze import Maze
from .sim import GroundTruth, SimConfig, Simulator

RewardFn = Callable[["MouseEnv", bool, bool], float]


def goal_quickly_reward(env: MouseEnv, touched: bool, reached_goal: bool) -> float:
    """An example: -1 per simulated second, -5 per touch, +100 at the goal."""
    return -env.control_period_s - 5.0 * touched + 100.0 * reached_goal


class MouseEnv(dm_env.Environment):
    """The simulated mouse in ``maze``; ``reset()`` replays the same run for the same seed."""

    def __init__(self, maze: Maze, *, config: SimConfig | None = None, seed: int = 0,
                 time_limit_s: float = 600.0, end_on_touch: bool = False,
                 reward_fn: RewardFn | None = None, cheat: bool = False):
        if not time_limit_s > 0:
            raise ValueError(f"time_limit_s must be positive, not {time_limit_s}")
        self.maze = maze
        self.config = config or SimConfig()
        self.seed = seed
        self.time_limit_s = time_limit_s
        self.end_on_touch = end_on_touch
        self.reward_fn = reward_fn
        self.cheat = cheat
        self.control_period_s = self.config.control_period_s
        self.tof_names = self.config.tof.sensors
        self._sim: Simulator | None = None
        self._needs_reset = True

    # -- specs ---------------------------------------------------------------------

    def observation_spec(self) -> dict[str, specs.Array]:
        return {
            "t_ms": specs.Array((), np.int64, name="t_ms"),
            "tof_mm": specs.BoundedArray((len(self.tof_names),), np.int32, minimum=0,
                                         maximum=max(TOF_OUT_OF_RANGE_MM.values()),
                                         name="tof_mm"),
            "encoders": specs.Array((2,), np.int64, name="encoders"),
            "button": specs.Array((), bool, name="button"),
        }

    def action_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((2,), np.float64, minimum=-PWM_MAX, maximum=PWM_MAX,
                                  name="pwm")

    # -- episodes --------------------------------------------------------------------

    def reset(self) -> dm_env.TimeStep:
        self._sim = Simulator(self.maze, self.config, seed=self.seed)
        self._touches = 0
        self._needs_reset = False
        return dm_env.restart(self._observation(self._sim.readings()))

    def reseed(self, seed: int) -> None:
        """Seed of the next ``reset()`` (the simulator's imperfections and noise)."""
        self.seed = seed

    def step(self, action) -> dm_env.TimeStep:
        if self._needs_reset or self._sim is None:
            return self.reset()
        command = self._command(action)
        readings = self._sim.step(command)
        observation = self._observation(readings)
        touched = self._sim.touches > self._touches
        self._touches = self._sim.touches
        cell = self._cell()
        reached = cell in self.maze.goals
        reward = float(self.reward_fn(self, touched, reached)) if self.reward_fn else 0.0
        if reached or (touched and self.end_on_touch):
            self._needs_reset = True
            return dm_env.termination(reward, observation)
        if self._sim.time_s >= self.time_limit_s - 1e-9:
            self._needs_reset = True
            return dm_env.truncation(reward, observation)
        return dm_env.transition(reward, observation)

    def press_button(self, duration_s: float = 0.1) -> None:
        """The operator presses SW41 (the firmware's speedrun button)."""
        self._require_sim().press_button(duration_s)

    def truth(self) -> GroundTruth:
        """Ground truth, for evaluation only: cheating if an agent reads it."""
        if not self.cheat:
            raise PermissionError("ground truth is not observable; make the env with cheat=True "
                                  "to read it for evaluation")
        return self._require_sim().truth()

    @property
    def touches(self) -> int:
        return self._require_sim().touches

    # -- conversions ---------------------------------------------------------------------

    def _require_sim(self) -> Simulator:
        if self._sim is None:
            raise RuntimeError("call reset() first")
        return self._sim

    def _cell(self) -> tuple[int, int]:
        return self._sim.cell_at(*self._sim.position())

    def _command(self, action) -> Command:
        # text, complex numbers and masked arrays would convert, losing what they mean
        if isinstance(action, np.ma.MaskedArray):
            raise ValueError("action must be a plain array, not a masked array")
        a = np.asarray(action)
        if a.dtype.kind not in "biuf":
            raise ValueError(f"action must be real PWM duties, not {a.dtype} values")
        a = a.astype(np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) (left, right PWM), not {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite PWM duties, not {a.tolist()}")
        if np.any(np.abs(a) > PWM_MAX):
            raise ValueError(f"action PWM must be within -255..255, not {a.tolist()}")
        return Command(pwm_left=int(round(a[0])), pwm_right=int(round(a[1])))

    def _observation(self, readings: Readings) -> dict[str, np.ndarray]:
        return {
            "t_ms": np.asarray(readings.t_ms, dtype=np.int64),
            "tof_mm": np.array([readings.tof_mm[n] for n in self.tof_names], dtype=np.int32),
            "encoders": np.array(readings.encoders, dtype=np.int64),
            "button": np.asarray(readings.button, dtype=bool),
        }

    def readings(self, observation: dict[str, np.ndarray]) -> Readings:
        """An observation back as the firmware's Readings."""
        return Readings(t_ms=int(observation["t_ms"]),
                        tof_mm={n: int(v) for n, v in zip(self.tof_names,
                                                           observation["tof_mm"])},
                        encoders=(int(observation["encoders"][0]),
                                  int(observation["encoders"][1])),
                        button=bool(observation["button"]))
