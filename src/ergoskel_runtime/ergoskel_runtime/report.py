"""What a replay says about a trial: summary numbers and figures like the seed's Figure 27."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from ergoskel_control.safety import ARMED, ESTOPPED, Fault

from ergoskel_common import contract as C

from . import topics as T


# The signals each summary number is made from: where one is undefined, they say why.
_MADE_FROM = {
    'peak_required_torque_nm': ('body_torque_nm',),
    'peak_spring_torque_nm': ('spring_torque_nm',),
    'peak_command_torque_nm': ('command_torque_nm',),
    'peak_measured_torque_nm': ('joint_torque_nm',),
    'tracking_rmse_nm': ('command_torque_nm', 'joint_torque_nm'),
    'tracking_max_abs_error_nm': ('command_torque_nm', 'joint_torque_nm'),
    'peak_current_a': ('current_a',),
    'peak_current_command_a': ('current_cmd_a',),
    'peak_voltage_v': ('voltage_v_motor',),
    'peak_motor_speed_rad_s': ('motor_speed_rad_s',),
    'peak_bcf_unassisted_n': ('bcf_n',),
    'peak_bcf_assisted_n': ('bcf_assisted_n',),
    'peak_bcf_reduction_percent': ('bcf_n', 'bcf_assisted_n'),
    'mean_bcf_reduction_percent': ('bcf_n', 'bcf_assisted_n'),
}


def _why_undefined(key: str, value: float, sig: dict, t: np.ndarray) -> str:
    """One line on why ``key`` came out ``value`` (NaN or infinite)."""
    if key == 'sample_rate_hz':
        return 'fewer than two samples: no sample period'
    reasons = []
    names = [name for name in _MADE_FROM.get(key, ()) if sig[name].size]
    for name in names:
        bad = ~np.isfinite(sig[name])
        if np.any(bad):
            k = int(np.argmax(bad))
            reasons.append(f'{name} is not finite at {int(np.count_nonzero(bad))} of '
                           f'{bad.size} samples (first at t = {t[k]:.3f} s)')
    if reasons:
        return '; '.join(reasons)
    if math.isinf(value) and names:
        big = max(float(np.max(np.abs(sig[name]))) for name in names)
        return (f'it comes out {value}: {" and ".join(names)} are finite but reach '
                f'{big:.3g}, past what the number can hold')
    return f'it comes out {value} (no finite reading to take it from)'


def strict_numbers(summary: dict, sig: dict) -> dict:
    """``summary`` with every NaN or infinite number replaced by None (JSON ``null``) and
    ``KEY_why`` beside it, so that summary.json is strict JSON."""
    t = time_s(sig)
    out = {}
    for key, value in summary.items():
        out[key] = value
        if isinstance(value, float) and not math.isfinite(value):
            out[key] = None
            out[f'{key}_why'] = _why_undefined(key, value, sig, t)
    return out


def _rms(x: np.ndarray) -> float:
    """Root mean square; inf where the squares overflow (strict_numbers then says why)."""
    if not x.size:
        return math.nan
    with np.errstate(over='ignore'):
        return float(np.sqrt(np.mean(x ** 2)))


def summarize(sig: dict, params) -> dict:
    """The summary numbers of a run (SI units, named in each key); NaN where a number is
    undefined (:func:`strict_numbers` makes them summary.json's nulls)."""
    t = time_s(sig)
    real = sig['real']
    err = (sig['command_torque_nm'] - sig['joint_torque_nm'])[real]
    bcf0, bcf1 = sig['bcf_n'], sig['bcf_assisted_n']
    dt = float(np.median(np.diff(sig['stamp_ns']))) * 1e-9 if t.size > 1 else math.nan
    return {
        'samples': int(np.count_nonzero(real)),
        'watchdog_ticks': int(t.size - np.count_nonzero(real)),
        'duration_s': float(t[-1]) if t.size else 0.0,
        'sample_rate_hz': 1.0 / dt,
        'peak_required_torque_nm': float(np.max(sig['body_torque_nm'])),
        'peak_spring_torque_nm': float(np.max(sig['spring_torque_nm'])),
        'peak_command_torque_nm': float(np.max(sig['command_torque_nm'])),
        'peak_measured_torque_nm': float(np.max(sig['joint_torque_nm'])),
        'tracking_rmse_nm': _rms(err),
        'tracking_max_abs_error_nm': float(np.max(np.abs(err))) if err.size else math.nan,
        'peak_current_a': float(np.max(np.abs(sig['current_a']))),
        'peak_current_command_a': float(np.max(np.abs(sig['current_cmd_a']))),
        'peak_voltage_v': float(np.max(np.abs(sig['voltage_v_motor']))),
        'peak_motor_speed_rad_s': float(np.max(np.abs(sig['motor_speed_rad_s']))),
        'peak_bcf_unassisted_n': float(np.max(bcf0)),
        'peak_bcf_assisted_n': float(np.max(bcf1)),
        'peak_bcf_reduction_percent': float(100.0 * (1.0 - np.max(bcf1) / np.max(bcf0))),
        'mean_bcf_reduction_percent': float(100.0 * (1.0 - np.mean(bcf1) / np.mean(bcf0))),
        'saturated_samples_per_sensor': [int(x) for x in np.sum(sig['saturated'], axis=0)],
        'assist_percent': params.required_torque.assist_percent,
        'current_limit_a': params.pid.current_limit_a,
        'safety': safety_summary(sig, params),
    }


def safety_summary(sig: dict, params) -> dict:
    """What the supervisor did: trips, re-arms, time stopped, faults seen."""
    events = sig['safety_events']
    state = sig['safety_state']
    dt = params.safety.sample_period_s
    bits = sig['fault_bits']
    seen = {f.name.lower(): int(np.count_nonzero(bits & int(f))) for f in Fault}
    t0 = int(sig['stamp_ns'][0]) if sig['stamp_ns'].size else 0
    return {
        'trips': sum(e.kind == 'trip' for e in events),
        'rearms': sum(e.kind == 'rearm' for e in events),
        'stopped_s': float(np.count_nonzero(state != ARMED) * dt),
        'estopped_s': float(np.count_nonzero(state == ESTOPPED) * dt),
        'ticks_with_fault': {k: v for k, v in seen.items() if v},
        'peak_safe_current_a': float(np.max(sig['safe_current_a'], initial=0.0)),
        'zero_within_s': params.safety.zero_within_s,
        'events': [dict(e.as_dict(), t_s=(e.stamp_ns - t0) * 1e-9) for e in events[:100]],
        'events_not_listed': max(len(events) - 100, 0),
    }


def diagnostics(sig: dict) -> list[tuple[str, str, int, object]]:
    """The supervisor's events as /diagnostics messages, as the safety node publishes them."""
    return [(T.DIAGNOSTICS_TOPIC, T.DIAGNOSTIC_ARRAY, e.stamp_ns,
             T.diagnostic(e.stamp_ns, e.level, e.message, e.values()))
            for e in sig['safety_events']]


def human_summary(summary: dict) -> str:
    s = {k: _Shown(v) for k, v in summary.items()}
    return '\n'.join([
        f"{s['samples']} samples, {s['duration_s']:.2f} s at {s['sample_rate_hz']:.0f} Hz, "
        f"assist {s['assist_percent']:.0f} %",
        f"torque  required peak {s['peak_required_torque_nm']:6.1f} N.m, "
        f"motor command peak {s['peak_command_torque_nm']:6.1f} N.m, "
        f"delivered peak {s['peak_measured_torque_nm']:6.1f} N.m",
        f"tracking error RMSE {s['tracking_rmse_nm']:.3f} N.m, "
        f"max {s['tracking_max_abs_error_nm']:.3f} N.m",
        f"motor   current peak {s['peak_current_a']:.2f} A (limit {s['current_limit_a']:.1f} A), "
        f"voltage peak {s['peak_voltage_v']:.1f} V, "
        f"speed peak {s['peak_motor_speed_rad_s']:.0f} rad/s",
        f"BCF     peak {s['peak_bcf_unassisted_n']:.0f} N -> {s['peak_bcf_assisted_n']:.0f} N "
        f"with the device ({s['peak_bcf_reduction_percent']:.1f} % less; "
        f"{s['mean_bcf_reduction_percent']:.1f} % less on average)",
        _safety_line(summary['safety']),
        *_gaps_lines(summary.get('input_gaps', [])),
    ] + ([f"input   {summary['input_provenance']}"] if summary.get('input_provenance') else []))


class _Shown:
    """A summary number for the printed report: 'undefined' where summary.json has null."""

    def __init__(self, value) -> None:
        self.value = value

    def __format__(self, spec: str) -> str:
        return 'undefined' if self.value is None else format(self.value, spec)


def _gaps_lines(gaps: list) -> list[str]:
    """The input gaps of a replay, the first five with their times."""
    if not gaps:
        return []
    shown = ', '.join(f"{g['topic']} {g['from_s']:.3f}-{g['to_s']:.3f} s "
                      f"({g['missing_samples']} missing)" for g in gaps[:5])
    more = f' and {len(gaps) - 5} more' if len(gaps) > 5 else ''
    return [f'inputs  {len(gaps)} gap(s): {shown}{more}']


def _safety_line(s: dict) -> str:
    if not s['trips']:
        return 'safety  no trips'
    first = s['events'][0]
    return (f"safety  {s['trips']} trip(s), {s['rearms']} re-arm(s), motor stopped "
            f"{s['stopped_s']:.2f} s; first at {first['t_s']:.3f} s: {first['message']}")


def figures(sig: dict, out_dir: Path) -> list[Path]:
    """Every figure of :data:`FIGURES`, one after another in this process."""
    return [draw(sig, out_dir / name) for name, draw in FIGURES]


def pyplot():
    """matplotlib's pyplot on the Agg backend: figures are files here, never windows."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


_ROUND_STEPS = (1, 2, 2.5, 5, 10)   # tick steps people read at a glance: 0, 25, 50 or 0, 200, 400


def _axes(plt, rows: int):
    """Stacked panels sharing time. Five ticks an axis at most: making and drawing the ticks
    is most of what a figure costs, and these are read by eye."""
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(rows, 1, figsize=(9, 10), sharex=True)
    ax[0].xaxis.set_major_locator(MaxNLocator(5, steps=_ROUND_STEPS))
    for a in ax:
        a.yaxis.set_major_locator(MaxNLocator(5, steps=_ROUND_STEPS))
    return fig, ax


def png_bytes(draw, *args) -> bytes:
    """What ``draw(*args, file)`` writes, as PNG bytes: drawn in whatever process, written by
    the caller alone, so that an output folder is whole or absent."""
    buf = io.BytesIO()
    draw(*args, buf)
    return buf.getvalue()


def save_png(fig, path) -> None:
    """``fig`` as PNG to a path or a binary file, then closed. Fast compression: zlib's
    default level would double the time a figure takes."""
    fig.savefig(path, format='png', dpi=110, pil_kwargs={'compress_level': 1})
    pyplot().close(fig)


def time_s(sig: dict) -> np.ndarray:
    """Seconds from a run's first sample."""
    return (sig['stamp_ns'] - sig['stamp_ns'][0]) * 1e-9


def _save(fig, path: Path) -> None:
    """Fixed margins: constrained layout would add half again to a stacked figure's time."""
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.05, top=0.95, hspace=0.12)
    save_png(fig, path)


