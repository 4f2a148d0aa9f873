import math

import numpy as np
import pytest

from ergoskel_estimation.hd import SEED_TABLE2_SI, HdParams, fit, hd_m


def test_eq9_by_hand():
    p = HdParams(-4.0224e-3, 5.8025, 4.5985e-3 * 180 / math.pi, 0.3655323)
    # The seed's own units: -4.0224*400 + 5.8025*150 + 4.5985*30 + 365.5323 mm
    mm = -4.0224 * 400 + 5.8025 * 150 + 4.5985 * 30 + 365.5323
    assert hd_m(400.0, 0.150, math.radians(30), p) == pytest.approx(mm / 1000)
    assert SEED_TABLE2_SI == pytest.approx((p.beta_force_m_per_n, p.beta_cop,
                                            p.beta_torso_m_per_rad, p.epsilon_m))


def test_fit_recovers_known_coefficients():
    rng = np.random.default_rng(3)
    f, c, th = rng.uniform(300, 600, 500), rng.uniform(0, 0.25, 500), rng.uniform(0, 1.4, 500)
    truth = HdParams(2e-4, -0.3, 0.35, 0.02)
    y = hd_m(f, c, th, truth) + rng.normal(0, 1e-4, 500)
    c[7] = np.nan  # a sample without COP is left out, not fitted
    got, r2 = fit(f, c, th, y)
    assert got.beta_force_m_per_n == pytest.approx(2e-4, abs=2e-6)
    assert got.beta_cop == pytest.approx(-0.3, abs=2e-3)
    assert got.beta_torso_m_per_rad == pytest.approx(0.35, abs=1e-3)
    assert got.epsilon_m == pytest.approx(0.02, abs=2e-3)
    assert r2 > 0.999


def test_nan_in_nan_out():
    assert math.isnan(hd_m(400.0, float('nan'), 0.5, HdParams()))
