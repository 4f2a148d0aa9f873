"""What the viewer draws besides the body: COP, HD, the load, the hip torques, the supervisor.

One :class:`ViewParams` block (node ``view``) sets how often and how big; the
markers' values are plain numbers per view sample (floats or arrays), which the
replay writes in bulk and the view node puts into its messages:

* ``cop``: a sphere on the right sole at the insole's COP (hidden while it is
  undefined, the foot unloaded);
* ``hd``: a line from L5/S1 forward by HD, then down to the hands: HD is the
  horizontal lever arm of the load;
* ``load``: a box held at the hands, its volume the estimated mass at
  ``load_density_kg_m3`` (hidden below 50 g);
* ``required_torque``, ``spring_torque``, ``motor_torque``: arrows along the hip
  unit's axis (X, the wearer's right), ``torque_arrow_m_per_nm`` long per N.m,
  pointing right for an extending torque (the right-hand rule): tau_1, the
  spring's tau_2 and the motor's setpoint tau* (on the sample grid, as the
  others: what the motor delivers also has the supervisor's watchdog ticks);
* ``supervisor``: a sphere on the hip unit, green while the supervisor lets the
  command through, amber while it ramps or warns, red once tripped.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ergoskel_common import contract as C
from ergoskel_common.params import param
from ergoskel_estimation.dynamics import posture_m

from .skeleton import Skeleton


@dataclasses.dataclass(frozen=True)
class ViewParams:
    """How the view is drawn (ROS node name ``view``)."""

    publish_period_s: float = param(
        0.02, unit='s', low=0.001, high=1.0,
        doc='one view (/tf, /view/markers) per this much of sample time: the first sample '
            'of each period; a viewer draws at 30-60 Hz, so 50 Hz costs a 1 kHz graph little')
    torque_arrow_m_per_nm: float = param(
        0.005, unit='m/(N.m)', low=1e-4, high=0.1,
        doc='length of the torque arrows at the hip per N.m')
    load_density_kg_m3: float = param(
        250.0, unit='kg/m^3', low=10.0, high=20000.0,
        doc='density of the box drawn for the load: its side is (mass / density)^(1/3)')


ARROW, CUBE, SPHERE, LINE_STRIP = 0, 1, 2, 4  # visualization_msgs/Marker types
NAMESPACE = 'ergoskel'


@dataclasses.dataclass(frozen=True)
class MarkerSpec:
    """What does not change in one marker: its id (its place in the array), type, frame,
    colour (rgb) and how many points it has."""

    name: str
    kind: int
    frame: str
    rgb: tuple
    points: int = 0


MARKERS = (
    MarkerSpec('cop', SPHERE, C.INSOLE_FRAME, (1.0, 0.85, 0.1)),
    MarkerSpec('hd', LINE_STRIP, C.L5S1_FRAME, (1.0, 0.5, 0.0), points=3),
    MarkerSpec('load', CUBE, C.L5S1_FRAME, (0.6, 0.45, 0.25)),
    MarkerSpec('required_torque', ARROW, C.HIP_FRAME, (0.85, 0.15, 0.15), points=2),
    MarkerSpec('spring_torque', ARROW, C.HIP_FRAME, (0.2, 0.7, 0.2), points=2),
    MarkerSpec('motor_torque', ARROW, C.HIP_FRAME, (0.15, 0.35, 0.85), points=2),
    MarkerSpec('supervisor', SPHERE, C.HIP_FRAME, (0.2, 0.8, 0.2)),
)
ARROW_SCALE = (0.012, 0.03, 0.03)     # shaft and head diameter, head length [m]
ARROW_HEIGHTS_M = {'required_torque': 0.10, 'spring_torque': 0.14, 'motor_torque': 0.18}
LEVEL_RGB = {0: (0.2, 0.8, 0.2), 1: (1.0, 0.65, 0.0), 2: (0.9, 0.1, 0.1)}  # OK, WARN, ERROR
MIN_LOAD_KG = 0.05


def view_samples(stamp_ns: np.ndarray, period_s: float) -> np.ndarray:
    """Which samples (sorted stamps, ns) are drawn: the first of each ``period_s`` of
    sample time (period boundaries on the clock, so the live node, which sees the
    samples one by one, picks the same ones)."""
    bucket = np.asarray(stamp_ns, dtype=np.int64) // int(round(period_s * 1e9))
    keep = np.ones(bucket.size, dtype=bool)
    keep[1:] = bucket[1:] > bucket[:-1]
    return keep


def marker_values(sk: Skeleton, vp: ViewParams, *, torso_rad, hip_rad, hd_m, cop_m, load_kg,
                  required_nm, spring_nm, motor_nm, level) -> dict:
    """name -> {'position', 'scale', 'rgba', 'points'} of each marker of :data:`MARKERS`:
    tuples of floats or of arrays over the view samples (``level``: the supervisor's
    diagnostic level, 0 OK, 1 WARN, 2 ERROR)."""
    th, hd, cop, mass, level = (np.asarray(x, dtype=float) for x in (
        torso_rad, hd_m, cop_m, load_kg, level))
    zero, one = np.zeros_like(th), np.ones_like(th)
    pose = posture_m(th, np.asarray(hip_rad, dtype=float) - th, hd, sk.p)
    drop = pose['hand'][1] - pose['l5s1'][1]   # the hands below L5/S1 (negative: below)
    seen = np.isfinite(cop)
    side = np.cbrt(np.maximum(mass, 0.0) / vp.load_density_kg_m3)
    held = mass >= MIN_LOAD_KG

    def shown(rgb, visible):
        return (*(c * one for c in rgb), np.where(visible, 1.0, 0.0))

    out = {
        'cop': {'position': (np.where(seen, cop, 0.0), zero, zero),
                'scale': (0.03 * one,) * 3, 'rgba': shown(MARKERS[0].rgb, seen), 'points': ()},
        'hd': {'position': (zero, zero, zero), 'scale': (0.01 * one, zero, zero),
               'rgba': shown(MARKERS[1].rgb, np.isfinite(hd)),
               'points': ((zero, zero, zero), (zero, hd, zero), (zero, hd, drop))},
        'load': {'position': (zero, hd, drop),
                 'scale': (np.maximum(side, 1e-3),) * 3, 'rgba': shown(MARKERS[2].rgb, held),
                 'points': ()},
    }
    for spec, torque in zip(MARKERS[3:6], (required_nm, spring_nm, motor_nm)):
        t = np.asarray(torque, dtype=float)
        z = ARROW_HEIGHTS_M[spec.name] * one
        length = np.where(np.isfinite(t), t * vp.torque_arrow_m_per_nm, 0.0)
        out[spec.name] = {'position': (zero, zero, zero),
                          'scale': tuple(s * one for s in ARROW_SCALE),
                          'rgba': shown(spec.rgb, np.isfinite(t)),
                          'points': ((zero, zero, z), (length, zero, z))}
    lvl = np.clip(np.nan_to_num(level, nan=2.0), 0, 2).astype(int)
    rgb = np.array([LEVEL_RGB[k] for k in range(3)])[lvl]
    out['supervisor'] = {'position': (zero, zero, zero), 'scale': (0.07 * one,) * 3,
                         'rgba': (rgb[..., 0], rgb[..., 1], rgb[..., 2], one), 'points': ()}
    return out
