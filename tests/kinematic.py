"""A kinematic stand-in for the simulator: readings from geometry, no physics.

Wheels follow PWM through a first-order lag; ToF rays are cast against the
maze's wall boxes; encoders count wheel angle. Enough to drive the firmware's
FSM through whole missions in pure Python, independently of MuJoCo.
"""

import math

from controllers.hal import Readings

CELL, WALL = 0.18, 0.012
WHEEL_R, TRACK, COUNTS_PER_REV = 0.016, 0.074, 240
FRONT_X, SIDE_X, SIDE_Y = 0.060, 0.034, 0.028
PWM_PER_RAD_S, DEAD_BAND, LAG_S = 2.6, 22, 0.04
OUT_OF_RANGE = (8190, 255)
CALIBRATION = {"speed_offset_pwm": DEAD_BAND, "pwm_per_wheel_rad_s": PWM_PER_RAD_S}
"""This mouse's motor calibration, for the firmware that drives it: its motors are its
own, not the model's (whose line tests/test_speed_limits.py measures)."""


class KinematicMouse:
    def __init__(self, maze, dt=0.002, motor_factors=(1.0, 1.0), track_m=TRACK):
        self.maze, self.dt = maze, dt
        self.motor_factors = motor_factors
        """Each motor's drive factor, on the duty it is given (as the simulator's)."""
        self.track_m = track_m
        """The wheels' effective spacing, which the firmware takes to be TRACK."""
        self.x, self.y, self.yaw = 0.5 * CELL, 0.5 * CELL, math.pi / 2
        self.w = [0.0, 0.0]  # wheel speeds (rad/s)
        self.angle = [0.0, 0.0]
        self.t = 0.0
        self.button_until = -1.0
        self.boxes = self._boxes()
        self._tof = {}
        self._next_tof = 0.0
        self._window_start_mm = {}
        """Each sensor's distance when its ranging window began (the last ranging)."""

    def _boxes(self):
        boxes = []
        for y, row in enumerate(self.maze.horizontal):
            for x, wall in enumerate(row):
                if wall:
                    boxes.append((x * CELL - WALL / 2, y * CELL - WALL / 2,
                                  (x + 1) * CELL + WALL / 2, y * CELL + WALL / 2))
        for x, col in enumerate(self.maze.vertical):
            for y, wall in enumerate(col):
                if wall:
                    boxes.append((x * CELL - WALL / 2, y * CELL - WALL / 2,
                                  x * CELL + WALL / 2, (y + 1) * CELL + WALL / 2))
        return boxes

    def ray(self, ox, oy, dx, dy):
        best = math.inf
        for x0, y0, x1, y1 in self.boxes:
            tmin, tmax = 0.0, math.inf
            hit = True
            for o, d, lo, hi in ((ox, dx, x0, x1), (oy, dy, y0, y1)):
                if abs(d) < 1e-12:
                    if not lo <= o <= hi:
                        hit = False
                        break
                    continue
                a, b = (lo - o) / d, (hi - o) / d
                tmin, tmax = max(tmin, min(a, b)), min(tmax, max(a, b))
            if hit and tmin <= tmax:
                best = min(best, tmin)
        return best

    def _sensor(self, fx, fy, angle, max_m, code):
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        ox, oy = self.x + c * fx - s * fy, self.y + s * fx + c * fy
        d = self.ray(ox, oy, math.cos(self.yaw + angle), math.sin(self.yaw + angle))
        return code if d > max_m else round(d * 1000)

    def step(self, command):
        for i, pwm in enumerate((command.pwm_left, command.pwm_right)):
            duty = self.motor_factors[i] * abs(pwm)
            drive = max(0.0, duty - DEAD_BAND) / PWM_PER_RAD_S * math.copysign(1, pwm)
            self.w[i] += (drive - self.w[i]) * self.dt / LAG_S
            self.angle[i] += self.w[i] * self.dt
        v = WHEEL_R * (self.w[0] + self.w[1]) / 2
        self.yaw += WHEEL_R * (self.w[1] - self.w[0]) / self.track_m * self.dt
        self.x += v * math.cos(self.yaw) * self.dt
        self.y += v * math.sin(self.yaw) * self.dt
        self.t += self.dt
        return self.readings()

    def readings(self):
        if self.t >= self._next_tof:
            self._next_tof = self.t + 0.025
            now = {
                "front": self._sensor(FRONT_X, 0, 0, 2.0, 8190),
                "left": self._sensor(SIDE_X, SIDE_Y, math.pi / 2, 0.2, 255),
                "right": self._sensor(SIDE_X, -SIDE_Y, -math.pi / 2, 0.2, 255),
            }
            # as the parts do, each reading averages over its ranging window: the
            # distance at the window's middle, between its start's and its end's
            self._tof = {name: round((self._window_start_mm.get(name, mm) + mm) / 2)
                         if mm not in OUT_OF_RANGE and self._window_start_mm.get(name)
                         not in OUT_OF_RANGE else mm for name, mm in now.items()}
            self._window_start_mm = now
        counts = tuple(math.floor(a * COUNTS_PER_REV / (2 * math.pi)) for a in self.angle)
        return Readings(t_ms=round(self.t * 1000), tof_mm=dict(self._tof), encoders=counts,
                        button=self.t < self.button_until)

    @property
    def cell(self):
        return (math.floor(self.x / CELL), math.floor(self.y / CELL))


def geometry(maze):
    from controllers.firmware import Geometry

    return Geometry(maze_width=maze.width, maze_height=maze.height, start=maze.start,
                    goals=maze.goals, cell_m=CELL, wall_thickness_m=WALL, wheel_radius_m=WHEEL_R,
                    track_m=TRACK, counts_per_wheel_rev=COUNTS_PER_REV, front_sensor_x_m=FRONT_X,
                    side_sensor_x_m=SIDE_X, side_sensor_y_m=SIDE_Y, motor_lag_s=LAG_S,
                    turn_lag_s=LAG_S)


def firmware_config(maze, **changes):
    """The firmware's config for this mouse on ``maze``: its geometry and its motor
    calibration, with ``changes`` (a ``geometry`` among them replacing its own)."""
    from controllers.firmware import FirmwareConfig

    return FirmwareConfig(**{"geometry": geometry(maze), **CALIBRATION, **changes})
