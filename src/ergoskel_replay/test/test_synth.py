"""The lift generator's physics and its sensors."""

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from ergoskel_estimation import kinematics as k
from ergoskel_replay import synth
from ergoskel_replay import topics as T
from ergoskel_replay.bagio import read_topics
from ergoskel_sensing.insole import InsoleParams


@pytest.fixture(scope='module', params=sorted(synth.POSTURES))
def trial(request):
    return synth.simulate(synth.LiftSpec(posture=request.param))


def test_standing_still_the_plate_weighs_half_the_body(trial):
    still = trial['t_s'] < 0.5  # the trial opens with 0.8 s of quiet standing
    assert trial['grf_n'][still, 2] == pytest.approx(0.5 * 78.0 * 9.81, rel=1e-6)


def test_load_adds_its_weight_when_held_still(trial):
    held = (trial['true']['load_in_hand'] == 1.0) & (trial['true']['torso_flexion_rad'] == 0)
    assert held.sum() > 300
    assert trial['grf_n'][held, 2] == pytest.approx(0.5 * 88.0 * 9.81, rel=1e-4)


def test_cop_stays_inside_the_foot(trial):
    foot = 0.152 * 1.75
    heel, toe = -0.2 * foot, 0.8 * foot
    assert np.all((trial['cop_y_m'] > heel) & (trial['cop_y_m'] < toe))


def test_markers_keep_segment_lengths(trial):
    m = trial['markers']
    shank = np.linalg.norm(m['RKNE'][:, 1:] - m['RANK'][:, 1:], axis=1)
    assert np.std(shank) < 0.001 and np.mean(shank) == pytest.approx(0.246 * 1.75, abs=0.002)


def test_hd_from_markers_is_the_models_load_distance(trial):
    m = trial['markers']
    hd = k.hd_m(m['RFIN'], k.pelvis(m['RASI'], m['RPSI']))
    np.testing.assert_allclose(hd, trial['true']['hd_m'], atol=0.0015)  # marker noise only


def test_default_calibration_fits_the_bundled_sensors():
    p = InsoleParams()
    for i, gain in enumerate(synth.SENSOR_GAINS):
        f = np.linspace(0.0, 600.0, 61)
        v = synth.sensor_voltage_v(f, gain)
        err = P.polyval(v, p.polys[i]) - f
        assert np.max(np.abs(err)) < 0.01 * p.force_max_n


def test_deterministic_for_a_seed():
    a = synth.simulate(synth.LiftSpec(seed=4))
    b = synth.simulate(synth.LiftSpec(seed=4))
    c = synth.simulate(synth.LiftSpec(seed=5))
    np.testing.assert_array_equal(a['voltage_v'], b['voltage_v'])
    assert not np.array_equal(a['voltage_v'], c['voltage_v'])


def test_bundled_bag_is_what_the_generator_makes(tmp_path, stoop_bag):
    made = tmp_path / 'stoop_10kg'
    synth.write_trial(made, synth.LiftSpec())
    a = read_topics(made, T.INPUT_TOPICS)
    b = read_topics(stoop_bag, T.INPUT_TOPICS)
    # Bit for bit with the numpy that made it; other numpy versions round sin and gradient
    # differently in the last bits, hence the tolerance (m, N, V, rad).
    for name, cols in a.items():
        for sig, values in cols.items():
            np.testing.assert_allclose(values, b[name][sig], rtol=0, atol=1e-6,
                                       err_msg=f'{name} {sig}')