def torque_figure(sig: dict, path: Path) -> Path:
    """Torque, torque error, current and speed against time, as the seed's Figure 27."""
    plt = pyplot()
    t = time_s(sig)
    fig, ax = _axes(plt, 4)
    ax[0].plot(t, sig['body_torque_nm'], label='required, tau_1', lw=1)
    ax[0].plot(t, sig['spring_torque_nm'], label='spring, tau_2', lw=1)
    ax[0].plot(t, sig['command_torque_nm'], label='motor command, tau*', lw=1.5)
    ax[0].plot(t, sig['joint_torque_nm'], '--', label='motor delivered', lw=1)
    ax[0].set_ylabel('torque [N.m]')
    ax[0].legend(loc='upper right', fontsize=8)
    ax[1].plot(t, sig['command_torque_nm'] - sig['joint_torque_nm'], lw=1)
    ax[1].set_ylabel('torque error [N.m]')
    ax[2].plot(t, sig['current_a'], lw=1, label='armature')
    ax[2].plot(t, sig['current_cmd_a'], '--', lw=1, label='PID command')
    stopped = sig['safety_state'] != ARMED
    if np.any(stopped):
        ax[2].fill_between(t, 0, 1, where=stopped, transform=ax[2].get_xaxis_transform(),
                           color='tab:red', alpha=0.15, label='supervisor stopped')
    ax[2].set_ylabel('current [A]')
    ax[2].legend(loc='upper right', fontsize=8)
    ax[3].plot(t, sig['motor_speed_rad_s'], lw=1)
    ax[3].set_ylabel('motor speed [rad/s]')
    ax[3].set_xlabel('time [s]')
    fig.suptitle('Torque, torque error, current and speed (cf. seed Figure 27)')
    _save(fig, path)
    return path


