"""The lab's vertical and anterior axes, found from the motion, and the turn into the contract's.

The contract's frame is X right, Y anterior, Z up (bags/README.md). Labs
differ (Vicon gait labs often have X anterior, Y left), so the axes are
found from the recording and never assumed:

* vertical: the lab axis along which the pelvis stands above the feet
  (the median of pelvis minus heel, or minus ankle or toe; without foot
  markers, shoulder minus pelvis). Its angle from that axis must be under
  :data:`MAX_TILT_DEG`; a plate's vertical force must lie along the same axis.
* anterior: the horizontal direction the trunk flexes towards (where the
  shoulder moves, relative to the pelvis, from the most upright frame to the
  most flexed one); in a trial without a lift, where the toes point from the
  heels, or else where the hands reach. The cues the trial shows must agree
  within :data:`MAX_DISAGREE_DEG` (the hands are checked only against a
  flexing trunk: out of a lift they may reach anywhere).
  A heading within :data:`SNAP_DEG` of a lab axis is taken as that axis;
  otherwise the subject faced the lab at an angle and the heading is used as
  found.

``--axes`` (:func:`parse`) names them instead, e.g. ``x,z`` (lab X anterior,
Z up) or ``-y,z``. Every refusal is an :class:`AxesError` saying why.
"""

from __future__ import annotations

import numpy as np

from ergoskel_common.refusal import quote

MAX_TILT_DEG = 30.0        # the pelvis above the heel leans ~6 deg forward of vertical standing
MAX_DISAGREE_DEG = 60.0
SNAP_DEG = 10.0
MIN_LEAN_M = 0.15          # shoulder ahead of pelvis: about 17 deg of flexion of a 0.5 m trunk
MIN_REACH_M = 0.25
MIN_FOOT_M = 0.08
MIN_HEIGHT_M = 0.3         # pelvis above the feet, or shoulder above pelvis
_NAMES = ('x', 'y', 'z')


class AxesError(ValueError):
    """Axes that cannot be found or named; the message says why."""


def _axis_name(v: np.ndarray) -> str:
    k = int(np.argmax(np.abs(v)))
    return ('+' if v[k] > 0 else '-') + _NAMES[k]


def parse(text: str) -> tuple[np.ndarray, np.ndarray]:
    """``'x,z'`` or ``'-y,+z'`` -> (anterior, up) as unit vectors of lab coordinates."""
    parts = [p.strip().lower() for p in str(text).split(',')]
    vecs = []
    for p in parts:
        sign = -1.0 if p.startswith('-') else 1.0
        name = p.lstrip('+-')
        if name not in _NAMES or len(p) - len(name) > 1:
            break
        v = np.zeros(3)
        v[_NAMES.index(name)] = sign
        vecs.append(v)
    if len(parts) != 2 or len(vecs) != 2 or abs(vecs[0] @ vecs[1]) > 0.5:
        raise AxesError(f'--axes {quote(text)}: give the lab axes that point anterior and up, '
                        'e.g. "x,z" or "-y,z" (two different axes)')
    return vecs[0], vecs[1]


