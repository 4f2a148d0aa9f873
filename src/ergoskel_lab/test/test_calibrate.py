"""Calibration recovers the constants a generated trial was made with, within stated tolerance."""

from pathlib import Path

import numpy as np
import pytest

from ergoskel_trials import synth
from ergoskel_runtime.bagio import BagError
from ergoskel_lab.calibrate import calibrate
from ergoskel_cli.cli import main
from ergoskel_runtime.graph import GraphParams
from ergoskel_sensing import insole

BAGS = Path(__file__).resolve().parents[3] / 'bags'
GAINS = (0.90, 1.10, 1.00, 0.85)        # an insole unlike the bundled one
WEIGHTS = (2.0, 4.0, 3.0, 1.5)
OFFSET_N = 120.0


@pytest.fixture(scope='module')
def made(tmp_path_factory):
    """A sweep and a weight shift of that insole."""
    d = tmp_path_factory.mktemp('calib')
    synth.write_sweep(d / 'sweep', synth.SweepSpec(sensor_gains=GAINS, seed=11))
    synth.write_trial(d / 'shift', synth.LiftSpec(
        posture='weight_shift', load_kg=0.0, rate_hz=100.0, repetitions=2, seed=12,
        sensor_gains=GAINS, cop_weights=WEIGHTS, force_offset_n=OFFSET_N))
    return d


def test_sensor_curves_are_recovered_to_one_percent_of_the_rating(made):
    params, fit = calibrate(sweep=made / 'sweep')
    assert min(fit.poly_r2) > 0.9999
    f = np.linspace(0.0, 600.0, 121)
    for i, gain in enumerate(GAINS):
        v = synth.sensor_voltage_v(f, gain)
        ok = v < params.insole.full_scale_voltage_v
        got, _ = insole.sensor_forces(np.repeat(v[ok, None], 4, axis=1), params.insole)
        # 2 mV noise and 12-bit steps (1.2 mV) near 0 V: 1 % of 667 N is 6.7 N.
        assert np.max(np.abs(got[:, i] - f[ok])) < 0.01 * params.insole.force_max_n


def test_offset_and_cop_weights_are_recovered(made):
    _, fit = calibrate(sweep=made / 'sweep', weight_shift=made / 'shift')
    assert fit.force_offset_n == pytest.approx(OFFSET_N, abs=3.0)
    w = np.asarray(fit.cop_weights) / sum(fit.cop_weights)
    want = np.asarray(WEIGHTS) / sum(WEIGHTS)
    # Eq. 8 is exact in the generator: what is left is force error (noise, 12-bit, the
    # fitted curves), which lightly loaded sensors carry into the weights (3 % seen).
    np.testing.assert_allclose(w, want, rtol=0.05)
    assert fit.cop_rmse_m < 0.001


def test_hd_regression_on_the_library_gives_the_shipped_defaults():
    lifts = [BAGS / n for n in ('stoop_10kg', 'semi_squat_5kg', 'squat_15kg')]
    _, fit = calibrate(lifts=lifts)
    d = GraphParams().hd
    # The defaults were fitted the same way over nine trials (three postures x 5, 10, 15 kg);
    # three of them give the same slope to torso flexion within 1 %, and HD within 5 mm.
    assert fit.hd_r2 > 0.95
    assert fit.hd.beta_torso_m_per_rad == pytest.approx(d.beta_torso_m_per_rad, rel=0.01)
    for total, cop_m in ((400.0, 0.10), (600.0, 0.16)):
        a = fit.hd.beta_force_m_per_n * total + fit.hd.beta_cop * cop_m + fit.hd.epsilon_m
        b = d.beta_force_m_per_n * total + d.beta_cop * cop_m + d.epsilon_m
        assert abs(a - b) < 0.005


def test_the_command_writes_a_parameter_file_the_replay_reads(made, tmp_path, capsys):
    out = tmp_path / 'calibrated.yaml'
    args = ['calibrate', '--sweep', str(made / 'sweep'), '--weight-shift', str(made / 'shift'),
            '--out', str(out)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert 'R^2' in printed and 'COP weights' in printed
    p = GraphParams.from_yaml(out)
    _, fit = calibrate(sweep=made / 'sweep', weight_shift=made / 'shift')
    assert p.insole.force_offset_n == pytest.approx(fit.force_offset_n, rel=1e-12)
    assert p.cop.weights == pytest.approx(fit.cop_weights, rel=1e-12)
    assert p.hd == GraphParams().hd                        # no lifts given: HD untouched
    assert main(args) == 2                                 # never overwrites
    assert 'exists' in capsys.readouterr().err


def test_a_lift_bag_is_no_sensor_sweep(made):
    with pytest.raises(BagError, match='missing topic.*/calibration/applied_forces'):
        calibrate(sweep=BAGS / 'stoop_10kg')
