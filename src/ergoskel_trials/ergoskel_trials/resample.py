"""Signals recorded at a lab's rates, on the controller's ticks.

* Markers and what is derived from them (angles, their rates) are smooth
  motion sampled at 50-2000 Hz: a cubic spline through the samples
  (``scipy.interpolate.CubicSpline``, not-a-knot ends) puts them on the ticks.
* Analog signals (force plate, insole, angle channels) may step and may be
  noisy: linear interpolation, which never overshoots a step.
* Going down in rate (a 2 kHz plate onto 1 kHz ticks) would alias what lies
  above the new Nyquist frequency, so the signal is first low-passed:
  a 4th-order Butterworth at :data:`ANTI_ALIAS_FRACTION` of the new rate, run
  forward and backward (``scipy.signal.sosfiltfilt``: no phase lag, so the
  stamps stay true). Going up needs no filter.

Ticks run from the first sample to the last sample every signal covers, so
nothing is extrapolated.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt

ANTI_ALIAS_FRACTION = 0.4   # cut-off / new rate: 400 Hz for 1 kHz ticks, under the 500 Hz Nyquist


def ticks_s(duration_s: float, rate_hz: float) -> np.ndarray:
    """Tick times [s] from 0 to ``duration_s`` inclusive (within a nanosecond)."""
    return np.arange(int(np.floor(duration_s * rate_hz + 1e-6)) + 1) / rate_hz


def _anti_alias(y: np.ndarray, from_hz: float, to_hz: float) -> np.ndarray:
    """``y`` (samples along axis 0) low-passed for ``to_hz`` when that is below ``from_hz``."""
    if to_hz >= from_hz or y.shape[0] < 16:
        return y
    sos = butter(4, ANTI_ALIAS_FRACTION * to_hz, fs=from_hz, output='sos')
    return sosfiltfilt(sos, y, axis=0)


def smooth(y: np.ndarray, from_hz: float, t_s: np.ndarray, to_hz: float) -> np.ndarray:
    """Smooth motion sampled at ``from_hz`` (from t = 0) at the times ``t_s``: a cubic spline."""
    y = _anti_alias(np.asarray(y, dtype=float), from_hz, to_hz)
    return CubicSpline(np.arange(y.shape[0]) / from_hz, y, axis=0)(t_s)


def analog(y: np.ndarray, from_hz: float, t_s: np.ndarray, to_hz: float) -> np.ndarray:
    """An analog signal sampled at ``from_hz`` (from t = 0) at ``t_s``: linear interpolation.

    NaN samples (a COP where the plate is unloaded) are held from the nearest
    defined sample for the filter, and NaN again wherever a tick falls within
    a sample of one.
    """
    y = np.asarray(y, dtype=float)
    t = np.arange(y.shape[0]) / from_hz
    flat = y.reshape(y.shape[0], -1)
    out = np.empty((t_s.size, flat.shape[1]))
    for j in range(flat.shape[1]):
        col = flat[:, j]
        bad = ~np.isfinite(col)
        if np.all(bad):
            out[:, j] = np.nan
            continue
        if np.any(bad):
            col = np.interp(t, t[~bad], col[~bad])
        out[:, j] = np.interp(t_s, t, _anti_alias(col, from_hz, to_hz))
        if np.any(bad):
            near = np.interp(t_s, t, bad.astype(float))
            out[near > 0, j] = np.nan
    return out.reshape((t_s.size,) + y.shape[1:])