def estimation_figure(sig: dict, path: Path) -> Path:
    """Angles, insole forces, COP and HD, and BCF against time."""
    plt = pyplot()
    t = time_s(sig)
    fig, ax = _axes(plt, 4)
    ax[0].plot(t, np.degrees(sig['torso_flexion_rad']), label='torso flexion', lw=1)
    ax[0].plot(t, np.degrees(sig['hip_flexion_rad']), label='hip flexion', lw=1)
    ax[0].set_ylabel('angle [deg]')
    ax[0].legend(loc='upper right', fontsize=8)
    ax[1].plot(t, sig['force_n'], lw=1)
    ax[1].plot(t, sig['total_force_n'], 'k', lw=1.2)
    ax[1].set_ylabel('insole force [N]')
    ax[1].legend(['FFS 1', 'FFS 2', 'FFS 3', 'FFS 4', 'total + offset'], fontsize=8,
                 loc='upper right')
    ax[2].plot(t, 1000 * sig['cop_m'], lw=1, label='COP along sole')
    ax[2].plot(t, 1000 * sig['hd_m'], lw=1, label='HD (predicted)')
    ax[2].set_ylabel('[mm]')
    ax[2].legend(loc='upper right', fontsize=8)
    ax[3].plot(t, sig['bcf_n'], lw=1, label='unassisted')
    ax[3].plot(t, sig['bcf_assisted_n'], lw=1, label='with device')
    ax[3].set_ylabel('BCF [N]')
    ax[3].set_xlabel('time [s]')
    ax[3].legend(loc='upper right', fontsize=8)
    fig.suptitle('Estimation inputs and back compressive force')
    _save(fig, path)
    return path


