"""What a replay's bag carries for a viewer: the wearer's URDF, its frames and the markers.

``/robot_description`` and ``/tf_static`` go in once, at the first sample (a
viewer opening the bag finds them at its start, as a latched topic gives them
to a late joiner); ``/tf`` and ``/view/markers`` at the view samples
(``view.publish_period_s``), each from that sample's readings and estimates,
as the live view node draws them.
"""

from __future__ import annotations

import numpy as np

from ergoskel_view.markers import marker_values, view_samples
from ergoskel_view.skeleton import Skeleton, moving_transforms
from ergoskel_view.urdf import robot_description

from . import topics as T

_T = T.TYPESTORE.types


def level_at(stamp_ns: np.ndarray, events) -> np.ndarray:
    """The supervisor's diagnostic level at each stamp: that of its last event at or
    before it (0, OK, before any)."""
    times = np.array([e.stamp_ns for e in events], dtype=np.int64)
    levels = np.array([0] + [int(e.level) for e in events])
    return levels[np.searchsorted(times, stamp_ns, side='right')]


def view_mask(sig: dict, period_s: float) -> np.ndarray:
    """The ticks drawn: the samples' own (not the watchdog's), the first of each period."""
    real = np.asarray(sig['real'], dtype=bool)
    mask = np.zeros(real.size, dtype=bool)
    mask[np.nonzero(real)[0][view_samples(sig['stamp_ns'][real], period_s)]] = True
    return mask


def view_drawing(sig: dict, params) -> dict:
    """What the view draws of a run, at its view ticks: ``mask`` (over the run's ticks),
    ``skeleton``, the view's ``params``, ``moving`` (child -> translation, quaternion
    arrays: /tf) and
    ``markers`` (:func:`ergoskel_view.markers.marker_values`)."""
    sk = Skeleton.of(params.required_torque)
    mask = view_mask(sig, params.view.publish_period_s)
    pick = {k: np.asarray(sig[k])[mask] for k in (
        'torso_flexion_rad', 'hip_flexion_rad', 'hd_m', 'cop_m', 'load_kg', 'body_torque_nm',
        'spring_torque_nm', 'command_torque_nm', 'stamp_ns')}
    moving = moving_transforms(pick['torso_flexion_rad'], pick['hip_flexion_rad'],
                               pick['hd_m'], sk)
    markers = marker_values(
        sk, params.view, torso_rad=pick['torso_flexion_rad'], hip_rad=pick['hip_flexion_rad'],
        hd_m=pick['hd_m'], cop_m=pick['cop_m'], load_kg=pick['load_kg'],
        required_nm=pick['body_torque_nm'], spring_nm=pick['spring_torque_nm'],
        motor_nm=pick['command_torque_nm'], level=level_at(pick['stamp_ns'],
                                                         sig['safety_events']))
    return {'mask': mask, 'skeleton': sk, 'params': params.view, 'moving': moving,
            'markers': markers}


def view_streams(sig: dict, drawing: dict) -> tuple[list, list]:
    """(streams, extras) for :func:`.bagio.plan_bag` of a run's ``drawing``
    (:func:`view_drawing`): /tf and /view/markers on the view ticks; /robot_description
    and /tf_static once, at the first tick."""
    mask, sk = drawing['mask'], drawing['skeleton']
    tf = {}
    for child, (xyz, q) in drawing['moving'].items():
        tf.update({f'{child}.{a}': v for a, v in zip('xyz', xyz)})
        tf.update({f'{child}.q{a}': v for a, v in zip('xyzw', q)})
    markers = {}
    for name, m in drawing['markers'].items():
        markers.update({f'{name}.{a}': v for a, v in zip('xyz', m['position'])})
        markers.update({f'{name}.s{a}': v for a, v in zip('xyz', m['scale'])})
        markers.update({f'{name}.{c}': v for c, v in zip('rgba', m['rgba'])})
        for j, point in enumerate(m['points']):
            markers.update({f'{name}.p{j}{a}': v for a, v in zip('xyz', point)})
    streams = [(T.TF, tf, mask), (T.VIEW_MARKERS, markers, mask)]  # columns: the view ticks'
    t0 = int(sig['stamp_ns'][0]) if sig['stamp_ns'].size else 0
    extras = [(T.TF_STATIC_TOPIC, T.TF_MESSAGE, t0, static_message(sk, t0)),
              (T.ROBOT_DESCRIPTION_TOPIC, T.STRING, t0, _T[T.STRING](robot_description(sk)))]
    return streams, extras


def static_message(sk: Skeleton, stamp_ns: int):
    """The /tf_static TFMessage of ``sk``'s fixed frames, stamped ``stamp_ns``."""
    return _T[T.TF_MESSAGE]([T.transform(parent, child, xyz, q, stamp_ns)
                             for parent, child, xyz, q in sk.static_transforms()])