def rotation(anterior: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Rows: the contract's X (right), Y (anterior), Z (up) in lab coordinates."""
    up = up / np.linalg.norm(up)
    anterior = anterior - (anterior @ up) * up
    anterior = anterior / np.linalg.norm(anterior)
    return np.array([np.cross(anterior, up), anterior, up])


def _median(v: np.ndarray) -> np.ndarray:
    return np.nanmedian(v, axis=0)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = a @ b / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def _vertical(m: dict, plate_force: np.ndarray | None) -> tuple[np.ndarray, str]:
    pelvis = 0.5 * (m['RASI'] + m['RPSI'])
    foot = next((m[k] for k in ('RHEE', 'RANK', 'RTOE') if k in m), None)
    v = _median(pelvis - foot) if foot is not None else _median(m['RSHO'] - pelvis)
    what = 'the pelvis above the feet' if foot is not None else 'the shoulder above the pelvis'
    if not np.all(np.isfinite(v)) or np.linalg.norm(v) < MIN_HEIGHT_M:
        raise AxesError(f'no vertical axis: {what} is {np.linalg.norm(v):.2f} m, under '
                        f'{MIN_HEIGHT_M} m (wrong POINT:UNITS?); give --axes')
    k = int(np.argmax(np.abs(v)))
    up = np.zeros(3)
    up[k] = np.sign(v[k])
    tilt = _angle_deg(v, up)
    if tilt > MAX_TILT_DEG:
        raise AxesError(f'vertical axis ambiguous: {what} points {tilt:.0f} deg from the '
                        f'nearest lab axis ({_axis_name(up)}); give --axes')
    if plate_force is not None:
        loaded = np.abs(plate_force).max(axis=1) > 20.0
        if np.any(loaded):
            f = _median(np.abs(plate_force[loaded]))
            if int(np.argmax(f)) != k:
                raise AxesError(f'vertical axis ambiguous: the markers say lab {_NAMES[k]} is '
                                f'up, the plate\'s largest force is along {_NAMES[int(np.argmax(f))]}'
                                '; give --axes')
    return up, f'{_axis_name(up)} ({what})'


def _deepest(d: np.ndarray) -> tuple[np.ndarray, float]:
    """Mean horizontal direction of ``d`` over the frames within 80 % of its largest length."""
    n = np.linalg.norm(d, axis=1)
    if not np.any(np.isfinite(n)):
        return np.zeros(d.shape[1]), 0.0
    top = np.nanmax(n)
    sel = n >= 0.8 * top
    return np.mean(d[sel] / n[sel, None], axis=0), float(top)


def _anterior(m: dict, up: np.ndarray) -> tuple[np.ndarray, str]:
    def horiz(v):
        return v - (v @ up)[..., None] * up

    pelvis = 0.5 * (m['RASI'] + m['RPSI'])
    cues = []
    if 'RSHO' in m:
        # Flexing lowers the shoulder towards the pelvis and moves it forward: from the most
        # upright frame (shoulder highest above the pelvis) to the most flexed (lowest).
        trunk = m['RSHO'] - pelvis
        height = trunk @ up
        if np.any(np.isfinite(height)):
            d = horiz(trunk[np.nanargmin(height)] - trunk[np.nanargmax(height)])
            if np.linalg.norm(d) >= MIN_LEAN_M:
                cues.append(('the trunk flexes', d))
    if 'RTOE' in m and 'RHEE' in m:
        d = _median(horiz(m['RTOE'] - m['RHEE']))
        if np.linalg.norm(d) >= MIN_FOOT_M:
            cues.append(('the toes point', d))
    # The hands reach forward in a lift; out of one (a T-pose, gait) they may go anywhere, so
    # they decide only alone and are checked only against a trunk that flexes.
    if 'RFIN' in m and (not cues or cues[0][0] == 'the trunk flexes'):
        d, size = _deepest(horiz(m['RFIN'] - pelvis))
        if size >= MIN_REACH_M:
            cues.append(('the hands reach', d))
    if not cues:
        raise AxesError('no anterior axis: the trial shows no trunk flexion, reach or foot '
                        'direction; give --axes')
    what, ant = cues[0]
    for other, d in cues[1:]:
        if _angle_deg(ant, d) > MAX_DISAGREE_DEG:
            raise AxesError(f'anterior axis ambiguous: {what} towards {_axis_name(ant)}, '
                            f'{other} towards {_axis_name(d)}; give --axes')
    ant = ant / np.linalg.norm(ant)
    snapped = np.zeros(3)
    k = int(np.argmax(np.abs(ant)))
    snapped[k] = np.sign(ant[k])
    if _angle_deg(ant, snapped) <= SNAP_DEG:
        return snapped, f'{_axis_name(snapped)} ({what})'
    return ant, (f'({", ".join(f"{c:+.2f}" for c in ant)}) in lab x, y, z, off the lab axes '
                 f'({what})')


def find(markers: dict, plate_force: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """The rotation (rows: contract X, Y, Z in lab coordinates) and how it was found.

    ``markers`` are (n, 3) lab-frame positions [m] by contract name; RASI and
    RPSI are needed, RSHO, RFIN, RHEE, RTOE, RANK help. ``plate_force`` (n, 3)
    in the lab frame, if any, must agree on the vertical.
    """
    up, how_up = _vertical(markers, plate_force)
    ant, how_ant = _anterior(markers, up)
    return rotation(ant, up), f'up {how_up}, anterior {how_ant}'
