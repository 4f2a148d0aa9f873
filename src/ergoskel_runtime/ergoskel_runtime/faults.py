"""Faults injected into a bag's decoded inputs, to replay what a broken sensor or a user does.

A fault is written ``KIND:TARGET@START+SPAN`` (times in seconds from the
trial's first insole sample); TARGET is ``insole`` (/insole/right/voltage) or
``joints`` (/exo/joint_states):

=================================  ======================================================
``dropout:joints@2.0+0.3``         no messages for 0.3 s
``nan:insole@2.0+0.01``            every reading NaN for 10 ms
``spike:joints@2.0+0.005``         readings far outside any plausible value, alternating sign
``saturate:insole@2.0+0.2``        every sensor at the amplifier's full scale
``press:insole@2.0+0.05``           every sensor reads PRESS times its voltage, below full
                                   scale: a stamp on the floor (short) or a heavy step
                                   (long), read as a load in the hands
``freeze:insole@2.0+0.5``          readings stuck at their value at 2.0 s, stamps still fresh
``jump:joints@2.0+-0.5``           stamps from 2.0 s on shifted by -0.5 s (a clock jump)
``reorder:insole@2.0+0.05``        neighbouring messages swapped for 50 ms
``param:pid.kp=10.0@2.0``          a parameter set mid-run, as ``ros2 param set`` would
                                   (so ``kp=10``, an integer for a double, is refused)
``estop@2.0`` / ``rearm@4.0``      the user's emergency stop and deliberate re-arm
``drive:over_current@2.0``         the CiA 402 drive fails as a real one can (with
                                   ``--drive canopen`` only): ``over_current`` or
                                   ``following_error`` (an EMCY), ``disable`` (out of
                                   operation enabled), ``overrun`` (a late answer to
                                   SYNC), ``quiet`` (off the bus), ``heartbeat`` (its
                                   heartbeat stops; found in wall time, not sample time)
=================================  ======================================================

The graph reads the faulted topics; the simulated motor still moves with the
hip as it really moved (a broken encoder does not stop a hip).

A fault that would do nothing is refused, not listed as injected: a window
that starts before the trial or after its last insole sample, or holds no
sample of its topic (two, to reorder), a ``rearm`` with no e-stop or signal
fault before it. A spec is at most
:data:`MAX_SPEC_CHARS` characters, a run takes at most :data:`MAX_FAULTS`,
and every time is finite and within :data:`MAX_TIME_S` of the start.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import yaml

from ergoskel_common.params import ParamError
from ergoskel_common.refusal import listing, quote

from . import topics as T
from .graph import GraphParams, Scheduled

TARGETS = {'insole': T.INSOLE_VOLTAGE.name, 'joints': T.JOINT_STATES.name}
SIGNAL_KINDS = ('dropout', 'nan', 'spike', 'saturate', 'press', 'freeze', 'jump', 'reorder')
SPIKE = {'insole': 50.0, 'joints': 50.0}  # V and rad, rad/s: far outside any range
PRESS = 1.4  # voltage factor of a press: some 40 kg more on the foot, no sensor saturated
MAX_SPEC_CHARS = 200
MAX_FAULTS = 64
MAX_TIME_S = 86400.0  # a start, span or clock jump beyond a day is no fault of a lift

_SIGNAL = re.compile(r'^(?P<kind>[a-z]+):(?P<target>[a-z]+)@(?P<start>[-+0-9.eE]+)'
                     r'\+(?P<span>[-+0-9.eE]+)$')
_PARAM = re.compile(r'^param:(?P<node>[a-z_]+)\.(?P<name>[a-z0-9_]+)=(?P<value>[^@]+)'
                    r'@(?P<start>[-+0-9.eE]+)$')
_EVENT = re.compile(r'^(?P<kind>estop|rearm)@(?P<start>[-+0-9.eE]+)$')
_DRIVE = re.compile(r'^drive:(?P<fault>[a-z_]+)@(?P<start>[-+0-9.eE]+)$')
# What the simulated drive can do (ergoskel_drive.sim_drive.FAULTS, which a test keeps equal).
DRIVE_FAULTS = ('heartbeat', 'over_current', 'following_error', 'disable', 'overrun', 'quiet')


class FaultError(ValueError):
    """A fault description that cannot be used, with the reason."""


@dataclasses.dataclass(frozen=True)
class FaultSpec:
    """One fault: what, on which topic (or parameter), from when, for how long."""

    text: str
    kind: str
    start_s: float
    span_s: float = 0.0          # duration, or the stamp shift of a jump
    target: str = ''             # 'insole' | 'joints'
    node: str = ''
    values: tuple = ()

    @classmethod
    def parse_all(cls, texts) -> list[FaultSpec]:
        """Every ``--fault`` of a run, parsed; at most :data:`MAX_FAULTS` of them."""
        texts = list(texts)
        if len(texts) > MAX_FAULTS:
            raise FaultError(f'--fault given {len(texts)} times; at most {MAX_FAULTS}')
        return [cls.parse(text) for text in texts]

    @classmethod
    def parse(cls, text: str) -> FaultSpec:
        if len(text) > MAX_SPEC_CHARS:
            raise FaultError(f'fault {quote(text)}: over the limit of {MAX_SPEC_CHARS} '
                             'characters')
        text = text.strip()
        try:
            if m := _SIGNAL.match(text):
                kind, target = m['kind'], m['target']
                if kind not in SIGNAL_KINDS:
                    raise FaultError(f'unknown fault kind {quote(kind)}; known: '
                                     f'{listing(SIGNAL_KINDS + ("param", "estop", "rearm"))}')
                if target not in TARGETS:
                    raise FaultError(f'unknown target {quote(target)}; known: '
                                     f'{listing(TARGETS)}')
                if kind in ('saturate', 'press') and target != 'insole':
                    raise FaultError(f'only the insole can {kind}')
                span = _seconds(m['span'], 'the span after "+"')
                if kind != 'jump' and span <= 0.0:
                    raise FaultError('the duration after "+" must be positive')
                return cls(text, kind, _seconds(m['start'], 'the start'), span, target)
            if m := _PARAM.match(text):
                value = yaml.safe_load(m['value'])
                return cls(text, 'param', _seconds(m['start'], 'the start'), node=m['node'],
                           values=((m['name'], value),))
            if m := _EVENT.match(text):
                return cls(text, m['kind'], _seconds(m['start'], 'the start'))
            if m := _DRIVE.match(text):
                if m['fault'] not in DRIVE_FAULTS:
                    raise FaultError(f'unknown drive fault {quote(m["fault"])}; known: '
                                     f'{listing(DRIVE_FAULTS)}')
                return cls(text, 'drive', _seconds(m['start'], 'the start'),
                           values=(m['fault'],))
        except (ValueError, yaml.YAMLError) as exc:  # FaultError and float() alike
            raise FaultError(f'fault {quote(text)}: {" ".join(str(exc).split())}') from None
        except RecursionError:
            raise FaultError(f'fault {quote(text)}: its value nests too deeply') from None
        raise FaultError(f'fault {quote(text)}: expected KIND:insole|joints@START+SPAN, '
                         f'param:NODE.NAME=VALUE@START, estop@START, rearm@START or '
                         f'drive:FAULT@START')


def _seconds(text: str, what: str) -> float:
    value = float(text)
    if not abs(value) <= MAX_TIME_S:  # NaN too
        raise FaultError(f'{what} {quote(text)} s is not within {MAX_TIME_S:g} s')
    return value


def _check_windows(faults, last_s: float) -> None:
    """Refuse a fault that misses the trial (0 to ``last_s``, the last insole sample's time)
    or a re-arm with nothing before it to re-arm from."""
    for spec in faults:
        if not 0.0 <= spec.start_s <= last_s:
            raise FaultError(f'fault {quote(spec.text)}: starts at {spec.start_s:g} s, outside '
                             f'the trial (0 to {last_s:.3f} s)')
        if spec.kind == 'rearm' and not any(
                f.start_s < spec.start_s and (f.kind == 'estop' or f.kind in SIGNAL_KINDS)
                for f in faults):
            raise FaultError(f'fault {quote(spec.text)}: nothing to re-arm from: no estop or '
                             'signal fault before it')


def _window(t: np.ndarray, start_ns: int, span_ns: int) -> np.ndarray:
    return (t >= start_ns) & (t < start_ns + span_ns)


def _apply(cols: dict, spec: FaultSpec, t0_ns: int, params: GraphParams) -> dict:
    t = cols['stamp_ns']
    start = t0_ns + int(round(spec.start_s * 1e9))
    span = int(round(spec.span_s * 1e9))
    signals = ([f'voltage{i}' for i in range(T.SENSOR_COUNT)] if spec.target == 'insole'
               else [k for k in cols if k != 'stamp_ns'])
    out = {k: v.copy() for k, v in cols.items()}
    if spec.kind == 'jump':
        out['stamp_ns'] = np.where(t >= start, t + span, t)
        return out
    win = _window(t, start, span)
    if spec.kind == 'dropout':
        return {k: v[~win] for k, v in out.items()}
    if spec.kind == 'reorder':
        idx = np.arange(t.size)
        hits = np.nonzero(win)[0]
        pairs = hits[: hits.size // 2 * 2].reshape(-1, 2)
        idx[pairs[:, 0]], idx[pairs[:, 1]] = pairs[:, 1], pairs[:, 0]
        return {k: v[idx] for k, v in out.items()}
    for k in signals:
        v = out[k]
        if spec.kind == 'nan':
            v[win] = np.nan
        elif spec.kind == 'spike':
            sign = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
            v[win] = v[win] + sign[win] * SPIKE[spec.target]
        elif spec.kind == 'saturate':
            v[win] = params.insole.full_scale_voltage_v
        elif spec.kind == 'press':
            v[win] = np.minimum(v[win] * PRESS, 0.98 * params.insole.full_scale_voltage_v)
        elif spec.kind == 'freeze':
            first = np.argmax(win) if win.any() else None
            if first is not None:
                v[win] = v[first]
    return out


def inject(inputs: dict, faults, params: GraphParams) -> tuple[dict, tuple[Scheduled, ...]]:
    """The inputs as the faulty sensors deliver them, and the scheduled events.

    ``inputs`` is left as it was. A parameter fault that the node would
    refuse raises :class:`ParamError`, as ``ros2 param set`` would refuse it;
    a fault that would do nothing (module docstring), :class:`FaultError`.
    """
    stamps = inputs[T.INSOLE_VOLTAGE.name]['stamp_ns']
    t0 = int(stamps[0])
    _check_windows(faults, (int(stamps[-1]) - t0) * 1e-9)
    sensed = dict(inputs)
    schedule = []
    for spec in faults:
        at = t0 + int(round(spec.start_s * 1e9))
        if spec.kind in SIGNAL_KINDS:
            name = TARGETS[spec.target]
            stamps = sensed[name]['stamp_ns']
            hit = np.count_nonzero(stamps >= at) if spec.kind == 'jump' else np.count_nonzero(
                _window(stamps, at, int(round(spec.span_s * 1e9))))
            if hit < (2 if spec.kind == 'reorder' else 1):
                raise FaultError(f'fault {quote(spec.text)}: its window holds {hit} sample(s) of '
                                 f'{name}, so it would change nothing')
            sensed[name] = _apply(sensed[name], spec, t0, params)
        elif spec.kind == 'param':
            try:
                params.updated(spec.node, dict(spec.values))
            except ParamError as exc:
                raise ParamError(f'fault {quote(spec.text)}: refused: {exc}') from None
            schedule.append(Scheduled(at, 'param', spec.node, spec.values))
        elif spec.kind == 'drive':
            schedule.append(Scheduled(at, 'drive', values=spec.values))
        else:
            schedule.append(Scheduled(at, spec.kind))
    return sensed, tuple(schedule)
