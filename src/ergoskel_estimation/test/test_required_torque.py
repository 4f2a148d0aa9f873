import math

import numpy as np
import pytest

from ergoskel_common.params import ParamError, build
from ergoskel_estimation import required_torque as rt

P = rt.TorqueParams()  # BW 78 kg, HT 1.75 m, W 10 kg, k 20 N.m/rad, no preload, 100 %


def test_body_torque_by_hand():
    # 0.5 * 9.81 * (0.48*78 * 0.23*1.75 * sin 90 + 10 * 0.4)
    hand = 0.5 * 9.81 * (37.44 * 0.4025 + 4.0)
    assert hand == pytest.approx(93.5358, abs=1e-3)
    assert rt.body_torque_nm(math.pi / 2, 0.4, P) == pytest.approx(hand)


def test_load_term_is_not_multiplied_by_sin_theta():
    for theta in (0.2, 0.7, 1.3):
        diff = rt.body_torque_nm(theta, 0.3, P) - rt.body_torque_nm(theta, 0.0, P)
        assert diff == pytest.approx(0.5 * 9.81 * 10 * 0.3)


def test_spring_and_command_by_hand():
    p = build(rt.TorqueParams, {'spring_preload_nm': 2.0, 'assist_percent': 50.0})
    assert rt.spring_torque_nm(1.2, p) == pytest.approx(26.0)
    tau = rt.command_torque_nm(93.5358, 26.0, math.radians(40), p)
    assert tau == pytest.approx(0.5 * (93.5358 - 26.0))


def test_zero_command_near_upright():
    theta = np.radians([0.0, 2.0, 4.99, 5.0])
    assert np.all(rt.command_torque_nm(50.0, -10.0, theta, P) == 0.0)


def test_engagement_is_smooth():
    theta = np.linspace(0.0, math.radians(25), 2501)
    w = rt.engagement(theta, P)
    assert w[0] == 0.0 and w[-1] == 1.0 and np.all(np.diff(w) >= 0)
    slope = np.diff(w) / np.diff(theta)
    # C1: no step in value (a step would show as one jump of the grid), slope bounded by the
    # smoothstep's 1.5 / width and zero at both ends.
    assert np.max(slope) <= 1.5 / (P.engage_full_rad - P.engage_start_rad) + 1e-6
    assert slope[0] == pytest.approx(0.0) and slope[-1] == pytest.approx(0.0)


def test_net_device_torque_never_flexes():
    rng = np.random.default_rng(0)
    theta = rng.uniform(0, 1.6, 1000)
    body = rt.body_torque_nm(theta, rng.uniform(0, 0.5, 1000), P)
    spring = rt.spring_torque_nm(theta + rng.uniform(0, 0.5, 1000), P)
    for pct in (25.0, 50.0, 75.0, 100.0):
        p = build(rt.TorqueParams, {'assist_percent': pct})
        assert np.all(spring + rt.command_torque_nm(body, spring, theta, p) >= 0.0)


def test_non_finite_gives_zero():
    out = rt.command_torque_nm(np.array([np.nan, 50.0, np.inf]), 0.0, 0.5, P)
    assert out.tolist() == [0.0, pytest.approx(
        50.0 * rt.engagement(0.5, P)), 0.0]


def test_inconsistent_engagement_refused():
    with pytest.raises(ParamError, match='engage_full_rad .* must exceed'):
        build(rt.TorqueParams, {'engage_start_rad': 0.3, 'engage_full_rad': 0.2})
