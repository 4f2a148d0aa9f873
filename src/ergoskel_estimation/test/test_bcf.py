import math

import pytest

from ergoskel_estimation import bcf

LBF, IN = 4.4482216152605, 0.0254


def kg(lbf):
    return lbf * LBF / 9.81


def test_utah_model_by_hand():
    # 180 lb, 70 in, torso at 90 deg, 20 lb held 20 in ahead of L5/S1:
    # A = 0.0167*180*70 = 210.42, B = 0.145*20*20 = 58, C = 0.8*(90 + 20) = 88 lbf
    got = bcf.bcf_n(math.pi / 2, 20 * IN, kg(180), 70 * IN, kg(20))
    assert got == pytest.approx((210.42 + 58 + 88) * LBF, rel=1e-9)


def test_upright_without_load_is_direct_compression_only():
    assert bcf.bcf_n(0.0, 0.0, kg(180), 70 * IN, 0.0) == pytest.approx(0.8 * 90 * LBF)


def test_device_moment_relieves_the_muscles():
    base = bcf.bcf_n(math.pi / 2, 20 * IN, kg(180), 70 * IN, kg(20))
    # 500 lbf.in carried by the device relieves 0.145 * 500 = 72.5 lbf of muscle force
    got = bcf.bcf_n(math.pi / 2, 20 * IN, kg(180), 70 * IN, kg(20), 500 * LBF * IN)
    assert base - got == pytest.approx(72.5 * LBF)
    # never below the direct compression, however strong the device
    huge = bcf.bcf_n(math.pi / 2, 20 * IN, kg(180), 70 * IN, kg(20), 1e6)
    assert huge == pytest.approx(88 * LBF)
