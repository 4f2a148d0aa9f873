"""``ergoskel calibrate``: the insole's constants from calibration trials (seed sections 3.4, 4.1).

Three fits, in the order each needs the one before:

1. **Sensor curves**, from a sensor-sweep bag (a dynamometer pressed on each
   sensor in turn, ``/calibration/applied_forces``): force = polynomial of
   voltage per sensor (3rd or 4th order, least squares on the unsaturated
   samples), with R^2.
2. **Force offset and COP weights**, from a weight-shift bag (standing on the
   plate, swaying heel to toe): the offset is the mean of plate force minus
   the sensor sum (Table 5); the weights alpha_i of Eq. 8 by nonlinear least
   squares (scipy) of the insole COP against the plate COP in the insole
   frame (plate COP minus the heel marker RHEE). Eq. 8 is scale-free in
   alpha, so the weights are reported scaled to the sum of the base ones.
3. **HD regression** (Eq. 9), from lift bags: insole force, COP and torso
   flexion against motion-capture HD (Eq. 6), least squares, with R^2.

The result is a full parameter file, the one ``ergoskel replay`` and the
nodes read: the base parameters with the fitted values in place.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as P
from scipy.optimize import least_squares

from ergoskel_common.params import build
from ergoskel_estimation import hd, kinematics
from ergoskel_sensing import cop, insole

from ergoskel_runtime import topics as T
from ergoskel_runtime.align import held
from ergoskel_runtime.bagio import BagError, read_topics
from ergoskel_runtime.graph import GraphParams

V = T.INSOLE_VOLTAGE.name
N = T.SENSOR_COUNT


@dataclasses.dataclass
class Fit:
    """What calibration found, with its goodness."""

    polys: list[tuple[float, ...]] | None = None
    poly_r2: list[float] | None = None
    force_offset_n: float | None = None
    cop_weights: tuple[float, ...] | None = None
    cop_rmse_m: float | None = None
    hd: hd.HdParams | None = None
    hd_r2: float | None = None
    hd_rmse_m: float | None = None
    samples: dict = dataclasses.field(default_factory=dict)


def _voltages(cols: dict) -> np.ndarray:
    return np.column_stack([cols[f'voltage{i}'] for i in range(N)])


def fit_sensor_curves(bag: Path, order: int, p: insole.InsoleParams
                      ) -> tuple[list[tuple[float, ...]], list[float], int]:
    """Per-sensor force(voltage) polynomials (ascending powers), their R^2 and samples used."""
    cols = read_topics(bag, [T.INSOLE_VOLTAGE, T.APPLIED_FORCES])
    v = _voltages(cols[V])
    f = np.column_stack([cols[T.APPLIED_FORCES.name][f'force{i}'] for i in range(N)])
    if v.shape != f.shape or not np.array_equal(cols[V]['stamp_ns'],
                                                cols[T.APPLIED_FORCES.name]['stamp_ns']):
        raise BagError(f'{bag}: voltages and applied forces are not stamped sample for sample')
    polys, r2s, used = [], [], 0
    for i in range(N):
        # Every sample below full scale, the unloaded ones too: they pin the curve at 0 N.
        ok = (v[:, i] < p.full_scale_voltage_v) & np.isfinite(v[:, i])
        if np.count_nonzero(ok) < 4 * (order + 1):
            raise BagError(f'{bag}: sensor {i + 1} has {np.count_nonzero(ok)} usable sweep '
                           f'samples; a {order}th-order fit needs {4 * (order + 1)}')
        coef = P.polyfit(v[ok, i], f[ok, i], order)
        resid = f[ok, i] - P.polyval(v[ok, i], coef)
        r2s.append(1.0 - float(np.sum(resid ** 2) / np.sum((f[ok, i] - f[ok, i].mean()) ** 2)))
        polys.append(tuple(float(c) for c in np.pad(coef, (0, 4 - order))))
        used += int(np.count_nonzero(ok))
    return polys, r2s, used


def _sole_cop_truth(cols: dict, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plate force [N] and plate COP in the insole frame [m] at the stamps ``at``."""
    w = cols[T.FORCEPLATE_WRENCH.name]
    c = cols[T.FORCEPLATE_COP.name]
    heel = cols[T.MARKER_TOPICS['RHEE'].name]
    fz = held(w['stamp_ns'], w['fz'], at)
    cop_y = held(c['stamp_ns'], c['y'], at)
    return fz, cop_y - held(heel['stamp_ns'], heel['y'], at)


