"""The drivetrain as built: battery sag, motor currents, wheels of unequal size, uneven
gearbox drag and backlash; each checked against its own physics."""

import math

import pytest
from helpers import open_maze, run_pwm

from controllers.hal import PWM_MAX, Command
from mousesim.sim import SimConfig, Simulator

N20_STALL_A_AT_6V = 0.36  # datasheet class of an N20 6 V motor


def test_the_winding_draws_the_datasheet_stall_current():
    sim = Simulator(open_maze(), SimConfig(motor_mismatch=0.0, battery_voltage=6.0))
    sim.step(Command(PWM_MAX, PWM_MAX))  # the first period: the wheels at rest
    assert sim.motor_currents[0] == pytest.approx(N20_STALL_A_AT_6V, rel=0.01)
    # the torque line is the effective resistance's: the gearbox passes 16.7 / 25.7 of
    # the winding's torque, about 65%, an N20 spur gearbox's efficiency
    effective = float(sim.model.actuator_gainprm[sim._actuators[0], 0])
    assert 0.6 < sim.config.winding_resistance_ohm / effective < 0.7


def test_the_half_size_mouse_s_smaller_motors_draw_less_current():
    """Its motors give an eighth of the classic torque at the same speed: the winding
    draws an eighth of the current, and the gearbox passes the same share of it."""
    shares = []
    for scale, stall_a in (("classic", N20_STALL_A_AT_6V), ("halfsize", N20_STALL_A_AT_6V / 8)):
        sim = Simulator(open_maze(), SimConfig(motor_mismatch=0.0, battery_voltage=6.0,
                                               scale=scale))
        sim.step(Command(PWM_MAX, PWM_MAX))
        assert sim.motor_currents[0] == pytest.approx(stall_a, rel=0.01)
        # the winding's torque at the wheel against what the actuator applied there
        # (at the period's end: the wheel has begun to turn, a little back-EMF)
        winding_torque = sim._emf_v_per_rad_s * sim.motor_currents[0]
        shares.append(float(sim.data.qfrc_actuator[sim._wheel_dof[0]]) / winding_torque)
    assert shares[0] == pytest.approx(shares[1], rel=0.05)
    assert 0.6 < shares[0] < 0.7


def test_the_battery_sags_under_load_and_the_top_speed_with_it():
    stiff = Simulator(open_maze(), SimConfig(motor_mismatch=0.0))
    soft = Simulator(open_maze(), SimConfig(motor_mismatch=0.0, battery_resistance_ohm=2.0))
    for sim in (stiff, soft):
        run_pwm(sim, 200, 200, 0.6)
    # the sag as the battery's own law gives it, from the currents drawn
    drawn = sum(200 / PWM_MAX * i for i in soft.motor_currents)
    assert soft.supply_v == pytest.approx(7.4 - 2.0 * drawn, rel=1e-9)
    assert stiff.supply_v == 7.4 and soft.supply_v < 7.4 - 0.02
    # each current is the winding's law at the wheel's speed (taken at the start of the
    # period: the speed now is a period on)
    emf = soft._emf_v_per_rad_s * soft.truth().wheel_speed[0]
    assert soft.motor_currents[0] == pytest.approx((200 / PWM_MAX * soft.supply_v - emf) / 16.7,
                                                   rel=0.03)
    # the top speed falls with the voltage: as the motor model predicts at the sagged one
    slow, fast = soft.truth().wheel_speed[0], stiff.truth().wheel_speed[0]
    ratio = (soft.supply_v / 7.4)
    assert slow < fast
    assert slow == pytest.approx(soft.predicted_wheel_speed(round(200 * ratio)), rel=0.03)


