import dataclasses

import numpy as np
import pytest

from ergoskel_common.params import ParamError, build
from ergoskel_sensing.insole import InsoleParams, sensor_forces, total_force

LINEAR = dict(ffs1_poly=(0, 100, 0, 0, 0), ffs2_poly=(0, 100, 0, 0, 0),
              ffs3_poly=(10, 50, 5, 0, 0), ffs4_poly=(0, 100, 0, 0, 0))


def test_polynomial_by_hand():
    p = build(InsoleParams, LINEAR)
    f, sat = sensor_forces(np.array([2.0, 1.0, 2.0, 0.5]), p)
    # sensor 3: 10 + 50*2 + 5*4 = 130 N
    np.testing.assert_allclose(f, [200.0, 100.0, 130.0, 50.0])
    assert not sat.any()
    assert total_force(f, p) == pytest.approx(480.0 + 160.8682)


def test_saturation_by_voltage_and_by_force():
    p = build(InsoleParams, {**LINEAR, 'force_max_n': 300.0})
    f, sat = sensor_forces(np.array([[4.0, 3.5, 0.0, 0.0], [2.9, 0.0, 0.0, 0.0]]), p)
    assert sat[0].tolist() == [True, True, False, False]  # 4 V full scale; 350 N > 300 N
    np.testing.assert_allclose(f[0, :2], 300.0)
    assert not sat[1, 0] and f[1, 0] == pytest.approx(290.0)


def test_below_zero_reads_zero_and_nan_stays_nan():
    p = build(InsoleParams, {**LINEAR, 'ffs1_poly': (-5, 100, 0, 0, 0)})
    f, sat = sensor_forces(np.array([0.0, np.nan, 1.0, 1.0]), p)
    assert f[0] == 0.0 and np.isnan(f[1]) and not sat[1]


def test_shape_is_kept():
    v = np.full((3, 5, 4), 1.0)
    f, sat = sensor_forces(v, InsoleParams())
    assert f.shape == sat.shape == (3, 5, 4)
    assert total_force(f, InsoleParams()).shape == (3, 5)


def test_decreasing_calibration_is_refused():
    with pytest.raises(ParamError, match='ffs2_poly is not increasing'):
        build(InsoleParams, {'ffs2_poly': (0, -10, 0, 0, 0)})


def test_defaults_are_seed_values():
    p = InsoleParams()
    assert p.force_offset_n == 160.8682          # seed Table 5
    assert p.force_max_n == pytest.approx(150 * 4.4482216, rel=1e-4)  # 150 lbf
    assert dataclasses.replace(p).polys.shape == (4, 5)
