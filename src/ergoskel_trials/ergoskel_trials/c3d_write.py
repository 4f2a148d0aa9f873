"""A generated trial as a lab's C3D file, written with ezc3d: the C3D importer's test material.

:func:`write_c3d` writes what :func:`ergoskel_trials.synth.simulate` records as a lab
would: markers in mm at 50-200 Hz in the lab's own axes (:data:`FRAMES`), optionally
subject-prefixed labels and gaps, and analog channels at the trial's 1 kHz: an AMTI-like
force plate (its own axes, surface centre off the origin, transducer 40 mm under the
surface, so ezc3d has every transform to get right), the insole and the device's angles.
Tests and fuzz campaigns make their C3Ds with it; nothing else uses it.
"""

import ezc3d
import numpy as np

from ergoskel_runtime import topics as T


# The plate as a lab mounts an AMTI: its axes are lab X, lab -Y and down (in the contract's
# frame), its surface centre off the origin, its transducer 40 mm under the surface (C3D
# ORIGIN, plate axes, mm).
PLATE_CENTRE_M = np.array([0.05, 0.10, 0.0])
PLATE_AXES = np.diag([1.0, -1.0, -1.0])     # columns: the plate's x, y, z in contract coords
PLATE_HALF_M = (0.2, 0.3)
ORIGIN_MM = np.array([1.2, -0.8, 40.0])
COP_X_M = 0.08                              # where synth puts the COP across the plate
ANALOG_UNITS = {'Fx': 'N', 'Fy': 'N', 'Fz': 'N', 'Mx': 'Nmm', 'My': 'Nmm', 'Mz': 'Nmm',
                'FFS1': 'V', 'FFS2': 'V', 'FFS3': 'V', 'FFS4': 'V',
                'HIP_FLEXION': 'rad', 'TORSO_FLEXION': 'rad',
                'HIP_VELOCITY': 'rad/s', 'TORSO_VELOCITY': 'rad/s', 'EMG1': 'V'}
DEVICE = ('FFS1', 'FFS2', 'FFS3', 'FFS4', 'HIP_FLEXION', 'TORSO_FLEXION', 'HIP_VELOCITY',
          'TORSO_VELOCITY')


def _yaw(deg):
    a = np.radians(deg)
    return np.array([[np.sin(a), -np.cos(a), 0.0], [np.cos(a), np.sin(a), 0.0], [0, 0, 1.0]])


# Lab frames: rows are the contract's X (right), Y (anterior), Z (up) in lab coordinates.
FRAMES = {
    'contract': np.eye(3),
    'x_anterior_y_left': np.array([[0, -1.0, 0], [1.0, 0, 0], [0, 0, 1.0]]),  # Vicon gait labs
    'y_up': np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]]),
    'yawed_30deg': _yaw(30.0),  # the lifter faced the lab at 30 deg off its X axis
}


def _plate_channels(trial):
    """Fx..Mz [N, N.mm] the plate's transducer reads for the trial's ground reaction."""
    f = trial['grf_n']  # on the foot, contract axes
    n = f.shape[0]
    cop = np.column_stack([np.full(n, COP_X_M), trial['cop_y_m'], np.zeros(n)])
    transducer = PLATE_CENTRE_M + PLATE_AXES @ (ORIGIN_MM * 1e-3)
    on_plate = -f  # an AMTI reads the foot's push on the plate
    moment = np.cross(cop - transducer, on_plate)  # a flat foot: no free moment
    return np.column_stack([on_plate @ PLATE_AXES, 1e3 * moment @ PLATE_AXES])  # plate axes


def write_c3d(path, trial, point_rate=100.0, frame='contract', prefix='', rename=None,
              drop=(), gap=None, plate=True, point_units='mm'):
    """The trial as a lab's C3D: markers in mm at ``point_rate`` in the lab ``frame``, analogs
    (plate, insole, device) at the trial's 1 kHz, less the ``drop``ped channels; returns path.

    ``rename`` changes marker labels ({'RSHO': 'LSHO'}); ``gap`` = (marker, first frame,
    frame count) marks those frames missing, as Vicon does: zeros with a residual of -1.
    ``point_units`` is the POINT:UNITS written (the data stay in mm: a wrong one is a test).
    """
    step = int(round(1000.0 / point_rate))
    q = FRAMES[frame]
    c = ezc3d.c3d()
    p = c['parameters']
    names = list(trial['markers'])
    labels = [prefix + (rename or {}).get(m, m) for m in names] + [prefix + 'LELB']
    n = trial['t_s'].size // step
    points = np.ones((4, len(labels), n))
    for k, m in enumerate(names):
        points[:3, k] = (trial['markers'][m][::step][:n] @ q).T * 1e3
    points[:3, -1] = 500.0
    residual = np.zeros((1, len(labels), n))
    if gap:
        k = names.index(gap[0])
        points[:3, k, gap[1]:gap[1] + gap[2]] = 0.0
        residual[0, k, gap[1]:gap[1] + gap[2]] = -1.0
    p['POINT']['RATE']['value'] = [point_rate]
    p['POINT']['LABELS']['value'] = labels
    p['POINT']['UNITS']['value'] = [point_units]  # the data are in mm whatever it says
    c['data']['points'] = points
    c['data']['meta_points'] = {'residuals': residual,
                                'camera_masks': np.zeros((7, len(labels), n), bool)}
    chans = _plate_channels(trial) if plate else np.zeros((trial['t_s'].size, 0))
    signals = {**{lb: chans[:, i] for i, lb in enumerate(('Fx', 'Fy', 'Fz', 'Mx', 'My', 'Mz')[
        :chans.shape[1]])},
               **{f'FFS{i + 1}': trial['voltage_v'][:, i] for i in range(T.SENSOR_COUNT)},
               'HIP_FLEXION': trial['hip_flexion_rad'],
               'TORSO_FLEXION': trial['torso_flexion_rad'],
               'HIP_VELOCITY': trial['hip_velocity_rad_s'],
               'TORSO_VELOCITY': trial['torso_velocity_rad_s'],
               'EMG1': np.zeros(trial['t_s'].size)}
    signals = {k: v for k, v in signals.items() if k not in drop}
    p['ANALOG']['RATE']['value'] = [1000.0]
    p['ANALOG']['LABELS']['value'] = list(signals)
    p['ANALOG']['UNITS']['value'] = [ANALOG_UNITS[k] for k in signals]
    c['data']['analogs'] = (np.stack(list(signals.values()))[None, :, :n * step] if signals
                            else np.zeros((1, 0, n * step)))
    fp = p['FORCE_PLATFORM']
    fp['USED']['value'] = np.array([1 if plate else 0])
    if plate:
        (a, b), ctr = PLATE_HALF_M, PLATE_CENTRE_M
        corners = [q.T @ (ctr + PLATE_AXES @ np.array([sx * a, sy * b, 0.0]))  # ++ -+ -- +-
                   for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
        fp['TYPE']['value'] = np.array([2])
        fp['CORNERS']['value'] = (np.array(corners).T * 1e3).reshape(3, 4, 1)
        fp['ORIGIN']['value'] = ORIGIN_MM.reshape(3, 1)
        fp['CHANNEL']['value'] = np.arange(1, 7).reshape(6, 1)  # Fx..Mz, first in ANALOG
    c.write(str(path))
    return path
