"""The Gymnasium adapter keeps Gymnasium's conventions."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from mousesim import mazegen

gymnasium = pytest.importorskip("gymnasium")

ROOT = Path(__file__).resolve().parents[1]
SMALL = mazegen.generate(2, 5, 5)


def _fresh_python(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, **env})


def test_make_works_in_a_fresh_interpreter_after_import_mousesim(tmp_path):
    maze = tmp_path / "m.txt"
    from mousesim.maze import save

    save(SMALL, maze)
    done = _fresh_python(f"""
        import gymnasium, mousesim
        env = gymnasium.make("mousesim/Micromouse-v0", maze={str(maze)!r}, time_limit_s=0.1)
        obs, info = env.reset(seed=1)
        print(sorted(obs), info["cell"])
        """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("]")[0] == "['button', 'encoders', 't_ms', 'tof_mm'"
    # the module:id form needs no import at all
    done = _fresh_python(f"""
        import gymnasium
        env = gymnasium.make("mousesim.gym_env:mousesim/Micromouse-v0", maze={str(maze)!r})
        print(type(env.unwrapped).__name__)
        """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "MicromouseEnv"


def _env(**kwargs):
    import mousesim  # noqa: F401  (registers the id)

    return gymnasium.make("mousesim/Micromouse-v0", maze=SMALL, **kwargs)


def test_a_step_after_the_end_raises_until_reset():
    env = _env(time_limit_s=0.01).unwrapped  # five control periods
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    ends = [env.step(np.zeros(2))[3] for _ in range(5)]
    assert ends == [False] * 4 + [True]  # truncated at the time limit
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    env.reset()
    env.step(np.zeros(2))


def _episode_tof(env, seed=None, steps=60):
    env.reset(seed=seed)
    for _ in range(steps):
        obs, *_ = env.step(np.array([60.0, 60.0]))
    return obs["tof_mm"].tolist(), obs["encoders"].tolist()


def test_unseeded_resets_move_on_and_a_seeded_sequence_repeats():
    a, b = _env(time_limit_s=5.0).unwrapped, _env(time_limit_s=5.0).unwrapped
    first = [_episode_tof(a, seed=7), _episode_tof(a), _episode_tof(a)]
    again = [_episode_tof(b, seed=7), _episode_tof(b), _episode_tof(b)]
    assert first == again
    # the noise and the motor draw differ from one episode to the next
    assert first[0] != first[1] and first[1] != first[2]


def test_info_holds_the_true_cell_time_and_touches():
    env = _env(time_limit_s=1.0).unwrapped
    _, info = env.reset(seed=0)
    assert info == {"cell": SMALL.start, "sim_time_s": 0.0, "touches": 0}
    _, _, _, _, info = env.step(np.zeros(2))
    assert info["sim_time_s"] == pytest.approx(env.env.control_period_s)


def test_observation_bounds_are_finite_and_physical():
    from gymnasium.wrappers import FlattenObservation

    env = _env(time_limit_s=2.0)
    space = env.unwrapped.observation_space
    assert space["t_ms"].high == 2001
    counts_per_rev = env.unwrapped.env._require_sim().counts_per_wheel_rev
    assert space["encoders"].high[0] == pytest.approx(100 * 2.0 * counts_per_rev, rel=1e-6)
    flat = FlattenObservation(env)
    obs, _ = flat.reset(seed=0)
    assert flat.observation_space.contains(obs)
    assert np.all(np.isfinite(flat.observation_space.high))


@pytest.mark.parametrize("action", [["1", "2"], np.array([1 + 2j, 3]),
                                    np.ma.masked_array([1.0, 2.0], mask=[True, False]),
                                    [np.nan, 0.0], [300.0, 0.0], [1.0]])
def test_actions_that_are_not_two_real_duties_are_refused(action):
    env = _env(time_limit_s=1.0).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(action)
    assert env.env._require_sim().time_s == 0.0  # nothing stepped


def test_rgb_array_render_and_check_env_where_rendering_works():
    done = _fresh_python("""
        import gymnasium, mousesim, mujoco
        from gymnasium.utils.env_checker import check_env
        from mousesim import mazegen
        try:
            mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8)
        except Exception as error:
            print("NO-GL", error)
            raise SystemExit(0)
        env = gymnasium.make("mousesim/Micromouse-v0", maze=mazegen.generate(2, 5, 5),
                             render_mode="rgb_array", time_limit_s=0.5)
        check_env(env.unwrapped)
        env.reset(seed=0)
        frame = env.render()
        print(frame.shape, frame.dtype, int(frame.std() > 5))
        """, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    assert done.returncode == 0, done.stderr
    if done.stdout.startswith("NO-GL"):
        pytest.skip(f"no offscreen OpenGL here: {done.stdout.strip()}")
    # a 480x480 colour frame with something in it (the maze), not a blank
    assert done.stdout.split()[-5:] == ["(480,", "480,", "3)", "uint8", "1"]
