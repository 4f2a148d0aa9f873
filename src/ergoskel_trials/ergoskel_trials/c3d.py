"""A Vicon C3D trial (markers and analog channels) as a lift bag of the topic contract.

The C3D is read with ezc3d, never by hand, and the bag is written whole or
not at all; the C3D is only read. What the file must hold:

* Markers: POINT data in POINT:UNITS ``mm`` (Vicon's), ``cm`` or ``m``,
  with the lab's axes (X right, Y anterior, Z up, origin on the plate surface
  under the right ankle; bags/README.md). The eight Plug-in-Gait markers of
  the contract (``RSHO RASI RPSI RKNE RANK RFIN RTOE RHEE``) are found by
  label through the marker map (identity by default; a ``Subject:RSHO``
  labelling needs a map). A frame where a marker is missing (ezc3d gives NaN,
  or the residual is negative) is a gap: gaps of up to
  :data:`MAX_GAP_FRAMES` frames are filled by linear interpolation (at the
  start or end of the trial, by holding the nearest frame), longer ones are
  an error. Written to ``/mocap/markers/<NAME>`` in metres, one message per
  point frame.
* Force plate: the platform ``plate_index`` (0, the first, by default) as
  ezc3d's force-platform module computes it from FORCE_PLATFORM (TYPE, CORNERS,
  ORIGIN, CHANNEL, CAL_MATRIX): force in N (FORCE_PLATFORM:UNITS), moment and
  COP in the POINT units. ezc3d gives the moment about the plate's surface
  centre; it is moved to the lab origin (``M + c x F``, ``c`` the corners'
  mean) as the contract wants. A plate that reports the force *on the plate*
  (Vicon's AMTI convention: vertical force negative under load, told by the
  sign at the largest load) is negated to the reaction on the foot. Where the
  plate carries less than ``CopParams().min_force_n`` the COP is undefined and
  written as NaN. Written to ``/forceplate/wrench`` and ``/forceplate/cop`` at
  the analog rate.
* Insole: analog channels ``FFS1``..``FFS4`` (V or mV) by default, to
  ``/insole/right/voltage`` with each sensor's ``x`` from ``CopParams()``,
  at the analog rate.
* Device angles: analog channels ``HIP_FLEXION``, ``TORSO_FLEXION`` (rad or
  deg) and ``HIP_VELOCITY``, ``TORSO_VELOCITY`` (rad/s or deg/s) by default,
  to ``/exo/joint_states`` at the analog rate. A missing velocity channel is
  the angle differentiated (``np.gradient``). An analog channel with empty
  ANALOG:UNITS is taken to be in SI units.

The analog map names the channel of each contract signal (the signal names of
``topics.INSOLE_VOLTAGE`` and ``topics.JOINT_STATES``). If the insole or the
angle channels are not all there, the bag is written without that topic and
the report says that replay will need it. Labels the maps do not use are
listed in the report.

Stamps are ``synth.START_TIME_NS`` plus the analog sample index over the analog
rate, as synth stamps its trials; marker frame ``j`` is stamped with analog
sample ``j * (analog rate / point rate)``, i.e. at ``j`` over the point rate.

Every problem is a :class:`C3dError` of one line starting with the file at fault.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ergoskel_common.params import read_yaml
from ergoskel_sensing.cop import CopParams

from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import BagError, atomic_dir, write_bag
from .synth import START_TIME_NS

MAX_GAP_FRAMES = 10  # longest marker gap filled by interpolation, point frames

DEFAULT_MARKER_MAP: dict[str, str] = {m: m for m in T.MARKERS}
DEFAULT_ANALOG_MAP: dict[str, str] = {
    **{f'voltage{i}': f'FFS{i + 1}' for i in range(T.SENSOR_COUNT)},
    'hip_flexion_rad': 'HIP_FLEXION', 'torso_flexion_rad': 'TORSO_FLEXION',
    'hip_velocity_rad_s': 'HIP_VELOCITY', 'torso_velocity_rad_s': 'TORSO_VELOCITY'}

_VOLTAGES = tuple(f'voltage{i}' for i in range(T.SENSOR_COUNT))
_ANGLES = ('hip_flexion_rad', 'torso_flexion_rad')
_RATES = {'hip_flexion_rad': 'hip_velocity_rad_s', 'torso_flexion_rad': 'torso_velocity_rad_s'}
_LENGTH_M = {'mm': 1e-3, 'cm': 1e-2, 'm': 1.0}
_DEG = np.pi / 180.0
# Accepted ANALOG:UNITS per kind of signal, to SI; '' is taken as SI.
_ANALOG_UNITS = {
    'voltage': {'': 1.0, 'v': 1.0, 'mv': 1e-3},
    'angle': {'': 1.0, 'rad': 1.0, 'deg': _DEG},
    'rate': {'': 1.0, 'rad/s': 1.0, 'deg/s': _DEG},
}


class C3dError(BagError):
    """A C3D trial that cannot become a lift bag; the message starts with the file at fault."""


def _one_line(exc: BaseException) -> str:
    return ' '.join(str(exc).split())


def _kind(signal: str) -> str:
    if signal.startswith('voltage'):
        return 'voltage'
    return 'rate' if signal.endswith('_rad_s') else 'angle'


def _merged(where: str, section: str, given, defaults: dict) -> dict:
    """``defaults`` updated with ``given`` (contract name -> C3D label), checked."""
    given = {} if given is None else given
    if not isinstance(given, dict):
        raise C3dError(f'{where}: {section} must map contract names to C3D labels, '
                       f'not {type(given).__name__}')
    unknown = sorted(str(k) for k in set(given) - set(defaults))
    if unknown:
        raise C3dError(f'{where}: {section}: unknown name(s) {", ".join(unknown)} '
                       f'(known: {", ".join(defaults)})')
    bad = sorted(k for k, v in given.items() if not isinstance(v, str) or not v.strip())
    if bad:
        raise C3dError(f'{where}: {section}: the label of {", ".join(bad)} must be a '
                       f'non-empty string')
    return {**defaults, **{k: v.strip() for k, v in given.items()}}


def load_map(path) -> dict:
    """A label map YAML ``{markers: {RSHO: 'Subj:RSHO', ...}, analogs: {voltage0: 'FFS1', ...}}``.

    Returns ``{'marker_map': ..., 'analog_map': ...}``, each the defaults updated
    with the file's entries, ready for ``convert(c3d, out, **load_map(path))``.
    """
    path = Path(path)
    doc = read_yaml(path, 'label map', C3dError)
    doc = {} if doc is None else doc
    if not isinstance(doc, dict):
        raise C3dError(f'{path}: label map must be a mapping with keys markers and analogs')
    unknown = sorted(str(k) for k in set(doc) - {'markers', 'analogs'})
    if unknown:
        raise C3dError(f'{path}: label map: unknown key(s) {", ".join(unknown)} '
                       '(known: markers, analogs)')
    return {'marker_map': _merged(str(path), 'markers', doc.get('markers'), DEFAULT_MARKER_MAP),
            'analog_map': _merged(str(path), 'analogs', doc.get('analogs'), DEFAULT_ANALOG_MAP)}


def _param(c3d, group: str, name: str, default=None):
    try:
        return c3d['parameters'][group][name]['value']
    except KeyError:
        return default


def _strings(c3d, group: str, name: str, count: int) -> list[str]:
    """A string parameter continued in NAME2, NAME3, ... (over 255 entries), ``count`` long."""
    out, k = [], 2
    values = _param(c3d, group, name, [])
    while True:
        out.extend(str(v).strip() for v in values)
        if f'{name}{k}' not in c3d['parameters'].get(group, {}):
            break
        values, k = _param(c3d, group, f'{name}{k}', []), k + 1
    return (out + [''] * count)[:count]


def _read(path: Path):
    """The file through ezc3d, with the force platforms extracted."""
    import ezc3d  # here, so that the rest of ergoskel imports without it

    if not path.exists():
        raise C3dError(f'{path}: no such file')
    if not path.is_file():  # ezc3d blocks forever on a folder
        raise C3dError(f'{path}: not a file')
    try:
        return ezc3d.c3d(str(path), extract_forceplat_data=True)
    except Exception as exc:  # ezc3d raises OSError or RuntimeError; tell which part failed
        plate_exc = exc
    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as exc:
        raise C3dError(f'{path}: not a readable C3D file ({_one_line(exc)})') from exc
    if not int(np.sum(_param(c3d, 'FORCE_PLATFORM', 'USED', [0]))):
        raise C3dError(f'{path}: no force platform (FORCE_PLATFORM:USED is 0 or absent)')
    raise C3dError(f'{path}: ezc3d cannot extract the force platforms '
                   f'({_one_line(plate_exc)})') from plate_exc


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist()))


def _markers(path: Path, c3d, labels: list, marker_map: dict) -> tuple[dict, dict]:
    """Markers [m] (n, 3) by contract name, and the gap frames filled per marker."""
    points = c3d['data']['points']
    n_pts, n = points.shape[1], points.shape[2]
    index = {}
    for k, label in enumerate(labels):
        index.setdefault(label, k)
    missing = [m if marker_map[m] == m else f'{m} ({marker_map[m]})'
               for m in T.MARKERS if marker_map[m] not in index]
    if missing:
        raise C3dError(f'{path}: marker label(s) not found: {", ".join(missing)}; the file '
                       f'has: {", ".join(labels) or "no points"}; map them with --marker-map')
    units = (_strings(c3d, 'POINT', 'UNITS', 1)[0]).lower()
    if units not in _LENGTH_M:
        raise C3dError(f'{path}: POINT:UNITS is {units!r}; expected mm, cm or m')
    residuals = c3d['data']['meta_points']['residuals']
    has_residuals = residuals.shape[1:] == (n_pts, n)
    out, filled, long_gaps = {}, {}, []
    frames = np.arange(n)
    for m in T.MARKERS:
        k = index[marker_map[m]]
        xyz = points[:3, k, :].T * _LENGTH_M[units]
        gap = ~np.all(np.isfinite(xyz), axis=1)
        if has_residuals:
            gap |= residuals[0, k, :] < 0
        if np.all(gap):
            long_gaps.append(f'{m} in every frame')
            continue
        too_long = [f'{m} frames {a}-{b} ({b - a + 1} frames)' for a, b in _runs(gap)
                    if b - a + 1 > MAX_GAP_FRAMES]
        long_gaps += too_long
        if np.any(gap) and not too_long:
            good = ~gap  # np.interp holds the end values: an edge gap keeps the nearest frame
            xyz = np.column_stack([np.interp(frames, frames[good], xyz[good, i])
                                   for i in range(3)])
        out[m] = xyz
        filled[m] = int(np.count_nonzero(gap))
    if long_gaps:
        raise C3dError(f'{path}: marker gap(s) longer than {MAX_GAP_FRAMES} frames, not '
                       f'interpolated: {"; ".join(long_gaps)} (frames counted from 0)')
    return out, filled


def _plate(path: Path, c3d, plate_index: int, n: int) -> tuple[dict, dict, list, dict]:
    """Wrench and COP signals (SI, lab frame, reaction on the foot), facts, channels used."""
    plates = c3d['data']['platform']
    if not plates:
        raise C3dError(f'{path}: no force platform (FORCE_PLATFORM:USED is 0)')
    if not 0 <= plate_index < len(plates):
        raise C3dError(f'{path}: force platform {plate_index + 1} asked for; the file has '
                       f'{len(plates)}')
    pf = plates[plate_index]
    if pf['unit_force'] != 'N':
        raise C3dError(f'{path}: force platform units are {pf["unit_force"]!r}; expected N')
    pos = _LENGTH_M.get(pf['unit_position'].lower())
    if pos is None:
        raise C3dError(f'{path}: force platform positions in {pf["unit_position"]!r}; '
                       'expected mm, cm or m')
    force = pf['force'].T
    if force.shape[0] != n:
        raise C3dError(f'{path}: force platform has {force.shape[0]} samples, the analogs {n}')
    moment = pf['moment'].T * pos                  # N x (POINT unit) -> N.m
    cop = pf['center_of_pressure'].T * pos
    centre = pf['corners'].mean(axis=1) * pos      # ezc3d's moment is about this point
    peak = int(np.nanargmax(np.abs(force[:, 2]))) if np.any(np.isfinite(force[:, 2])) else 0
    negated = bool(force[peak, 2] < 0)             # the force on the plate, not on the foot
    if negated:
        force, moment = -force, -moment
    moment = moment + np.cross(centre, force)      # about the lab (plate frame) origin
    unloaded = ~(force[:, 2] >= CopParams().min_force_n)
    cop[unloaded] = np.nan
    wrench = {'fx': force[:, 0], 'fy': force[:, 1], 'fz': force[:, 2],
              'mx': moment[:, 0], 'my': moment[:, 1], 'mz': moment[:, 2]}
    cop_sig = {a: cop[:, i] for i, a in enumerate('xyz')}
    channel = np.asarray(_param(c3d, 'FORCE_PLATFORM', 'CHANNEL', []))
    used = []
    if channel.ndim == 2 and channel.shape[1] > plate_index:
        used = [int(i) - 1 for i in channel[:, plate_index] if int(i) > 0]
    facts = {'plate_index': plate_index, 'plate_force_negated': negated,
             'cop_undefined_samples': int(np.count_nonzero(unloaded))}
    return wrench, cop_sig, used, facts


def _analogs(path: Path, c3d, labels: list, analog_map: dict, rate_hz: float, warnings: list
             ) -> tuple[dict, dict, list, list]:
    """Insole and joint signals (SI; empty if absent), signals differentiated, channels used."""
    data = c3d['data']['analogs'][0]
    units = _strings(c3d, 'ANALOG', 'UNITS', data.shape[0])
    index = {}
    for k, label in enumerate(labels):
        index.setdefault(label, k)
    found, used = {}, []
    for signal, label in analog_map.items():
        if label not in index:
            continue
        k = index[label]
        accepted = _ANALOG_UNITS[_kind(signal)]
        scale = accepted.get(units[k].lower())
        if scale is None:
            raise C3dError(f'{path}: analog channel {label} ({signal}) is in {units[k]!r}; '
                           f'expected {" or ".join(u for u in accepted if u)}')
        found[signal] = data[k] * scale
        used.append(k)

    def absent(signals):
        return [f'{analog_map[s]} ({s})' for s in signals if s not in found]

    volts = {}
    if absent(_VOLTAGES):
        warnings.append(f'insole channel(s) {", ".join(absent(_VOLTAGES))} not in the file: '
                        f'{T.INSOLE_VOLTAGE.name} not written, and replay needs it')
    else:
        volts = {s: found[s] for s in _VOLTAGES}
    joints, derived = {}, []
    if absent(_ANGLES):
        warnings.append(f'angle channel(s) {", ".join(absent(_ANGLES))} not in the file: '
                        f'{T.JOINT_STATES.name} not written, and replay needs it')
    else:
        for angle, rate in _RATES.items():
            joints[angle] = found[angle]
            if rate in found:
                joints[rate] = found[rate]
            else:
                joints[rate] = np.gradient(found[angle], 1.0 / rate_hz)
                derived.append(rate)
        if derived:
            warnings.append(f'velocity channel(s) {", ".join(absent(derived))} not in the '
                            f'file: differentiated from the angles (np.gradient)')
    return volts, joints, derived, used


def convert(c3d_path, out_bag, marker_map: dict | None = None, analog_map: dict | None = None,
            plate_index: int = 0) -> dict:
    """Write the C3D trial ``c3d_path`` as the lift bag ``out_bag``; returns the report.

    ``marker_map`` (contract marker -> C3D point label) and ``analog_map``
    (contract signal -> C3D analog label) update the defaults. ``out_bag`` must
    not exist or be an empty folder; it is created whole or not at all.
    """
    path, out = Path(c3d_path), Path(out_bag)
    marker_map = _merged(str(path), 'marker map', marker_map, DEFAULT_MARKER_MAP)
    analog_map = _merged(str(path), 'analog map', analog_map, DEFAULT_ANALOG_MAP)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise C3dError(f'{out}: output folder exists and is not empty')
    c3d = _read(path)
    point_rate = float(c3d['header']['points']['frame_rate'])
    analog_rate = float(c3d['header']['analogs']['frame_rate'])
    point_labels = _strings(c3d, 'POINT', 'LABELS', c3d['data']['points'].shape[1])
    analog_labels = _strings(c3d, 'ANALOG', 'LABELS', c3d['data']['analogs'].shape[1])
    markers, filled = _markers(path, c3d, point_labels, marker_map)
    n_p = next(iter(markers.values())).shape[0]
    n_a = c3d['data']['analogs'].shape[2]
    if n_p < 2 or n_a < n_p or n_a % n_p or point_rate <= 0:
        raise C3dError(f'{path}: {n_p} point frames at {point_rate:g} Hz and {n_a} analog '
                       'samples: need at least 2 frames and a whole number of analog samples '
                       'per frame')
    per_frame = n_a // n_p
    warnings: list[str] = []
    wrench, cop, plate_channels, plate = _plate(path, c3d, plate_index, n_a)
    volts, joints, derived, analog_used = _analogs(path, c3d, analog_labels, analog_map,
                                                   analog_rate, warnings)
    if plate['cop_undefined_samples']:
        warnings.append(f'{plate["cop_undefined_samples"]} samples with the plate under '
                        f'{CopParams().min_force_n:g} N: COP undefined, written as NaN')

    stamps = START_TIME_NS + np.round(np.arange(n_a) / analog_rate * 1e9).astype(np.int64)
    mask = None if per_frame == 1 else np.arange(n_a) % per_frame == 0
    streams = [(T.MARKER_TOPICS[m], {a: np.repeat(xyz[:, i], per_frame)
                                     for i, a in enumerate('xyz')}, mask)
               for m, xyz in markers.items()]
    streams += [(T.FORCEPLATE_WRENCH, wrench, None), (T.FORCEPLATE_COP, cop, None)]
    if volts:
        sx = CopParams().sensor_x_m
        volts.update({f'x{i}': np.full(n_a, sx[i]) for i in range(T.SENSOR_COUNT)})
        streams.append((T.INSOLE_VOLTAGE, volts, None))
    if joints:
        streams.append((T.JOINT_STATES, joints, None))
    with atomic_dir(out) as tmp:
        # rosbags creates the bag folder itself: write it inside, then lift its files out.
        inner = tmp / out.name
        count = write_bag(inner, stamps, streams)
        for f in inner.iterdir():
            f.rename(tmp / f.name)
        inner.rmdir()

    used_points = set(marker_map.values())
    used_analogs = set(analog_used) | set(plate_channels)
    return {
        'c3d': str(path), 'bag': str(out),
        'frames': n_p, 'analog_frames': n_a,
        'point_rate_hz': point_rate, 'analog_rate_hz': analog_rate,
        'markers_written': list(markers), 'gaps_filled': filled,
        'ignored_labels': {
            'points': [lb for lb in point_labels if lb not in used_points],
            'analogs': [lb for k, lb in enumerate(analog_labels) if k not in used_analogs]},
        'topics_written': [t.name for t, _, _ in streams],
        'differentiated': derived,
        **plate,
        'messages_written': count,
        'warnings': warnings,
    }
