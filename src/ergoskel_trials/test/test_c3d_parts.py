"""The C3D importer's parts, each against hand-worked or independent numbers."""

import numpy as np
import pytest

from ergoskel_sensing.cop import CopParams, cop_x
from ergoskel_sensing.insole import InsoleParams, sensor_forces, total_force
from ergoskel_trials import axes as A
from ergoskel_trials import labels as L
from ergoskel_trials import plate_csv, resample, synth
from ergoskel_trials.virtual_insole import virtual_insole


def test_virtual_insole_round_trips_through_the_insole_model():
    force = np.array([200.0, 400.0, 650.0, 900.0])
    cop = np.array([0.20, 0.10, 0.06, 0.15])
    volts, facts = virtual_insole(force, cop)
    f, sat = sensor_forces(volts, InsoleParams())
    assert not sat.any() and facts == {'below_floor_samples': 0, 'cop_held_samples': 0,
                                       'saturated_samples': 0}
    np.testing.assert_allclose(total_force(f, InsoleParams()), force, atol=1e-3)
    np.testing.assert_allclose(cop_x(f, CopParams()), cop, atol=1e-6)
    assert np.all((volts >= 0.0) & (volts < InsoleParams().full_scale_voltage_v))


def test_virtual_insole_says_what_no_insole_shows():
    # 100 N is under offset + zero readings (168.3 N); 0.30 m is past the hallux sensor.
    volts, facts = virtual_insole(np.array([100.0, 500.0]), np.array([0.1, 0.30]))
    assert facts['below_floor_samples'] == 1 and facts['cop_held_samples'] == 1
    f, _ = sensor_forces(volts, InsoleParams())
    f0 = np.maximum(InsoleParams().polys[:, 0], 0.0)   # each sensor's reading at 0 V
    assert total_force(f, InsoleParams())[0] == pytest.approx(
        InsoleParams().force_offset_n + f0.sum(), abs=1e-3)   # 168.31 N: the floor
    # Held at the hallux sensor: all the load above the floor on it, the others at 0 V.
    held = f0.copy()
    held[3] += 500.0 - InsoleParams().force_offset_n - f0.sum()
    np.testing.assert_allclose(f[1], held, atol=1e-3)
    assert cop_x(f, CopParams())[1] == pytest.approx(cop_x(held, CopParams()), abs=1e-6)


@pytest.mark.parametrize('label, name', [('Jo:RASI', 'RASI'), ('R ASIS', 'RASI'),
                                         ('R.PSIS', 'RPSI'), ('r heel', 'RHEE'),
                                         ('r knee 1', 'RKNE1'), ('R_IAS', 'RASI'),
                                         ('L_FCC', 'LHEE'), ('CV7', 'C7'), ('RTHI', 'RTHI')])
def test_labels_are_read_as_plug_in_gait_names(label, name):
    assert L.bare(label) == name


def test_stand_ins_are_tried_in_order_and_only_tracked_ones_count():
    labels = ['S:LSHO', 'S:C7', 'S:RWRA', 'S:RWRB', 'S:RASI']
    tracked = {0: False, 1: True, 2: True, 3: True, 4: True}
    found, used = L.resolve(labels, ['RSHO', 'RFIN', 'RASI', 'RPSI'], tracked.get)
    assert found == {'RSHO': [1], 'RFIN': [2, 3], 'RASI': [4]}
    assert used == {'RSHO': 'C7', 'RFIN': 'RWRA+RWRB', 'RASI': 'RASI'}


def test_a_refusal_is_one_short_line_with_the_nearest_labels():
    labels = [f'Subject_with_a_long_name:M{k:03d}' for k in range(200)] + ['RKNEE_LAT', 'RHE']
    msg = L.refusal('/some/where/trial.c3d', {m: 'the device angles' for m in
                                               ('RSHO', 'RASI', 'RPSI', 'RKNE')}
                    | {'RHEE': 'the virtual insole'}, labels)
    assert len(msg) <= 300 and msg.startswith('/some/where/trial.c3d: no tracked marker')
    assert 'RHE' in msg and '\n' not in msg


def _lift_markers():
    tr = synth.simulate(synth.LiftSpec(lift_duration_s=0.6, rate_hz=100.0))
    return {m: v for m, v in tr['markers'].items()}


@pytest.mark.parametrize('rows', [np.eye(3), np.array([[0, -1.0, 0], [1.0, 0, 0], [0, 0, 1.0]]),
                                  np.array([[0, 0, -1.0], [0, -1.0, 0], [-1.0, 0, 0]])])
