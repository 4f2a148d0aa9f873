"""The supervisor on numbers worked out by hand (defaults: 80 N.m, 1500 N.m/s, 6.942 N.m/A)."""

import math

import numpy as np
import pytest

from ergoskel_common.params import ParamError, build
from ergoskel_control.safety import (ARMED, ESTOPPED, STOPPED, Fault, FrozenRun, SafetyParams,
                                     Supervisor, frozen_flag, frozen_flags, reading_faults)

P = SafetyParams()
T0 = 1_000_000_000
DT_NS = 1_000_000
UP = 0.0          # torso upright
BENT = 0.6        # rad, mid-lift


def run(sup, commands, faults=0, torso=BENT, t0=T0):
    """Step ``sup`` over ``commands`` (A); ``faults`` an int or one per command."""
    faults = [faults] * len(commands) if isinstance(faults, int) else faults
    return np.array([sup.step(t0 + k * DT_NS, c, f, torso)
                     for k, (c, f) in enumerate(zip(commands, faults))])


def test_limits_derive_from_torque_and_current():
    # 80 N.m / (0.1157 N.m/A * 60) = 11.524 A, below the 12 A current limit.
    assert P.current_limit_a == pytest.approx(80.0 / 6.942, rel=1e-12)
    assert P.current_limit_a == pytest.approx(11.524, abs=1e-3)
    # 1500 N.m/s / 6.942 N.m/A = 216.08 A/s; the stop ramp 11.524 A / 0.1 s = 115.2 A/s.
    assert P.rate_a_per_s == pytest.approx(216.08, abs=0.01)
    assert P.stop_rate_a_per_s == pytest.approx(115.24, abs=0.01)
    assert P.zero_within_s == pytest.approx(0.12)


def test_a_command_within_limits_passes_unchanged():
    cmd = 5.0 * np.sin(np.linspace(0, math.pi, 2000))  # peak rate 5*pi/2 A/s, far below 216
    out = run(Supervisor(), cmd)
    np.testing.assert_array_equal(out, cmd)


def test_a_step_is_rate_limited_then_clipped():
    out = run(Supervisor(), [50.0] * 100)
    assert out[0] == pytest.approx(0.21608, abs=1e-5)          # one sample of 216.08 A/s
    assert np.all(np.diff(out) <= P.rate_a_per_s * 1e-3 + 1e-12)
    assert out[-1] == pytest.approx(P.current_limit_a)        # reached after 54 samples
    assert np.argmax(out >= P.current_limit_a) == 53


def test_a_fault_ramps_to_zero_within_the_stop_ramp_and_latches():
    sup = Supervisor()
    run(sup, [50.0] * 100)                                    # at the 11.524 A limit
    faults = [int(Fault.NON_FINITE)] * 5 + [0] * 200
    out = run(sup, [50.0] * 205, faults, t0=T0 + 100 * DT_NS)
    assert sup.state == STOPPED
    assert out[0] == pytest.approx(P.current_limit_a - P.stop_rate_a_per_s * 1e-3)
    first_zero = int(np.argmax(out == 0.0))
    assert first_zero <= 100                                  # 0.1 s at 1 kHz, +1 rounding
    assert np.all(out[first_zero:] == 0.0)                    # latched: the fault cleared at 5
    assert [e.kind for e in sup.events] == ['trip']
    assert 'NaN' in sup.events[0].message


def test_rearm_is_refused_while_bent_or_faulty_then_ramps_back_in():
    sup = Supervisor(build(SafetyParams, {'auto_rearm_s': 0.0}))
    run(sup, [3.0] * 10, int(Fault.SATURATED))
    ok, why = sup.rearm(T0)
    assert not ok and 'saturated' in why                      # the last sample still faulty
    run(sup, [3.0] * 10, 0, torso=BENT)
    ok, why = sup.rearm(T0)
    assert not ok and 'upright' in why
    run(sup, [3.0] * 10, 0, torso=UP)
    assert sup.rearm(T0) == (True, 're-armed')
    out = run(sup, [3.0] * 30, 0, torso=UP)
    assert out[0] == pytest.approx(0.21608, abs=1e-5)         # no jump on re-arm
    assert out[-1] == 3.0
    assert [e.kind for e in sup.events] == ['trip', 'rearm_refused', 'rearm_refused', 'rearm']


def test_auto_rearm_after_one_second_upright_but_never_after_an_estop():
    sup = Supervisor()
    run(sup, [0.0] * 5, int(Fault.STALE_INPUT), torso=UP)
    out = run(sup, [1.0] * 1100, 0, torso=UP, t0=T0 + 5 * DT_NS)
    assert np.all(out[:1000] == 0.0) and out[-1] == 1.0       # sound from 0; 1.0 s later
    assert sup.events[-1].kind == 'rearm' and sup.state == ARMED

    sup.estop(T0 + 2 * 10 ** 9)
    out = run(sup, [1.0] * 3000, 0, torso=UP, t0=T0 + 2 * 10 ** 9)
    assert sup.state == ESTOPPED and out[-1] == 0.0
    assert sup.rearm(T0 + 5 * 10 ** 9)[0] and sup.state == ARMED


