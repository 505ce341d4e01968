"""mousesim: a MuJoCo micromouse simulator driven by real firmware logic."""

__version__ = "0.1.0"
