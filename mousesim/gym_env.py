"""A Gymnasium adapter over :class:`mousesim.env.MouseEnv` (extra ``rl``).

``gymnasium.make("mousesim/Micromouse-v0", maze=PATH_OR_MAZE)`` once ``mousesim``
is imported (Gymnasium 1.x loads no plugins by itself), or, with no import,
``gymnasium.make("mousesim.gym_env:mousesim/Micromouse-v0", maze=...)``.

- Observation: a Dict of Boxes in the HAL's units (``t_ms``, ``tof_mm``,
  ``encoders``, ``button``), bounded by what the episode's time limit allows.
- Action: Box(-255, 255, (2,)) PWM duties, real numbers only.
- ``reset(seed=...)`` reseeds the simulator's imperfections; an unseeded reset
  draws the next seed from the environment's generator, so every episode differs
  and a seeded sequence of episodes repeats.
- ``info``: the mouse's true cell, the simulated time and the touches so far:
  diagnostics for the person training, not observations.
- ``render_mode="rgb_array"``: a top view through MuJoCo's offscreen renderer. It
  needs an OpenGL context without a window: start Python with ``MUJOCO_GL=egl``
  (or ``osmesa``) on a machine with no display.
- ``step()`` after the episode ended raises, as Gymnasium's own environments do.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from controllers.hal import PWM_MAX, TOF_OUT_OF_RANGE_MM

from . import GYM_ENV_ID, register_gym_env
from . import maze as mazes
from .env import MouseEnv

ENV_ID = GYM_ENV_ID
SEED_RANGE = 2**31
"""Seeds drawn for unseeded resets are below this."""
MAX_WHEEL_REV_PER_S = 100.0
"""Far above any micromouse wheel (6000 rpm): bounds the encoder counts of an episode."""
RENDER_SIZE = (480, 480)
"""Height and width (pixels) of an rgb_array frame."""


class MicromouseEnv(gym.Env):
    """The simulated mouse as a Gymnasium environment. Kwargs as for :class:`MouseEnv`."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, maze: str | Path | mazes.Maze, render_mode: str | None = None,
                 **kwargs):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        self.render_mode = render_mode
        maze = maze if isinstance(maze, mazes.Maze) else mazes.load(maze)
        self.env = MouseEnv(maze, **kwargs)
        n = len(self.env.tof_names)
        limit_ms = int(np.ceil(self.env.time_limit_s * 1000)) + 1
        # one wheel can turn at most this far in an episode, either way
        max_counts = int(np.ceil(MAX_WHEEL_REV_PER_S * self.env.time_limit_s
                                 * self._counts_per_wheel_rev()))
        self.observation_space = spaces.Dict({
            "t_ms": spaces.Box(0, limit_ms, shape=(), dtype=np.int64),
            "tof_mm": spaces.Box(0, max(TOF_OUT_OF_RANGE_MM.values()), shape=(n,),
                                 dtype=np.int32),
            "encoders": spaces.Box(-max_counts, max_counts, shape=(2,), dtype=np.int64),
            "button": spaces.Discrete(2),
        })
        self.action_space = spaces.Box(-PWM_MAX, PWM_MAX, shape=(2,), dtype=np.float64)
        self._ended = True
        self._renderer = None

    def _counts_per_wheel_rev(self) -> float:
        """From the built model (its gear ratio): the first episode's world is built now."""
        self.env.reset()
        return self.env._require_sim().counts_per_wheel_rev

    @staticmethod
    def _obs(observation: dict) -> dict:
        return {**observation, "button": int(observation["button"])}

    def _info(self) -> dict:
        sim = self.env._require_sim()
        return {"cell": self.env._cell(), "sim_time_s": sim.time_s, "touches": sim.touches}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(SEED_RANGE))
        self.env.reseed(seed)
        step = self.env.reset()
        self._ended = False
        return self._obs(step.observation), self._info()

    def step(self, action):
        if self._ended:
            raise RuntimeError("the episode has ended (or not begun): call reset() first")
        step = self.env.step(action)
        terminated = step.last() and step.discount == 0.0
        truncated = step.last() and not terminated
        self._ended = step.last()
        return (self._obs(step.observation), float(step.reward or 0.0), terminated, truncated,
                self._info())

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        import mujoco

        sim = self.env._require_sim()
        if self._renderer is None:
            try:
                self._renderer = mujoco.Renderer(sim.model, *RENDER_SIZE)
            except Exception as error:
                raise RuntimeError(
                    "rgb_array rendering needs an OpenGL context without a window: start "
                    f"Python with MUJOCO_GL=egl or MUJOCO_GL=osmesa ({error})") from None
        self._renderer.update_scene(sim.data, camera=self._top_view(sim))
        return self._renderer.render()

    def _top_view(self, sim):
        import mujoco

        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = sim.model.stat.center
        camera.distance = 1.6 * sim.model.stat.extent
        camera.azimuth, camera.elevation = 90.0, -90.0
        return camera

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def register_envs() -> None:
    """Register ``mousesim/Micromouse-v0`` (done on ``import mousesim``)."""
    register_gym_env()


register_envs()