def key_instants(sig: dict) -> list[tuple[str, int | None]]:
    """(label, view sample or None) of a lift's key instants, found on the view samples
    (``sig['view']``): the start, the deepest bend, lift-off (the load estimate first
    leaves 'no load'), the peak required moment, and upright again after that peak
    (the torso back within the engagement's start, or the last sample)."""
    mask = sig['view']['mask']
    theta = sig['torso_flexion_rad'][mask]
    tau = np.nan_to_num(sig['body_torque_nm'][mask], nan=-np.inf)
    state = sig['load_state'][mask]
    n = theta.size
    if n == 0:
        return []
    peak = int(np.argmax(tau))
    lifted = np.nonzero(state > 0)[0]
    upright = np.nonzero(theta[peak:] < sig['view']['skeleton'].p.engage_start_rad)[0]
    return [('start', 0), ('deepest bend', int(np.argmax(theta))),
            ('lift-off', int(lifted[0]) if lifted.size else None),
            ('peak moment', peak),
            ('upright', peak + int(upright[0]) if upright.size else n - 1)]


STRIP_DEG_PER_NM = 2.0  # arc of a torque in the lift strip
STRIP_STEP_M = 1.6      # between the strip's figures
_STRIP_FRAMES = ('right_foot', 'right_shank', 'pelvis', C.L5S1_FRAME, 'right_arm',
                 'right_hand', 'trunk', C.HIP_FRAME)


