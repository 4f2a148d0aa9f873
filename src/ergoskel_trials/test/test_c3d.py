"""C3D import: a synthetic trial written as a Vicon C3D with ezc3d comes back as its lift bag."""

import ezc3d
import numpy as np
import pytest

from ergoskel_trials import synth
from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import read_topics
from ergoskel_trials.c3d import C3dError, convert, load_map
from ergoskel_runtime.replay import replay, replay_signals
from ergoskel_sensing.cop import CopParams

SPEC = synth.LiftSpec(lift_duration_s=0.6)  # 5.4 s at 1 kHz: one lift, a few seconds of tests
DECIMATE = 10                               # markers at 100 Hz, analogs at the trial's 1 kHz
# The plate as a lab mounts an AMTI: its axes are lab X, lab -Y and down, its surface centre
# is off the lab origin, and its transducer sits 40 mm under the surface (C3D ORIGIN: surface
# centre to transducer in plate axes, mm), so ezc3d has every transform to get right.
PLATE_CENTRE_M = np.array([0.05, 0.10, 0.0])
PLATE_AXES = np.diag([1.0, -1.0, -1.0])     # columns: the plate's x, y, z in lab coordinates
PLATE_HALF_M = (0.2, 0.3)
ORIGIN_MM = np.array([1.2, -0.8, 40.0])
COP_X_M = 0.08                              # where synth puts the COP across the plate
ANALOG_UNITS = {'Fx': 'N', 'Fy': 'N', 'Fz': 'N', 'Mx': 'Nmm', 'My': 'Nmm', 'Mz': 'Nmm',
                'FFS1': 'V', 'FFS2': 'V', 'FFS3': 'V', 'FFS4': 'V',
                'HIP_FLEXION': 'rad', 'TORSO_FLEXION': 'rad',
                'HIP_VELOCITY': 'rad/s', 'TORSO_VELOCITY': 'rad/s', 'EMG1': 'V'}
# C3D stores floats in 32 bits: 24-bit mantissa, so 1.2e-4 mm at 2 m, 4.8e-7 V at 5 V,
# 2.4e-7 rad at 2.5 rad and 3e-5 N at 500 N. The tolerances are a few of those steps.
MARKER_TOL_M = 5e-7
VOLT_TOL_V = 1e-6
ANGLE_TOL = 1e-6
FORCE_TOL_N = 1e-3
COP_TOL_M = 1e-6  # -My/Fz of 32-bit channels: ~1e-7 relative of a COP under 0.3 m
MOMENT_TOL_NM = 1e-3


def _crop(trial, n):
    """The first ``n`` samples of a trial."""
    return {'t_s': trial['t_s'][:n], 'markers': {m: v[:n] for m, v in trial['markers'].items()},
            **{k: trial[k][:n] for k in ('grf_n', 'cop_y_m', 'voltage_v', *T.JOINT_STATES.fields)}}


def _plate_channels(trial):
    """Fx..Mz [N, N.mm] the plate's transducer reads for the trial's ground reaction."""
    f = trial['grf_n']  # on the foot, lab axes
    n = f.shape[0]
    cop = np.column_stack([np.full(n, COP_X_M), trial['cop_y_m'], np.zeros(n)])
    transducer = PLATE_CENTRE_M + PLATE_AXES @ (ORIGIN_MM * 1e-3)
    on_plate = -f  # an AMTI reads the foot's push on the plate
    moment = np.cross(cop - transducer, on_plate)  # a flat foot: no free moment
    return np.column_stack([on_plate @ PLATE_AXES, 1e3 * moment @ PLATE_AXES])  # plate axes


