"""A virtual insole: the voltages the four sensors would have given under a plate's load.

Given the foot's vertical force F [N] and its COP along the sole c [m] (in
the ``right_insole`` frame, forward from the heel edge), it finds sensor
forces F_i that the stack's own insole model turns back into exactly F and
c, and the voltages that give those forces:

* total (insole.total_force): sum F_i + offset = F;
* COP (cop.cop_x, Eq. 8): sum a_i F_i X_i / sum a_i F_i = c;
* each F_i at least what its sensor reads at 0 V (the calibration
  polynomial's constant, which ``insole.sensor_forces`` never lets below 0),
  and among all such loads the one of least sum of squares (the load
  shared as evenly as the COP allows; found exactly, over every subset of
  loaded sensors);
* the voltage of F_i: its calibration polynomial inverted on 0 V..full scale
  (increasing there, which ``InsoleParams.check`` guarantees).

What no insole could show is reported, not hidden: a load under the
offset plus the sensors' zero readings (the insole reads its floor), a COP
behind the heel sensor or ahead of the hallux sensor (held at the nearer
one), and a sensor past full scale or its rating (it reads saturated).
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.polynomial import polynomial as P

from ergoskel_sensing.cop import CopParams
from ergoskel_sensing.insole import SENSOR_COUNT, InsoleParams

_GRID = 20001  # voltage steps of the inverse: 0.2 mV at 4 V, ~1e-5 N of interpolation error


def sensor_loads(force_n: np.ndarray, cop_m: np.ndarray, insole: InsoleParams, cop: CopParams
                 ) -> tuple[np.ndarray, dict]:
    """Sensor forces (n, 4) [N] that give ``force_n`` and ``cop_m`` back; and what was clipped."""
    force_n = np.asarray(force_n, dtype=float)
    x = np.asarray(cop.sensor_x_m)
    alpha = np.asarray(cop.weights)
    floor = np.maximum(insole.polys[:, 0], 0.0)           # each sensor's reading at 0 V
    c = np.clip(np.asarray(cop_m, dtype=float), x[0], x[-1])
    behind_or_ahead = np.isfinite(cop_m) & (c != cop_m)
    spare = force_n - insole.force_offset_n - floor.sum()  # what the sensors must add
    light = ~(spare > 0)
    spare = np.where(light, 0.0, spare)
    c = np.where(np.isfinite(c), c, 0.5 * (x[0] + x[-1]))
    a = alpha[None, :] * (x[None, :] - c[:, None])         # Eq. 8 as sum a_i F_i = 0
    rhs = np.stack([spare, -(a * floor).sum(axis=1)], axis=1)
    best = np.full((force_n.size, SENSOR_COUNT), np.nan)
    best_norm = np.full(force_n.size, np.inf)
    for size in range(1, SENSOR_COUNT + 1):
        for subset in itertools.combinations(range(SENSOR_COUNT), size):
            s = list(subset)
            A = np.stack([np.ones((force_n.size, size)), a[:, s]], axis=1)  # (n, 2, size)
            if size == 1:   # one sensor: only where it alone satisfies both rows
                g = spare[:, None]
                ok = np.abs(a[:, s[0]] * spare - rhs[:, 1]) <= 1e-9 * (1.0 + spare)
            else:
                gram = A @ A.transpose(0, 2, 1)
                det = np.linalg.det(gram)
                ok = np.abs(det) > 1e-18
                safe = np.where(ok[:, None, None], gram, np.eye(2))
                g = (A.transpose(0, 2, 1) @ np.linalg.solve(safe, rhs[:, :, None]))[:, :, 0]
                ok &= np.all(g >= -1e-9, axis=1)
            norm = np.sum(g ** 2, axis=1)
            take = ok & (norm < best_norm - 1e-12)
            if np.any(take):
                full = np.zeros((force_n.size, SENSOR_COUNT))
                full[:, s] = np.maximum(g, 0.0)
                best[take] = full[take]
                best_norm[take] = norm[take]
    # No even share reaches a COP on (or within the zero readings of) an end sensor: all
    # the spare load goes on the sensor nearest to it, the nearest COP an insole can show.
    unreached = ~np.isfinite(best[:, 0])
    nearest = np.argmin(np.abs(x[None, :] - c[:, None]), axis=1)
    best[unreached] = 0.0
    best[unreached, nearest[unreached]] = spare[unreached]
    held = behind_or_ahead | (unreached & ~light)
    return floor[None, :] + best, {'below_floor_samples': int(np.count_nonzero(light)),
                                   'cop_held_samples': int(np.count_nonzero(held))}


def voltages(loads_n: np.ndarray, insole: InsoleParams) -> tuple[np.ndarray, int]:
    """Voltages (n, 4) [V] whose calibrated forces are ``loads_n``; and how many saturate."""
    v = np.linspace(0.0, insole.full_scale_voltage_v, _GRID)
    out = np.empty_like(loads_n, dtype=float)
    saturated = np.zeros(loads_n.shape, bool)
    for i, poly in enumerate(insole.polys):
        f = P.polyval(v, poly)
        top = min(f[-1], insole.force_max_n)
        saturated[:, i] = loads_n[:, i] >= top
        out[:, i] = np.interp(loads_n[:, i], f, v)
        out[saturated[:, i], i] = insole.full_scale_voltage_v
    return out, int(np.count_nonzero(saturated.any(axis=1)))


def virtual_insole(force_n: np.ndarray, cop_m: np.ndarray, insole: InsoleParams | None = None,
                   cop: CopParams | None = None) -> tuple[np.ndarray, dict]:
    """Voltages (n, 4) [V] of the insole under ``force_n`` at ``cop_m``; and what it cannot show."""
    insole, cop = insole or InsoleParams(), cop or CopParams()
    loads, facts = sensor_loads(force_n, cop_m, insole, cop)
    volts, facts['saturated_samples'] = voltages(loads, insole)
    return volts, facts