def lift_strip_figure(sig: dict, path: Path) -> Path:
    """The posture, the load and the hip torques at the lift's key instants, side on: the
    frames of /tf and the markers of /view/markers, as a viewer draws them.

    One axes holds the five figures side by side, ``STRIP_STEP_M`` apart: a figure's cost
    is mostly its axes, and this one is drawn on every replay."""
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Arc, Circle, Rectangle

    from ergoskel_view.markers import MARKERS
    from ergoskel_view.skeleton import world_positions

    plt = pyplot()
    view, t = sig['view'], time_s(sig)[sig['view']['mask']]
    sk, marks, per_nm = view['skeleton'], view['markers'], view['params'].torque_arrow_m_per_nm
    at = world_positions(view['moving'], sk, _STRIP_FRAMES)
    instants = key_instants(sig)
    colour = {spec.name: spec.rgb for spec in MARKERS}
    top = sk.knee_height_m + sk.thigh_m + sk.trunk_m + sk.head_m
    fig, ax = plt.subplots(figsize=(10.5, 3.0))
    body, arms, hd_lines, patches = [], [], [], []
    for n, (label, k) in enumerate(instants):
        dx = n * STRIP_STEP_M
        if k is None:
            ax.text(dx + 0.2, top + 0.05, f'{label}: none', ha='center', fontsize=8)
            continue
        # One text an instant: text is most of what this figure costs.
        x = {f: dx + at[f][k, 0] for f in _STRIP_FRAMES}   # world x forward, z up: side on
        z = {f: at[f][k, 2] for f in _STRIP_FRAMES}
        for chain, into in ((('right_foot', 'right_shank', 'pelvis', C.L5S1_FRAME), body),
                            (('pelvis', 'trunk', 'right_arm'), body),
                            (('right_arm', 'right_hand'), arms)):
            into.append([(x[f], z[f]) for f in chain])
        up = np.array([x['right_arm'] - x['trunk'], z['right_arm'] - z['trunk']])
        head = np.array([x['right_arm'], z['right_arm']]) + 0.5 * sk.head_m * up / np.hypot(*up)
        patches.append(Circle(head, 0.4 * sk.head_m, fill=False, color='0.3', lw=1.5))
        hd = marks['hd']['points']   # in l5s1's lab-parallel axes: Y forward, Z up
        hd_lines.append([(x[C.L5S1_FRAME] + hd[j][1][k], z[C.L5S1_FRAME] + hd[j][2][k])
                         for j in range(3)])
        load, held_kg = marks['load'], 0.0
        if load['rgba'][3][k] > 0:
            side = load['scale'][0][k]
            held_kg = side ** 3 * view['params'].load_density_kg_m3
            patches.append(Rectangle((x[C.L5S1_FRAME] + load['position'][1][k] - side / 2,
                                      z[C.L5S1_FRAME] + load['position'][2][k] - side / 2),
                                     side, side, color=colour['load'], alpha=0.8))
        for j, name in enumerate(('required_torque', 'spring_torque', 'motor_torque')):
            torque_nm = marks[name]['points'][1][0][k] / per_nm   # the arrow's length
            span = float(np.clip(STRIP_DEG_PER_NM * torque_nm, -330.0, 330.0))
            diameter = 2 * (0.08 + 0.04 * j)
            if abs(span) > 1.0:   # extension turns the trunk back: clockwise, side on
                patches.append(Arc((x[C.HIP_FRAME], z[C.HIP_FRAME]), diameter, diameter,
                                   theta1=90.0 - max(span, 0.0), theta2=90.0 - min(span, 0.0),
                                   color=colour[name], lw=2))
        tau_1 = marks['required_torque']['points'][1][0][k] / per_nm
        ax.text(dx + 0.2, top + 0.05, f'{label}, {t[k]:.2f} s\ntau_1 {tau_1:.0f} N.m, '
                f'load {held_kg:.1f} kg', ha='center', fontsize=8)
    ax.add_collection(LineCollection(body, colors='0.3', linewidths=2.5))
    ax.add_collection(LineCollection(arms, colors='0.5', linewidths=2))
    ax.add_collection(LineCollection(hd_lines, colors=[colour['hd']], linewidths=1.5,
                                     linestyles=':'))
    ax.add_collection(PatchCollection(patches, match_original=True))
    ax.plot([-0.3, (len(instants) - 1) * STRIP_STEP_M + 0.7], [0.0, 0.0], color='0.7', lw=1)
    ax.set_xlim(-0.6, max(len(instants), 1) * STRIP_STEP_M - 0.6)
    ax.set_ylim(-0.1, top + 0.3)
    ax.set_aspect('equal')
    ax.set_axis_off()
    fig.suptitle('The lift at its key instants, from /tf and /view/markers\narcs at the hip, '
                 'as long as the torque: required tau_1 (red), spring (green), motor '
                 'setpoint (blue); dotted: HD; box: the estimated load', fontsize=8)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.86)
    save_png(fig, path)
    return path


# (file name, function): the replay's figures, each drawn from a run's signals.
FIGURES = (
    ('torque_current_speed.png', torque_figure),
    ('estimation.png', estimation_figure),
    ('lift_strip.png', lift_strip_figure),
)
