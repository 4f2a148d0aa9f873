import math

import control
import numpy as np
import pytest

from ergoskel_common.params import ParamError, build
from ergoskel_control.pid import Pid, PidParams
from ergoskel_motor_sim.dc_motor import MotorParams


def make(**kw):
    return Pid(build(PidParams, kw))


def test_proportional_and_integral_by_hand():
    pid = make(kp=0.5, ki=10.0, kd=0.0)
    # u[k] = kp e + ki dt sum_{j<k} e[j]: with e = 2 N.m, 1.0, then 1.02, 1.04 A
    assert [pid.step(2.0, 0.0) for _ in range(3)] == pytest.approx([1.0, 1.02, 1.04])


def test_output_is_clipped():
    pid = make(kp=1.0, ki=0.0, current_limit_a=5.0)
    assert pid.step(100.0, 0.0) == 5.0
    assert pid.step(-100.0, 0.0) == -5.0


def test_no_derivative_kick_on_setpoint_step():
    pid = make(kp=0.1, ki=0.0, kd=0.001)
    pid.step(0.0, 3.0)
    assert pid.step(50.0, 3.0) == pytest.approx(0.1 * 47.0)  # setpoint jump: no D term
    # a jump of the measurement does act through D: -kd * dy / (tf + dt)
    expected = 0.1 * 37.0 - 0.001 * 10.0 / (0.005 + 0.001)
    assert pid.step(50.0, 13.0) == pytest.approx(expected)


def test_windup_recovery():
    def samples_saturated_after_release(antiwindup_tau_s):
        pid = make(kp=0.05, ki=50.0, current_limit_a=2.0, antiwindup_tau_s=antiwindup_tau_s)
        for _ in range(1000):  # 1 s against a torque the motor cannot reach
            pid.step(100.0, 0.0)
        n = 0
        while pid.step(0.0, 5.0) >= 2.0 and n < 100000:  # the demand drops
            n += 1
        return n

    with_aw = samples_saturated_after_release(PidParams().antiwindup_tau_s)
    without = samples_saturated_after_release(1e3)  # back-calculation all but off
    assert with_aw <= 20           # out of saturation within 20 ms
    assert without > 100 * with_aw  # a charged integrator holds it for seconds


def test_antiwindup_faster_than_a_sample_is_refused():
    with pytest.raises(ParamError, match='antiwindup_tau_s') as err:
        build(PidParams, {'antiwindup_tau_s': 0.0005})
    # The refusal says what to set: at 1 kHz a 0.5 ms constant needs 1 ms, or 2 kHz.
    assert 'set pid.antiwindup_tau_s to 0.001 s or more' in str(err.value)
    assert 'run at 2000 Hz or faster' in str(err.value)


def test_gain_changes_are_bumpless():
    pid = make(kp=0.1, ki=80.0, kd=0.002)
    for k in range(200):
        pid.step(40.0, 40.0 * (1 - math.exp(-k / 30)))
    y = 40.0 * (1 - math.exp(-200 / 30))
    twin = make(kp=0.1, ki=80.0, kd=0.002)
    twin.__dict__.update({k: v for k, v in pid.__dict__.items() if k != 'params'})
    expected = twin.step(40.0, y)  # next output with the old gains
    pid.set_params({'kp': 0.3, 'ki': 20.0, 'kd': 0.004})
    assert pid.step(40.0, y) == pytest.approx(expected, abs=1e-9)


def test_refused_change_changes_nothing():
    pid = make(kp=0.1)
    before = pid.params
    with pytest.raises(ParamError, match='kp: -1.0 is below its minimum'):
        pid.set_params({'kp': -1.0})
    assert pid.params is before


def test_non_finite_input_commands_zero_and_holds_state():
    pid = make(kp=0.1, ki=10.0)
    a = pid.step(10.0, 0.0)
    assert pid.step(float('nan'), 0.0) == 0.0
    assert pid.step(10.0, float('inf')) == 0.0
    assert pid.step(10.0, 0.0) == pytest.approx(a + 10.0 * 0.001 * 10.0)


def test_default_loop_is_stable_with_margin():
    # The loop as the graph runs it: PI on e[k] = r[k] - y[k-1], the drive reaching the
    # commanded current within the sample, y = N Kt i.
    p, m = PidParams(), MotorParams()
    dt = p.sample_period_s
    z = control.tf([1, 0], [1], dt)
    loop = (p.kp + p.ki * dt / (z - 1)) * (m.gear_ratio * m.kt_nm_per_a) / z
    poles = control.poles(control.feedback(loop, 1))
    assert np.all(np.abs(poles) < 0.9)
    _, pm, _, wc = control.margin(loop)
    assert pm > 60.0
    assert wc / (2 * math.pi) > 50.0  # torque bandwidth above 50 Hz, far above a lift's 1 Hz


def test_the_integrator_tracks_the_current_the_drive_really_got():
    # Setpoint 0, measurement 5 N.m: e = -5 for 2 s while the supervisor holds the drive at
    # 0 A. Without tracking the integrator winds to the -12 A limit; with it, the output
    # settles where integration and tracking balance: u = applied + tau_aw * ki * e
    # = 0 + 0.002 * 80 * (-5) = -0.8 A.
    free, tracked = Pid(), Pid()
    u_free = u_tracked = 0.0
    for _ in range(2000):
        u_free = free.step(0.0, 5.0)
        u_tracked = tracked.step(0.0, 5.0, applied_a=0.0)
    assert u_free == -12.0
    assert u_tracked == pytest.approx(-0.8, abs=1e-9)


def test_tracking_changes_nothing_when_the_command_went_through():
    a, b = Pid(), Pid()
    u_prev = None
    for k in range(300):
        sp, meas = 30.0 * math.sin(k / 40.0), 25.0 * math.sin((k - 3) / 40.0)
        ua = a.step(sp, meas)
        ub = b.step(sp, meas, u_prev)
        assert ua == ub                                   # bit for bit
        u_prev = ub
