"""Ground truth from motion-capture markers (BRIEF stage 4, seed Eqs. 5-7).

Marker coordinates are in the lab frame ``mocap`` in metres, Y anterior, Z up
(the seed's axes). The pelvis, standing in for L5/S1 as in the seed, is the
mean of RASI and RPSI.

Angle conventions (all radians, 0 = upright, positive = flexion):

* torso flexion: the pelvis-to-RSHO line against the vertical. Seed Eq. 5
  gives the same angle as 90 deg minus the angle from the horizontal.
* thigh flexion: the pelvis-to-RKNE line against straight down, positive
  when the knee is anterior to the pelvis.
* hip flexion = torso flexion + thigh flexion: the angle the torsion spring
  between back plate and thigh cuff is wound through. Seed Eq. 7 measures the
  thigh alone against the horizontal; the spring sees the relative angle.

HD (Eq. 6) is the horizontal anterior distance from the pelvis to RFIN.
"""

from __future__ import annotations

import numpy as np


def pelvis(rasi: np.ndarray, rpsi: np.ndarray) -> np.ndarray:
    """L5/S1 proxy [m]: the mean of RASI and RPSI, shape (..., 3)."""
    return 0.5 * (np.asarray(rasi, dtype=float) + np.asarray(rpsi, dtype=float))


def torso_flexion_rad(rsho: np.ndarray, pelvis_m: np.ndarray) -> np.ndarray:
    """Torso flexion from vertical [rad] (Eq. 5, re-expressed from the vertical)."""
    d = np.asarray(rsho, dtype=float) - pelvis_m
    return np.arctan2(d[..., 1], d[..., 2])


def thigh_flexion_rad(rkne: np.ndarray, pelvis_m: np.ndarray) -> np.ndarray:
    """Thigh flexion from straight down [rad], positive with the knee forward."""
    d = np.asarray(rkne, dtype=float) - pelvis_m
    return np.arctan2(d[..., 1], -d[..., 2])


def hip_flexion_rad(rsho: np.ndarray, rkne: np.ndarray, pelvis_m: np.ndarray) -> np.ndarray:
    """Hip flexion [rad]: torso relative to thigh, 0 standing upright."""
    return torso_flexion_rad(rsho, pelvis_m) + thigh_flexion_rad(rkne, pelvis_m)


def hd_m(rfin: np.ndarray, pelvis_m: np.ndarray) -> np.ndarray:
    """Horizontal distance pelvis -> hand along Y [m] (Eq. 6)."""
    return np.asarray(rfin, dtype=float)[..., 1] - pelvis_m[..., 1]


def device_angles_rad(rsho: np.ndarray, rasi: np.ndarray, rpsi: np.ndarray, rkne: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(hip flexion, torso flexion) [rad] from the four markers, as the device would read them."""
    pel = pelvis(rasi, rpsi)
    return hip_flexion_rad(rsho, rkne, pel), torso_flexion_rad(rsho, pel)
