"""The dm_env environment, its Gymnasium adapter, and the firmware driving it."""

import math
import unittest

import numpy as np
import pytest
from dm_env import test_utils
from helpers import open_maze

from controllers.config import FirmwareConfig
from controllers.firmware import MouseFirmware
from controllers.wallmap import step as step_to
from mousesim import mazegen
from mousesim.env import MouseEnv, goal_quickly_reward
from mousesim.runner import geometry_for

SMALL = mazegen.generate(7, 5, 5)


class TestMouseEnvConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own conformance checks (specs, first/mid/last steps, resets)."""

    def make_object_under_test(self):
        return MouseEnv(open_maze(4, 4), time_limit_s=0.2)

    def test_specs_are_the_hal(self):
        env = MouseEnv(SMALL)
        spec = env.observation_spec()
        assert set(spec) == {"t_ms", "tof_mm", "encoders", "button"}
        assert spec["tof_mm"].shape == (3,) and spec["tof_mm"].maximum == 8190
        assert float(env.action_spec().minimum) == -255 and env.action_spec().shape == (2,)


def test_observation_is_what_the_firmware_sees():
    env = MouseEnv(SMALL, seed=2)
    step = env.reset()
    assert step.first()
    readings = env.readings(step.observation)
    assert readings.t_ms == 0 and readings.encoders == (0, 0)
    assert set(readings.tof_mm) == set(env.tof_names)
    step = env.step([60, 60])
    assert step.mid() and step.observation["t_ms"] == 2 and step.reward == 0.0


def test_bad_actions_are_refused_and_leave_the_simulation_alone():
    env = MouseEnv(SMALL)
    env.reset()
    before = env.step([0, 0]).observation["t_ms"]
    for bad, words in (([math.nan, 0], "finite"), ([300, 0], "-255..255"),
                       ([1, 2, 3], "shape"), ([[1, 2]], "shape")):
        with pytest.raises(ValueError, match=words):
            env.step(bad)
    assert env.step([0, 0]).observation["t_ms"] == before + 2


def test_seeded_reset_reproduces_the_run():
    env = MouseEnv(SMALL, seed=5)

    def trace():
        step, out = env.reset(), []
        for i in range(300):
            step = env.step([50 + i % 20, 60])
            out.append((tuple(step.observation["tof_mm"]), tuple(step.observation["encoders"])))
        return out

    first = trace()
    assert trace() == first
    env.reseed(6)
    assert trace() != first


def test_truth_is_opt_in_only():
    env = MouseEnv(SMALL)
    env.reset()
    with pytest.raises(PermissionError, match="cheat=True"):
        env.truth()
    cheating = MouseEnv(SMALL, cheat=True)
    cheating.reset()
    assert cheating.truth().cell == (0, 0)


def test_time_limit_truncates_and_touch_can_end():
    env = MouseEnv(open_maze(3, 3), time_limit_s=0.1)
    env.reset()
    steps = [env.step([0, 0]) for _ in range(60)]
    ends = [i for i, s in enumerate(steps) if s.last()]
    assert ends == [49]  # 0.1 s of 2 ms periods
    assert steps[49].discount == 1.0  # a truncation, not a termination
    assert steps[50].first()  # stepping on after the end starts a new episode
    env = MouseEnv(open_maze(3, 3), end_on_touch=True, reward_fn=goal_quickly_reward)
    env.reset()
    step = None
    for _ in range(4000):
        step = env.step([80, 80])  # into the north wall
        if step.last():
            break
    assert step.last() and step.discount == 0.0 and step.reward < -4


def test_the_firmware_drives_the_env_to_the_goal():
    env = MouseEnv(SMALL, seed=1, cheat=True)
    step = env.reset()
    firmware = MouseFirmware(FirmwareConfig(geometry=geometry_for(env._sim, SMALL)))
    while not step.last():
        command = firmware.loop(env.readings(step.observation))
        step = env.step([command.pwm_left, command.pwm_right])
    assert step.discount == 0.0  # terminated: it reached the goal
    assert env.truth().cell in SMALL.goals and env.touches == 0
    # the firmware counts a cell entered a little past its edge: it is entering the goal
    t = firmware.telemetry()
    heading = "NESW".index(t.heading)
    assert t.cell in SMALL.goals or step_to(t.cell, heading) in SMALL.goals


def test_gymnasium_adapter():
    gymnasium = pytest.importorskip("gymnasium")
    from gymnasium.utils.env_checker import check_env

    import mousesim.gym_env  # noqa: F401  (registers the id)

    env = gymnasium.make("mousesim/Micromouse-v0", maze=SMALL, time_limit_s=0.5)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert set(obs) == {"t_ms", "tof_mm", "encoders", "button"}
    obs, reward, terminated, truncated, info = env.step(np.array([40.0, 40.0]))
    assert reward == 0.0 and not terminated and not truncated
    a, _ = env.reset(seed=4)
    b, _ = env.reset(seed=4)
    assert all(np.array_equal(a[k], b[k]) for k in a)
