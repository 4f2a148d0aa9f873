import math

import numpy as np
import pytest

from ergoskel_common.params import build
from ergoskel_motor_sim.dc_motor import DcMotor, MotorParams, StopRamp

P = MotorParams()
N, KT, R, L = P.gear_ratio, P.kt_nm_per_a, P.resistance_ohm, P.inductance_h


def test_table1_interpretation():
    assert P.rotor_inertia_kg_m2 == pytest.approx(2.4530e-4, rel=1e-3)   # 13.41 oz.in^2
    assert P.damping_nm_s_per_rad == pytest.approx(2.2253e-5, rel=1e-3)  # 0.33 oz.in/krpm


def test_zoh_is_exact():
    m = DcMotor()
    a = math.exp(-R * P.sample_period_s / L)
    assert m._ad == pytest.approx(a, rel=1e-12)
    assert m._bv == pytest.approx((1 - a) / R, rel=1e-9)
    assert m._bw == pytest.approx(-(1 - a) * P.ke_v_s_per_rad / R, rel=1e-9)


def test_voltage_step_matches_first_order_solution():
    # A command the 10 V supply cannot reach holds the drive at +10 V: a voltage step.
    m = DcMotor(build(MotorParams, {'supply_voltage_v': 10.0}))
    got = np.array([m.step(1000.0, 0.0).current_a for _ in range(50)])
    t = np.arange(1, 51) * P.sample_period_s
    np.testing.assert_allclose(got, 10.0 / R * (1 - np.exp(-t * R / L)), rtol=1e-10)


def test_drive_is_deadbeat_when_not_saturated():
    m = DcMotor()
    m.step(1.0, 0.0)
    out = m.step(2.0, 0.0)
    assert out.current_a == pytest.approx(2.0, rel=1e-12)
    assert out.joint_torque_nm == pytest.approx(N * KT * 2.0)  # 13.884 N.m


def test_back_emf_of_the_wearers_hip():
    m = DcMotor()
    for _ in range(50):
        out = m.step(0.0, 1.0)  # hip flexing at 1 rad/s back-drives the motor at -60 rad/s
    assert out.motor_speed_rad_s == pytest.approx(-N)
    assert out.voltage_v == pytest.approx(-P.ke_v_s_per_rad * N)  # the drive cancels the EMF
    assert out.current_a == pytest.approx(0.0, abs=1e-9)
    assert out.joint_torque_nm == pytest.approx(N * P.damping_nm_s_per_rad * N)


def test_rotor_inertia_resists_acceleration():
    m = DcMotor()
    acc = 5.0  # rad/s^2 of hip extension
    for k in range(500):
        out = m.step(0.0, -acc * k * P.sample_period_s)
    # Reflected inertia N^2 J takes N^2 J acc from the joint (plus a little damping).
    expect = -N * N * P.rotor_inertia_kg_m2 * acc - N * P.damping_nm_s_per_rad * out.motor_speed_rad_s
    assert out.joint_torque_nm == pytest.approx(expect, rel=1e-3)


def test_supply_limits_voltage():
    m = DcMotor(build(MotorParams, {'supply_voltage_v': 24.0}))
    rng = np.random.default_rng(1)
    for i_cmd, w in zip(rng.uniform(-30, 30, 500), rng.uniform(-4, 4, 500)):
        assert abs(m.step(i_cmd, w).voltage_v) <= 24.0


def test_non_finite_inputs_are_safe():
    m = DcMotor()
    out = m.step(float('nan'), float('nan'))
    assert out.current_a == 0.0 and math.isfinite(out.joint_torque_nm)


def test_stop_ramp_goes_from_the_last_current_to_zero_in_stop_ramp_s():
    ramp = StopRamp(MotorParams(stop_ramp_s=0.005))  # 5 samples of 1 ms
    assert ramp.next() == 0.0  # not started: nothing to ramp
    ramp.start(8.0)
    assert [ramp.next() for _ in range(6)] == [6.4, 4.8, 3.2, 1.6, 0.0, 0.0]
    ramp.start(float('nan'))  # an unknown last current ramps from nothing
    assert ramp.next() == 0.0


def test_a_stop_ramp_keeps_the_voltage_within_the_supply_where_a_step_does_not():
    """Why the motor ramps when it stops following: 7 A to zero in one 1 ms sample needs
    L di/dt ~ 96 V, past the 48 V supply (and the supervisor's 46 V trip)."""
    def peak_voltage(currents):
        m = DcMotor()
        for _ in range(200):
            m.step(7.0, 0.0)
        return max(abs(m.step(i, 0.0).voltage_v) for i in currents)
    ramp = StopRamp(MotorParams())
    ramp.start(7.0)
    assert peak_voltage([0.0] * 5) >= 46.0
    assert peak_voltage([ramp.next() for _ in range(60)]) < 20.0
