"""A Gymnasium adapter over :class:`mousesim.env.MouseEnv` (extra ``rl``).

``gymnasium.make("mousesim/Micromouse-v0", maze=PATH_OR_MAZE)`` after
``import mousesim.gym_env`` (or through the ``gymnasium.envs`` entry point,
which Gymnasium loads by itself). Observation: a Dict of Boxes with the HAL's
units (``t_ms``, ``tof_mm``, ``encoders``, ``button``); action: Box(-255, 255,
(2,)) PWM duties. ``reset(seed=...)`` reseeds the simulator's imperfections.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from controllers.hal import PWM_MAX, TOF_OUT_OF_RANGE_MM

from . import maze as mazes
from .env import MouseEnv

ENV_ID = "mousesim/Micromouse-v0"


class MicromouseEnv(gym.Env):
    """The simulated mouse as a Gymnasium environment. Kwargs as for :class:`MouseEnv`."""

    metadata = {"render_modes": []}

    def __init__(self, maze: str | Path | mazes.Maze, **kwargs):
        maze = maze if isinstance(maze, mazes.Maze) else mazes.load(maze)
        self.env = MouseEnv(maze, **kwargs)
        n = len(self.env.tof_names)
        big = np.iinfo(np.int64).max
        self.observation_space = spaces.Dict({
            "t_ms": spaces.Box(0, big, shape=(), dtype=np.int64),
            "tof_mm": spaces.Box(0, max(TOF_OUT_OF_RANGE_MM.values()), shape=(n,),
                                 dtype=np.int32),
            "encoders": spaces.Box(-big, big, shape=(2,), dtype=np.int64),
            "button": spaces.Discrete(2),
        })
        self.action_space = spaces.Box(-PWM_MAX, PWM_MAX, shape=(2,), dtype=np.float64)

    @staticmethod
    def _obs(observation: dict) -> dict:
        return {**observation, "button": int(observation["button"])}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.reseed(seed)
        step = self.env.reset()
        return self._obs(step.observation), {}

    def step(self, action):
        step = self.env.step(np.asarray(action, dtype=np.float64))
        terminated = step.last() and step.discount == 0.0
        truncated = step.last() and not terminated
        return self._obs(step.observation), float(step.reward or 0.0), terminated, truncated, {}


def register_envs() -> None:
    """Register ``mousesim/Micromouse-v0`` (also the ``gymnasium.envs`` entry point)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="mousesim.gym_env:MicromouseEnv",
                     max_episode_steps=None)


register_envs()