def test_axes_are_found_from_the_lift(rows):
    # rows: the contract's axes in lab coordinates; the finder must give them back.
    lab = {m: v @ rows for m, v in _lift_markers().items()}
    found, how = A.find(lab)
    np.testing.assert_allclose(found, rows, atol=1e-12)
    assert 'the trunk flexes' in how


def test_axes_that_disagree_are_refused():
    m = _lift_markers()
    m['RTOE'] = m['RHEE'] + np.array([0.2, 0.0, 0.0])  # toes pointing right: not where it flexes
    with pytest.raises(A.AxesError, match='anterior axis ambiguous: the trunk flexes towards '
                                          r'\+y, the toes point towards \+x'):
        A.find(m)


def test_axes_are_parsed_and_bad_ones_refused():
    ant, up = A.parse('-y, +z')
    np.testing.assert_array_equal(ant, [0, -1, 0])
    np.testing.assert_array_equal(A.rotation(ant, up), [[-1, 0, 0], [0, -1, 0], [0, 0, 1]])
    for bad in ('x', 'x,x', 'x,-x', 'q,z'):
        with pytest.raises(A.AxesError, match='--axes'):
            A.parse(bad)


def test_plate_csv_by_header_names_and_by_layout(tmp_path):
    p = tmp_path / 'named.csv'
    p.write_text('Time;Fx;Fy;Fz;COP_X;COP_Y;COP_Z\n0.00;1;2;700;10;20;0\n0.01;1;2;710;11;21;0\n')
    got = plate_csv.read(p, length_unit='mm')
    np.testing.assert_allclose(got['force_n'][:, 2], [700, 710])
    np.testing.assert_allclose(got['cop_m'][:, 1], [0.020, 0.021])
    assert got['rate_hz'] == pytest.approx(100.0)
    p = tmp_path / 'two.csv'  # time, plate 0 (empty), plate 1 (loaded)
    p.write_text('5.0,0,0,-1,0,0,0,0,0,800,0.1,0.2,0\n5.02,0,0,-1,0,0,0,0,0,801,0.1,0.2,0\n')
    got = plate_csv.read(p)
    assert 'plate 1' in got['columns'] and got['start_s'] == 5.0
    np.testing.assert_allclose(got['t_s'], [0.0, 0.02])
    np.testing.assert_allclose(got['force_n'][:, 2], [800, 801])
    with pytest.raises(plate_csv.PlateCsvError, match='no copx, copy, copz column'):
        plate_csv.read(p, plate_csv.parse_columns('time=0,fx=1,fy=2,fz=3'))


def test_resampling_interpolates_as_documented():
    t = resample.ticks_s(0.04, 1000.0)
    assert t.size == 41
    y = np.array([0.0, 1.0, 8.0])               # t^3 sampled at 50 Hz, in units of 20 ms
    cubic = resample.smooth(y, 50.0, np.array([0.01, 0.03]), 1000.0)
    # not-a-knot through 3 points is the parabola through them: 3t^2 - 2t at t = 0.5, 1.5
    np.testing.assert_allclose(cubic, [-0.25, 3.75], atol=1e-12)
    step = resample.analog(np.array([0.0, 0.0, 10.0, 10.0]), 50.0, np.array([0.03]), 1000.0)
    np.testing.assert_allclose(step, [5.0])      # linear: half way up the step, no overshoot
    # A 700 Hz tone sampled at 2 kHz would alias to 300 Hz on 1 kHz ticks; the 400 Hz
    # 4th-order Butterworth, run both ways, leaves 1 / (1 + (700/400)^8) = 1.1 % of it.
    t2 = np.arange(2000) / 2000.0
    tone = np.sin(2 * np.pi * 700 * t2)
    ticks = np.arange(1000) / 1000.0
    assert np.max(np.abs(np.interp(ticks, t2, tone))) > 0.9       # unfiltered: aliased
    down = resample.analog(tone, 2000.0, ticks, 1000.0)
    assert np.max(np.abs(down[100:-100])) < 0.02


def test_a_read_that_does_not_finish_is_given_up(tmp_path):
    # A file ezc3d reads fine, given no time at all: the child is stopped, the file refused.
    import ezc3d
    from ergoskel_trials.c3d_read import C3dReadError, read

    c = ezc3d.c3d()
    c['parameters']['POINT']['RATE']['value'] = [100.0]
    c['parameters']['POINT']['LABELS']['value'] = ['RASI']
    c['data']['points'] = np.ones((4, 1, 10))
    path = tmp_path / 'ok.c3d'
    c.write(str(path))
    assert read(path, False)['points'].shape == (4, 1, 10)
    with pytest.raises(C3dReadError, match='ok.c3d: ezc3d did not finish reading it in 0 s'):
        read(path, False, timeout_s=0.0)
