import math

import numpy as np
import pytest

from ergoskel_estimation import kinematics as k

PELVIS = np.array([0.0, 0.0, 1.0])


def test_pelvis_is_the_mean_of_asis_and_psis():
    np.testing.assert_allclose(k.pelvis([0.1, 0.08, 1.0], [0.1, -0.1, 1.1]), [0.1, -0.01, 1.05])


def test_upright_is_zero_and_flexion_positive():
    assert k.torso_flexion_rad([0.0, 0.0, 1.5], PELVIS) == pytest.approx(0.0)
    assert k.torso_flexion_rad([0.0, 0.3, 1.3], PELVIS) == pytest.approx(math.pi / 4)
    assert k.torso_flexion_rad([0.0, 0.5, 1.0], PELVIS) == pytest.approx(math.pi / 2)


def test_torso_angle_matches_seed_eq5():
    rsho = np.array([0.0, 0.2, 1.45])
    d = rsho - PELVIS
    seed_deg = 90 - math.degrees(math.atan(d[2] / d[1]))  # Eq. 5: 90 - angle from horizontal
    assert math.degrees(k.torso_flexion_rad(rsho, PELVIS)) == pytest.approx(seed_deg)


def test_hip_flexion_adds_thigh_and_torso():
    # Knee 0.1 m ahead and 0.4 m below the pelvis: thigh flexed atan(0.1/0.4).
    rkne = np.array([0.0, 0.1, 0.6])
    rsho = np.array([0.0, 0.3, 1.3])
    assert k.thigh_flexion_rad(rkne, PELVIS) == pytest.approx(math.atan2(0.1, 0.4))
    assert k.hip_flexion_rad(rsho, rkne, PELVIS) == pytest.approx(
        math.pi / 4 + math.atan2(0.1, 0.4))


def test_hd_is_eq6():
    assert k.hd_m([0.2, 0.45, 0.4], PELVIS) == pytest.approx(0.45)
    rows = np.array([[0.2, 0.45, 0.4], [0.2, -0.05, 0.4]])
    np.testing.assert_allclose(k.hd_m(rows, np.array([PELVIS, PELVIS])), [0.45, -0.05])
