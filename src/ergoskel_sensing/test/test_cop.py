import numpy as np
import pytest

from ergoskel_common.params import ParamError, build
from ergoskel_sensing.cop import CopParams, cop_x


def test_equal_weights_give_force_weighted_mean():
    p = build(CopParams, {'weights': (1, 1, 1, 1), 'sensor_x_m': (0.0, 0.1, 0.2, 0.3)})
    assert cop_x(np.array([100.0, 100.0, 100.0, 100.0]), p) == pytest.approx(0.15)
    assert cop_x(np.array([300.0, 0.0, 0.0, 100.0]), p) == pytest.approx(0.075)


def test_seed_table4_weights_by_hand():
    p = CopParams()  # alpha = 2.7412, 5.9317, 1.4289, 2.5017; X = 0.035, 0.115, 0.175, 0.235
    num = 2.7412 * 100 * 0.035 + 1.4289 * 100 * 0.175
    den = 2.7412 * 100 + 1.4289 * 100
    assert cop_x(np.array([100.0, 0.0, 100.0, 0.0]), p) == pytest.approx(num / den)
    assert num / den == pytest.approx(0.08297, abs=1e-5)


def test_unloaded_foot_has_no_cop():
    p = CopParams()
    out = cop_x(np.array([[1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0], [50, 50, 50, 50]]), p)
    assert np.isnan(out[0]) and np.isnan(out[1]) and np.isfinite(out[2])


def test_all_zero_weights_refused():
    with pytest.raises(ParamError, match='weights must not all be zero'):
        build(CopParams, {'weights': (0, 0, 0, 0)})
