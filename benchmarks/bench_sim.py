"""Simulator cost: world build time, raw mj_step, and the sensor and motor models.

Run: python benchmarks/bench_sim.py   (writes the "simulator" section of BENCHMARKS.md)

All figures are medians over repeats in one process, so that their ratios
hold on a shared, noisy machine.
"""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, median_time, no_options, write_section  # noqa: E402

from controllers.hal import Command  # noqa: E402
from mousesim import mazegen, world  # noqa: E402
from mousesim.sim import SimConfig, Simulator, ToFConfig  # noqa: E402

REPEATS = 7
PERIODS = 2000  # control periods per repeat (4 s simulated)


def main() -> None:
    no_options(__doc__)
    maze16 = mazegen.generate(1, 16)
    maze32 = mazegen.generate(1, 32)
    build16 = median_time(lambda: world.build(maze16), 21)
    build32 = median_time(lambda: world.build(maze32), 21)

    rows = []
    for label, config in (
        ("3 ToF (front, left, right), 1 ray", SimConfig()),
        ("5 ToF, 5-ray cones", SimConfig(tof=ToFConfig(
            sensors=("front", "left", "right", "front_left", "front_right"), rays=5))),
    ):
        sim = Simulator(maze16, config, seed=1)
        k = config.steps_per_control
        command = Command(pwm_left=40, pwm_right=42)

        def closed(sim=sim, command=command):
            for _ in range(PERIODS):
                sim.step(command)

        def raw(m=sim.model, d=sim.data, steps=PERIODS * k):
            mujoco.mj_step(m, d, steps)

        t_sim = median_time(closed, REPEATS)
        sim.reset()
        # the same motors' voltages, so that raw mj_step simulates the same driving
        sim.data.ctrl[:] = [sim._volts_per_pwm[0] * 40, sim._volts_per_pwm[1] * 42]
        t_raw = median_time(raw, REPEATS)
        rows.append((label, t_raw / (PERIODS * k) * 1e6, t_sim / PERIODS * 1e6,
                     (t_sim - t_raw) / PERIODS * 1e6, t_sim / t_raw, k / t_sim * PERIODS))

    # the model with MuJoCo's own rangefinders, all five, cast every physics step
    with_rf = world.build(maze16)
    d = mujoco.MjData(with_rf.model)
    mujoco.mj_resetDataKeyframe(with_rf.model, d, 0)
    d.ctrl[:] = 2.0
    t_rf = median_time(lambda: mujoco.mj_step(with_rf.model, d, PERIODS * 2), REPEATS)

    body = [
        "## Simulator (`python benchmarks/bench_sim.py`)",
        "",
        f"Machine: {machine()}. Medians of {REPEATS} repeats of {PERIODS} control periods "
        f"(2 ms, {SimConfig().steps_per_control} physics steps of 1 ms each) in a generated 16x16 "
        "world.",
        "",
        "| sensors | raw `mj_step` (µs) | `Simulator.step` per period (µs) "
        "| sensor + motor models per period (µs) | step / raw | physics steps/s |",
        "|---|---|---|---|---|---|",
    ]
    for label, raw_us, step_us, extra_us, ratio, sps in rows:
        body.append(f"| {label} | {raw_us:.1f} | {step_us:.1f} | {extra_us:.1f} | "
                    f"{ratio:.2f} | {sps:,.0f} |")
    body += [
        "",
        f"- Raw `mj_step` on the exported world with all five MuJoCo rangefinders cast every "
        f"step: {t_rf / (PERIODS * 2) * 1e6:.1f} µs (the simulator casts its rays only at a "
        "ranging instead).",
        f"- World build (MjSpec to MjModel): 16x16 {build16 * 1e3:.1f} ms, "
        f"32x32 {build32 * 1e3:.1f} ms (medians of 21).",
        "- Aim: the sensor and motor models add no more than 20% to raw `mj_step` at the "
        "default rates (the `step / raw` column, first row).",
    ]
    write_section("simulator", "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