def fit_offset_and_weights(bag: Path, p: GraphParams) -> tuple[float, tuple, float, int]:
    """Force offset [N], COP weights (scaled to the base sum), COP RMSE [m], samples used."""
    cols = read_topics(bag, [T.INSOLE_VOLTAGE, T.FORCEPLATE_WRENCH, T.FORCEPLATE_COP,
                             T.MARKER_TOPICS['RHEE']])
    t = cols[V]['stamp_ns']
    forces, sat = insole.sensor_forces(_voltages(cols[V]), p.insole)
    fz, cop_true = _sole_cop_truth(cols, t)
    ok = ~np.any(sat, axis=1) & np.all(np.isfinite(forces), axis=1) & np.isfinite(cop_true)
    ok &= forces.sum(axis=1) > p.cop.min_force_n
    if np.count_nonzero(ok) < 50:
        raise BagError(f'{bag}: {np.count_nonzero(ok)} unsaturated loaded samples; '
                       'a weight-shift trial needs at least 50')
    offset = float(np.mean(fz[ok] - forces[ok].sum(axis=1)))
    x = np.asarray(p.cop.sensor_x_m)
    fo, ct = forces[ok], cop_true[ok]

    def resid(log_w):  # log: the weights stay positive
        wf = fo * np.exp(log_w)
        return (wf @ x) / wf.sum(axis=1) - ct

    sol = least_squares(resid, np.log(np.asarray(p.cop.weights)), method='lm')
    w = np.exp(sol.x)
    w *= sum(p.cop.weights) / w.sum()
    return offset, tuple(float(a) for a in w), float(np.sqrt(np.mean(sol.fun ** 2))), int(ok.sum())


def hd_samples(bag: Path, p: GraphParams) -> tuple[np.ndarray, ...]:
    """Insole force, insole COP, torso flexion and motion-capture HD, one row per sample."""
    cols = read_topics(bag, [T.INSOLE_VOLTAGE, T.JOINT_STATES,
                             *(T.MARKER_TOPICS[m] for m in ('RASI', 'RPSI', 'RFIN'))])
    t = cols[V]['stamp_ns']
    forces, _ = insole.sensor_forces(_voltages(cols[V]), p.insole)
    total = insole.total_force(forces, p.insole)
    cop_m = cop.cop_x(forces, p.cop)
    j = cols[T.JOINT_STATES.name]
    theta = held(j['stamp_ns'], j['torso_flexion_rad'], t)

    def marker(name):
        m = cols[T.MARKER_TOPICS[name].name]
        return np.column_stack([held(m['stamp_ns'], m[a], t) for a in 'xyz'])

    truth = kinematics.hd_m(marker('RFIN'), kinematics.pelvis(marker('RASI'), marker('RPSI')))
    return total, cop_m, theta, truth


def calibrate(sweep: Path | None = None, weight_shift: Path | None = None,
              lifts: Sequence[Path] = (), base: GraphParams | None = None, order: int = 4
              ) -> tuple[GraphParams, Fit]:
    """The base parameters with every constant the given trials can fit replaced by its fit."""
    if order not in (3, 4):
        raise ValueError(f'polynomial order must be 3 or 4, got {order}')
    params = base or GraphParams()
    fit = Fit()
    if sweep is not None:
        fit.polys, fit.poly_r2, fit.samples['sweep'] = fit_sensor_curves(
            Path(sweep), order, params.insole)
        params = params.updated('insole', {f'ffs{i + 1}_poly': fit.polys[i] for i in range(N)})
    if weight_shift is not None:
        fit.force_offset_n, fit.cop_weights, fit.cop_rmse_m, fit.samples['weight_shift'] = \
            fit_offset_and_weights(Path(weight_shift), params)
        params = params.updated('insole', {'force_offset_n': fit.force_offset_n})
        params = params.updated('cop', {'weights': fit.cop_weights})
    if lifts:
        rows = [hd_samples(Path(b), params) for b in lifts]
        cat = [np.concatenate([r[k] for r in rows]) for k in range(4)]
        fit.hd, fit.hd_r2 = hd.fit(*cat)
        pred = hd.hd_m(*cat[:3], fit.hd)
        fit.hd_rmse_m = float(np.sqrt(np.nanmean((pred - cat[3]) ** 2)))
        fit.samples['lifts'] = int(np.count_nonzero(np.isfinite(pred)))
        params = dataclasses.replace(params, hd=build(hd.HdParams, dataclasses.asdict(fit.hd)))
    return params, fit


def format_report(fit: Fit) -> str:
    lines = []
    if fit.polys is not None:
        lines.append(f'sensor curves ({fit.samples["sweep"]} sweep samples):')
        for i, (c, r2) in enumerate(zip(fit.polys, fit.poly_r2)):
            lines.append(f'  ffs{i + 1}: R^2 {r2:.5f}  force = '
                         + ' + '.join(f'{a:.5g} V^{k}' for k, a in enumerate(c)) + ' [N]')
    if fit.cop_weights is not None:
        lines.append(f'force offset {fit.force_offset_n:.2f} N; COP weights '
                     + ', '.join(f'{w:.4f}' for w in fit.cop_weights)
                     + f' (COP RMSE {1e3 * fit.cop_rmse_m:.2f} mm, '
                       f'{fit.samples["weight_shift"]} samples)')
    if fit.hd is not None:
        h = fit.hd
        lines.append(f'HD = {h.beta_force_m_per_n:.4e} m/N F + {h.beta_cop:.5f} COP + '
                     f'{h.beta_torso_m_per_rad:.5f} m/rad theta + {h.epsilon_m:.5f} m '
                     f'(R^2 {fit.hd_r2:.4f}, RMSE {1e3 * fit.hd_rmse_m:.1f} mm, '
                     f'{fit.samples["lifts"]} samples)')
    return '\n'.join(lines)