def test_wheels_of_unequal_size_curve_a_straight():
    """Equal motors at equal PWM: the larger wheel covers more ground, and the mouse
    turns away from it by distance x (r_right - r_left) / (r x track) radians."""
    for seed in range(6):
        sim = Simulator(open_maze(), SimConfig(motor_mismatch=0.0, wheel_radius_spread=0.004),
                        seed=seed)
        left, right = (sim.model.geom(f"wheel_{s}_tyre").size[0] for s in ("left", "right"))
        if abs(right - left) > 0.004 * 0.016:
            break
    assert abs(left / 0.016 - 1) <= 0.004 and abs(right / 0.016 - 1) <= 0.004
    start = sim.truth()
    run_pwm(sim, 120, 120, 1.5)
    end = sim.truth()
    distance = math.hypot(end.x - start.x, end.y - start.y)
    expected = distance * (right - left) / ((left + right) / 2 * sim.track)
    assert end.yaw - start.yaw == pytest.approx(expected, rel=0.3)


def test_gearbox_drag_differs_by_motor_within_its_bound():
    nominal = Simulator(open_maze()).model.dof_frictionloss
    drags = set()
    for seed in range(4):
        sim = Simulator(open_maze(), SimConfig(gearbox_drag_spread=0.2, motor_mismatch=0.0),
                        seed=seed)
        for side in (0, 1):
            dof = sim._wheel_dof[side]
            factor = sim.model.dof_frictionloss[dof] / nominal[dof]
            assert 0.8 <= factor <= 1.2
            drags.add(round(factor, 6))
        # a motor of more drag needs more PWM to start: its dead band
        pwm_to_start = [next(p for p in range(PWM_MAX) if sim.predicted_wheel_speed(p, side))
                        for side in (0, 1)]
        dof = sim._wheel_dof
        drag = [sim.model.dof_frictionloss[dof[side]] for side in (0, 1)]
        assert (pwm_to_start[0] - pwm_to_start[1]) * (drag[0] - drag[1]) >= 0
    assert len(drags) == 8


def test_backlash_shifts_the_encoder_when_the_drive_reverses():
    """Below the dead band the wheel does not move; reversing the drive turns the motor
    shaft, and its encoder, across the gearbox's play."""
    sim = Simulator(open_maze(), SimConfig(backlash_deg=6.0))
    sim.step(Command(1, 1))
    forward = sim.encoder_counts()
    sim.step(Command(-1, -1))
    back = sim.encoder_counts()
    play_counts = math.radians(6.0) * sim.counts_per_wheel_rev / (2 * math.pi)  # 4 counts
    assert forward[0] - back[0] == pytest.approx(play_counts, abs=1)
    assert Simulator(open_maze()).encoder_counts() == Simulator(
        open_maze(), SimConfig(backlash_deg=6.0)).encoder_counts()  # no drive yet: no shift


def test_the_builder_knows_the_wheels_size_ratio_to_a_calibration():
    for seed in range(5):
        sim = Simulator(open_maze(), SimConfig(wheel_radius_spread=0.004), seed=seed)
        left, right = (sim.model.geom(f"wheel_{s}_tyre").size[0] for s in ("left", "right"))
        assert sim.calibrated_wheel_ratio == pytest.approx(right / left, abs=2.5e-4)
    assert Simulator(open_maze()).calibrated_wheel_ratio == 1.0


def test_the_drive_report_holds_the_supply_and_the_currents():
    from mousesim.drive import drive

    report = drive(open_maze(), (PWM_MAX, PWM_MAX), 0.2,
                   SimConfig(motor_mismatch=0.0, battery_resistance_ohm=0.5))
    first = report["motor_current_a"][0]
    # at rest both windings draw V / R, and the supply sags by R_b times their sum
    supply = 7.4 / (1 + 0.5 / 16.7 * 2)
    assert report["supply_v"][0] == pytest.approx(supply)
    assert first == pytest.approx([supply / 16.7] * 2)
    # spinning up, the back-EMF takes the current down and the supply back up
    assert report["motor_current_a"][-1][0] < first[0] / 2
    assert report["supply_v"][-1] > report["supply_v"][0]
    assert report["wheel_radius_m"] == [0.016, 0.016]
