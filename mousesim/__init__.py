"""mousesim: a MuJoCo micromouse simulator driven by real firmware logic.

Importing it registers the Gymnasium environment ``mousesim/Micromouse-v0``
when Gymnasium is installed (``pip install "mousesim[rl]"``).
"""

import sys

__version__ = "0.1.0"

GYM_ENV_ID = "mousesim/Micromouse-v0"
GYM_ENTRY_POINT = "mousesim.gym_env:MicromouseEnv"


def register_gym_env() -> None:
    """Gymnasium 1.x loads no plugins by itself: the id exists once mousesim is imported."""
    try:
        import gymnasium
    except ImportError:
        return
    if GYM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ENV_ID, entry_point=GYM_ENTRY_POINT)


def _is_the_command_line() -> bool:
    """True while ``python -m mousesim`` starts: it needs no Gymnasium, and a Ctrl-C in
    its first tenth of a second must reach the command line's own handling."""
    argv = getattr(sys, "orig_argv", [])
    return "-m" in argv and argv[argv.index("-m") + 1:][:1] == ["mousesim"]


if not _is_the_command_line():
    register_gym_env()
