"""A MEMS gyro on the mouse's yaw axis, as the part reports it.

Each control period the part gives the yaw rate plus its zero-rate offset (drawn
within ``gyro_bias_dps`` at power-on, then wandering as a random walk) plus white
noise (its noise density over the bandwidth of a sample each control period),
quantised to its least significant bit and clipped to its full scale. Figures of an
ST LSM6DSV at +-2000 dps (Luxonis's characterisation of the part: 70 mdps/LSB,
2.8 mdps/sqrt(Hz) typical noise density) are the defaults; models/README.md.
"""

from __future__ import annotations

import math

import numpy as np

MDPS_PER_RAD_S = 180_000 / math.pi
FULL_SCALE_MDPS = 2_000_000


class Gyro:
    """The yaw-rate part, with its own draws."""

    def __init__(self, *, noise_mdps_rthz: float, bias_dps: float, bias_walk_dps_rts: float,
                 lsb_mdps: float, period_s: float, rng: np.random.Generator):
        self.lsb_mdps = lsb_mdps
        self._rng = rng
        self.noise_mdps = noise_mdps_rthz * math.sqrt(1 / (2 * period_s))
        """Standard deviation of one sample's noise: the density over half the rate."""
        self.bias_mdps = 1000 * bias_dps * (2 * float(rng.random()) - 1)
        """The zero-rate offset now (mdps)."""
        self._walk_mdps = 1000 * bias_walk_dps_rts * math.sqrt(period_s)

    def read(self, yaw_rate_rad_s: float) -> int:
        """The part's reading (whole mdps, a multiple of its LSB) of this yaw rate."""
        rng = self._rng
        self.bias_mdps += self._walk_mdps * float(rng.standard_normal())
        value = (yaw_rate_rad_s * MDPS_PER_RAD_S + self.bias_mdps
                 + self.noise_mdps * float(rng.standard_normal()))
        value = max(-FULL_SCALE_MDPS, min(FULL_SCALE_MDPS, value))
        return round(round(value / self.lsb_mdps) * self.lsb_mdps)