def write_c3d(path, trial, prefix='', drop=(), gap=None, plates=1):
    """The trial as a Vicon C3D: markers in mm at 100 Hz, analogs at 1 kHz; returns ``path``.

    ``gap`` = (marker, first frame, frame count) marks those frames missing, as
    Vicon does: zeros with a residual of -1.
    """
    c = ezc3d.c3d()
    p = c['parameters']
    names = list(trial['markers'])
    labels = [prefix + m for m in names] + ['LELB']  # LELB: a label the contract does not use
    n = trial['t_s'].size // DECIMATE
    points = np.ones((4, len(labels), n))
    for k, m in enumerate(names):
        points[:3, k] = trial['markers'][m][::DECIMATE].T * 1e3
    points[:3, -1] = 500.0
    residual = np.zeros((1, len(labels), n))
    if gap:
        k = names.index(gap[0])
        points[:3, k, gap[1]:gap[1] + gap[2]] = 0.0
        residual[0, k, gap[1]:gap[1] + gap[2]] = -1.0
    p['POINT']['RATE']['value'] = [1000.0 / DECIMATE]
    p['POINT']['LABELS']['value'] = labels
    p['POINT']['UNITS']['value'] = ['mm']
    c['data']['points'] = points
    c['data']['meta_points'] = {'residuals': residual,
                                'camera_masks': np.zeros((7, len(labels), n), bool)}

    plate = _plate_channels(trial)
    signals = {**{lb: plate[:, i] for i, lb in enumerate(('Fx', 'Fy', 'Fz', 'Mx', 'My', 'Mz'))},
               **{f'FFS{i + 1}': trial['voltage_v'][:, i] for i in range(T.SENSOR_COUNT)},
               'HIP_FLEXION': trial['hip_flexion_rad'],
               'TORSO_FLEXION': trial['torso_flexion_rad'],
               'HIP_VELOCITY': trial['hip_velocity_rad_s'],
               'TORSO_VELOCITY': trial['torso_velocity_rad_s'],
               'EMG1': np.zeros(n * DECIMATE)}
    signals = {k: v for k, v in signals.items() if k not in drop}
    p['ANALOG']['RATE']['value'] = [1000.0]
    p['ANALOG']['LABELS']['value'] = list(signals)
    p['ANALOG']['UNITS']['value'] = [ANALOG_UNITS[k] for k in signals]
    c['data']['analogs'] = np.stack(list(signals.values()))[None, :, :n * DECIMATE]

    (a, b), ctr = PLATE_HALF_M, PLATE_CENTRE_M
    corners = [ctr + PLATE_AXES @ np.array([sx * a, sy * b, 0.0])  # C3D order: ++, -+, --, +-
               for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    fp = p['FORCE_PLATFORM']
    fp['USED']['value'] = np.array([plates])
    if plates:
        fp['TYPE']['value'] = np.array([2])
        fp['CORNERS']['value'] = (np.array(corners).T * 1e3).reshape(3, 4, 1)
        fp['ORIGIN']['value'] = ORIGIN_MM.reshape(3, 1)
        fp['CHANNEL']['value'] = np.arange(1, 7).reshape(6, 1)  # Fx..Mz, first in ANALOG
    c.write(str(path))
    return path


@pytest.fixture(scope='module')
def trial():
    return synth.simulate(SPEC)


@pytest.fixture(scope='module')
def short(trial):
    return _crop(trial, 1000)  # 1 s, 100 marker frames: enough for the error paths


@pytest.fixture(scope='module')
def imported(trial, tmp_path_factory):
    """The trial written as a C3D and imported: (bag, report, its input signals)."""
    d = tmp_path_factory.mktemp('c3d')
    src = write_c3d(d / 'trial.c3d', trial)
    before = src.read_bytes()
    report = convert(src, d / 'bag')
    assert src.read_bytes() == before  # the input is only read
    return d / 'bag', report, read_topics(d / 'bag', T.INPUT_TOPICS)


def _stamps(n, step=1):
    return synth.START_TIME_NS + np.round(np.arange(0, n, step) * 1e6).astype(np.int64)


def test_markers_come_back_in_metres_at_the_point_rate(imported, trial):
    _, report, sig = imported
    n = trial['t_s'].size
    for m, xyz in trial['markers'].items():
        got = sig[T.MARKER_TOPICS[m].name]
        np.testing.assert_array_equal(got['stamp_ns'], _stamps(n, DECIMATE))
        got_xyz = np.column_stack([got[a] for a in 'xyz'])
        np.testing.assert_allclose(got_xyz, xyz[::DECIMATE], rtol=0, atol=MARKER_TOL_M)
    assert report['frames'] == n // DECIMATE and report['analog_frames'] == n
    assert report['point_rate_hz'] == 100.0 and report['analog_rate_hz'] == 1000.0
    assert report['markers_written'] == list(T.MARKERS)
    assert report['gaps_filled'] == {m: 0 for m in T.MARKERS}


def test_plate_is_the_trials_ground_reaction(imported, trial):
    _, report, sig = imported
    w, cop = sig[T.FORCEPLATE_WRENCH.name], sig[T.FORCEPLATE_COP.name]
    np.testing.assert_array_equal(w['stamp_ns'], _stamps(trial['t_s'].size))
    grf = trial['grf_n']
    for i, a in enumerate('xyz'):
        np.testing.assert_allclose(w[f'f{a}'], grf[:, i], rtol=0, atol=FORCE_TOL_N)
    np.testing.assert_allclose(cop['x'], COP_X_M, rtol=0, atol=COP_TOL_M)
    np.testing.assert_allclose(cop['y'], trial['cop_y_m'], rtol=0, atol=COP_TOL_M)
    np.testing.assert_allclose(cop['z'], 0.0, rtol=0, atol=COP_TOL_M)
    # About the plate origin a flat foot's moment is COP x F (mx is synth's cop_y fz).
    cop_xyz = np.column_stack([np.full(grf.shape[0], COP_X_M), trial['cop_y_m'],
                               np.zeros(grf.shape[0])])
    moment = np.cross(cop_xyz, grf)
    for i, a in enumerate('xyz'):
        np.testing.assert_allclose(w[f'm{a}'], moment[:, i], rtol=0, atol=MOMENT_TOL_NM)
    assert report['plate_force_negated'] and report['cop_undefined_samples'] == 0


def test_insole_and_device_channels_come_back(imported, trial):
    _, report, sig = imported
    v, j = sig[T.INSOLE_VOLTAGE.name], sig[T.JOINT_STATES.name]
    np.testing.assert_array_equal(v['stamp_ns'], _stamps(trial['t_s'].size))
    for i in range(T.SENSOR_COUNT):
        np.testing.assert_allclose(v[f'voltage{i}'], trial['voltage_v'][:, i], atol=VOLT_TOL_V)
        assert np.all(v[f'x{i}'] == CopParams().sensor_x_m[i])
    for k in T.JOINT_STATES.fields:
        np.testing.assert_allclose(j[k], trial[k], rtol=0, atol=ANGLE_TOL)
    assert report['topics_written'] == [t.name for t in T.INPUT_TOPICS]
    assert report['ignored_labels'] == {'points': ['LELB'], 'analogs': ['EMG1']}
    assert report['warnings'] == [] and report['differentiated'] == []


def test_replay_of_the_import_is_the_replay_of_the_synth_bag(imported, trial, tmp_path):
    bag, _, _ = imported
    got = replay(bag, tmp_path / 'from_c3d')
    synth.write_trial(tmp_path / 'synth', SPEC)
    want, want_sig, _ = replay_signals(tmp_path / 'synth', tmp_path / 'from_synth',
                                       with_figures=False)  # figures: the import's replay did
    assert got['samples'] == trial['t_s'].size
    # The inputs differ only by 32-bit rounding (~1e-7 relative), which the graph's smooth path
    # from voltages and angles to tau_1 (~100 N.m) carries through at ~1e-5 N.m at most.
    assert got['peak_required_torque_nm'] == pytest.approx(want['peak_required_torque_nm'],
                                                           abs=1e-4)
    tau = read_topics(tmp_path / 'from_c3d' / 'bag', [T.REQUIRED_TORQUE])[T.REQUIRED_TORQUE.name]
    np.testing.assert_array_equal(tau['stamp_ns'], want_sig['stamp_ns'])
    np.testing.assert_allclose(tau['body_torque_nm'], want_sig['body_torque_nm'], rtol=0, atol=1e-4)


def test_marker_map_from_yaml(short, tmp_path):
    src = write_c3d(tmp_path / 'subj.c3d', short, prefix='Subj:')
    with pytest.raises(C3dError) as err:
        convert(src, tmp_path / 'no_map')
    msg = str(err.value)
    assert msg.startswith(str(src)) and '\n' not in msg and '--marker-map' in msg
    assert all(m in msg and f'Subj:{m}' in msg for m in T.MARKERS)
    assert not (tmp_path / 'no_map').exists()

    yml = tmp_path / 'map.yaml'
    yml.write_text('markers:\n' + ''.join(f"  {m}: 'Subj:{m}'\n" for m in T.MARKERS))
    report = convert(src, tmp_path / 'mapped', **load_map(yml))
    heel = read_topics(tmp_path / 'mapped', [T.MARKER_TOPICS['RHEE']])[T.MARKER_TOPICS['RHEE'].name]
    np.testing.assert_allclose(heel['y'], short['markers']['RHEE'][::DECIMATE, 1],
                               atol=MARKER_TOL_M)
    assert report['ignored_labels']['points'] == ['LELB']


def test_load_map_rejects_names_outside_the_contract(tmp_path):
    yml = tmp_path / 'map.yaml'
    yml.write_text("markers:\n  RELB: 'Subj:RELB'\n")
    with pytest.raises(C3dError, match='RELB') as err:
        load_map(yml)
    assert str(err.value).startswith(str(yml))


def test_a_short_gap_is_interpolated(short, tmp_path):
    src = write_c3d(tmp_path / 'gap.c3d', short, gap=('RKNE', 40, 5))
    report = convert(src, tmp_path / 'bag')
    assert report['gaps_filled'] == {m: 5 if m == 'RKNE' else 0 for m in T.MARKERS}
    knee = read_topics(tmp_path / 'bag', [T.MARKER_TOPICS['RKNE']])[T.MARKER_TOPICS['RKNE'].name]
    xyz = np.column_stack([knee[a] for a in 'xyz'])
    true = short['markers']['RKNE'][::DECIMATE]
    w = (np.arange(40, 45) - 39)[:, None] / 6.0  # frames 39 and 45 are the neighbours
    np.testing.assert_allclose(xyz[40:45], (1 - w) * true[39] + w * true[45], atol=MARKER_TOL_M)
    np.testing.assert_allclose(xyz[:40], true[:40], atol=MARKER_TOL_M)


def test_a_long_gap_is_an_error(short, tmp_path):
    src = write_c3d(tmp_path / 'gap.c3d', short, gap=('RKNE', 20, 50))
    with pytest.raises(C3dError) as err:
        convert(src, tmp_path / 'bag')
    msg = str(err.value)
    assert msg.startswith(str(src)) and 'RKNE frames 20-69' in msg
    assert not (tmp_path / 'bag').exists()


def test_missing_channels_are_reported_not_invented(short, tmp_path):
    src = write_c3d(tmp_path / 'part.c3d', short, drop=('FFS3', 'HIP_VELOCITY', 'TORSO_VELOCITY'))
    report = convert(src, tmp_path / 'bag')
    assert T.INSOLE_VOLTAGE.name not in report['topics_written']
    assert report['differentiated'] == ['hip_velocity_rad_s', 'torso_velocity_rad_s']
    text = ' '.join(report['warnings'])
    assert 'FFS3' in text and T.INSOLE_VOLTAGE.name in text and 'differentiated' in text
    j = read_topics(tmp_path / 'bag', [T.JOINT_STATES])[T.JOINT_STATES.name]
    np.testing.assert_allclose(j['hip_velocity_rad_s'],
                               np.gradient(j['hip_flexion_rad'], 1e-3), atol=1e-9)

    src = write_c3d(tmp_path / 'plate.c3d', short, drop=('HIP_FLEXION',))
    report = convert(src, tmp_path / 'no_joints')
    assert T.JOINT_STATES.name not in report['topics_written']
    assert any('HIP_FLEXION' in w and T.JOINT_STATES.name in w for w in report['warnings'])


def test_no_force_platform_is_an_error(short, tmp_path):
    src = write_c3d(tmp_path / 'noplate.c3d', short, plates=0)
    with pytest.raises(C3dError, match='no force platform') as err:
        convert(src, tmp_path / 'bag')
    assert str(err.value).startswith(str(src)) and not (tmp_path / 'bag').exists()


def test_not_a_c3d_file(tmp_path):
    src = tmp_path / 'noise.c3d'
    src.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, np.uint8).tobytes())
    with pytest.raises(C3dError) as err:
        convert(src, tmp_path / 'out' / 'bag')
    msg = str(err.value)
    assert msg.startswith(str(src)) and 'not a readable C3D' in msg and '\n' not in msg
    assert sorted(p.name for p in tmp_path.iterdir()) == ['noise.c3d']


def test_the_command_converts_with_a_map_and_says_what_it_did(short, tmp_path, capsys):
    from ergoskel_cli.cli import main
    src = tmp_path / 'subj.c3d'
    write_c3d(src, short, prefix='Subj:')
    mapping = tmp_path / 'map.yaml'
    mapping.write_text('markers:\n' + ''.join(f'  {m}: "Subj:{m}"\n' for m in T.MARKERS))
    assert main(['c3d2bag', str(src), str(tmp_path / 'bag'), '--marker-map', str(mapping)]) == 0
    out = capsys.readouterr().out
    assert f'wrote {tmp_path / "bag"}' in out and 'marker frames' in out
    assert read_topics(tmp_path / 'bag', T.REQUIRED_INPUTS)[T.INSOLE_VOLTAGE.name][
        'stamp_ns'].size == short['t_s'].size
    assert main(['c3d2bag', str(src), str(tmp_path / 'bag2')]) == 2
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert len(err) == 1 and str(src) in err[0] and 'RSHO' in err[0]