def test_flexing_current_is_cut_when_upright_only():
    assert run(Supervisor(), [-1.0])[0] == pytest.approx(-0.21608, abs=1e-5)
    sup = Supervisor()
    run(sup, [-11.0] * 60, 0, torso=BENT)                     # flexing mid-lift: allowed
    assert sup.current_a == -11.0
    out = run(sup, [-11.0] * 3, 0, torso=UP)
    np.testing.assert_array_equal(out, -P.max_upright_flexing_a)   # cut at once, toward 0


@pytest.mark.parametrize('meas, fault', [((12.8, 0.0, 0.0), Fault.OVER_CURRENT),
                                         ((0.0, -46.5, 0.0), Fault.OVER_VOLTAGE),
                                         ((0.0, 0.0, 381.0), Fault.OVER_SPEED),
                                         ((math.nan, 0.0, 0.0), Fault.NON_FINITE)])
def test_the_drive_answer_trips_the_supervisor(meas, fault):
    sup = Supervisor()
    assert sup.step(T0, 1.0, 0, BENT, *meas) == 0.0
    assert sup.latched == fault


def test_over_current_allows_five_percent_and_a_tenth_of_an_amp():
    sup = Supervisor()
    sup.step(T0, 1.0, 0, BENT, 12.0 * 1.05 + 0.09)
    assert sup.latched == 0


def test_a_non_finite_command_gives_zero_and_trips():
    sup = Supervisor()
    assert sup.step(T0, math.nan, 0, BENT) == 0.0
    assert sup.latched == Fault.COMMAND_INVALID


def test_reading_faults_flag_each_implausible_reading():
    n = 9
    v = np.full((n, 4), 1.0)
    f = np.full((n, 4), 100.0)
    sat = np.zeros((n, 4), dtype=bool)
    total, cop = np.full(n, 560.0), np.full(n, 0.12)
    torso, hip, rate = np.full(n, 0.5), np.full(n, 0.6), np.full(n, 1.0)
    age_i, age_j = np.zeros(n), np.zeros(n)
    v[1, 2] = math.nan
    torso[2] = math.radians(125.0)
    rate[3] = -8.5
    v[4, 0] = -0.2
    sat[5, 3] = True
    cop[6] = 0.30
    age_j[7] = 0.021
    total[8], cop[8] = 10.0, math.nan      # unloaded foot: COP undefined, not a fault
    bits = reading_faults(P, voltage_v=v, force_n=f, saturated=sat, total_force_n=total,
                          cop_m=cop, torso_rad=torso, hip_rad=hip, hip_rate_rad_s=rate,
                          insole_age_s=age_i, joints_age_s=age_j)
    assert bits.tolist() == [0, Fault.NON_FINITE, Fault.ANGLE_RANGE, Fault.HIP_SPEED_RANGE,
                             Fault.FORCE_NEGATIVE, Fault.SATURATED, Fault.COP_OUTSIDE,
                             Fault.STALE_INPUT, 0]


def test_frozen_flags_count_runs_across_calls():
    p = build(SafetyParams, {'frozen_timeout_s': 0.003})
    state = FrozenRun()
    rows = np.array([[1.0], [2.0], [2.0], [2.0]])
    assert frozen_flags(rows, p, state).tolist() == [False, False, False, False]  # run of 2
    assert frozen_flags(np.array([[2.0], [2.0], [3.0]]), p, state).tolist() == [True, True,
                                                                                  False]


@pytest.mark.parametrize('timeout_s', [0.0, 0.003, 0.02])
def test_frozen_flags_are_frozen_flag_row_by_row(timeout_s):
    """The array form and the node's one-row form agree on every row and leave the same
    state: runs across the two parts, NaN (never equal), -0.0 and 0.0 (equal)."""
    p = build(SafetyParams, {'frozen_timeout_s': timeout_s})
    rng = np.random.default_rng(3)
    rows = np.repeat(rng.normal(size=(40, 3)), rng.integers(1, 30, size=40), axis=0)
    rows[100:140] = math.nan
    rows[200:230] = 0.0
    rows[210:220, 1] = -0.0
    half = len(rows) // 2
    by_row, whole = FrozenRun(), FrozenRun()
    want = [frozen_flag(r, p, by_row) for r in rows.tolist()]
    got = np.concatenate([frozen_flags(rows[:half], p, whole), frozen_flags(rows[half:], p, whole)])
    assert got.tolist() == want and any(want) == (timeout_s > 0.0) and not all(want)
    assert (whole.last, whole.run) == (by_row.last, by_row.run)


def test_no_rows_no_flags():
    state = FrozenRun(last=(1.0,), run=4)
    assert frozen_flags(np.zeros((0, 4)), P, state).tolist() == []
    assert (state.last, state.run) == ((1.0,), 4)


def test_inconsistent_limits_are_refused():
    with pytest.raises(ParamError, match='stop_ramp_s'):
        build(SafetyParams, {'stop_ramp_s': 0.01})             # 1152 A/s > 216 A/s
    with pytest.raises(ParamError, match='torso_range_rad'):
        build(SafetyParams, {'torso_range_rad': [1.0, 0.5]})


def test_rearm_before_any_sample_is_refused_with_the_reason():
    sup = Supervisor()
    sup.estop(T0)
    ok, why = sup.rearm(T0)
    assert not ok and 'no sample seen yet' in why
