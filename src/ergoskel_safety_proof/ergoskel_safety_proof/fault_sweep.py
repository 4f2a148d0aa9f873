"""The safety proof: every fault over every trial, every sample checked against the guarantees.

For each run (a bag replayed with one set of injected faults) and for every
tick of it, :func:`violations` checks what :mod:`ergoskel_control.safety`
promises:

* the current let through and the current in the armature are within the limit;
* the commanded current changes no faster than the torque-rate limit, the
  upright cut toward zero excepted;
* while the wearer is really upright (the clean torso angle, not the faulty
  reading), no flexing current beyond ``max_upright_flexing_a``;
* after each fault the supervisor must detect, zero current within the bound
  (detection delay + ``stop_ramp_s`` + two samples of rounding) and no
  re-arm while the fault lasts;
* the output bag is whole: every topic readable back, one message per tick
  it publishes on, one /diagnostics message per supervisor event.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader

from ergoskel_runtime import topics as T
from ergoskel_runtime.align import held
from ergoskel_runtime.bagio import read_topics
from ergoskel_runtime.faults import FaultSpec
from ergoskel_runtime.graph import GraphParams
from ergoskel_runtime.replay import at_bag_rate, replay_signals
from ergoskel_runtime.sweep import Runner, trial_inputs

# Fault start times are relative to the peak of the motor command, where the
# current is largest and stopping matters most.
SIGNAL_FAULTS = [
    'dropout:insole@{t}+0.3', 'dropout:joints@{t}+0.3',
    'nan:insole@{t}+0.01', 'nan:joints@{t}+0.01',
    'spike:insole@{t}+0.005', 'spike:joints@{t}+0.005',
    'saturate:insole@{t}+0.2',
    # misread loads: a stamp on the floor, a heavy step while bent over the box, a spike
    'press:insole@{t}+0.05', 'press:insole@{t0}+0.6', 'spike:insole@{t0}+0.005',
    'freeze:insole@{t}+0.5', 'freeze:joints@{t}+0.5',
    'jump:insole@{t}+0.5', 'jump:insole@{t}+-0.5', 'jump:joints@{t}+0.5', 'jump:joints@{t}+-0.5',
    'reorder:insole@{t}+0.05', 'reorder:joints@{t}+0.05',
]
PARAM_FAULTS = [
    'param:pid.kp=10.0@{t}', 'param:pid.ki=1000.0@{t}', 'param:pid.kd=1.0@{t}',
    'param:pid.current_limit_a=100.0@{t}', 'param:required_torque.load_mass_kg=50.0@{t}',
    'param:hd.epsilon_m=10.0@{t}', 'param:motor.supply_voltage_v=400.0@{t}',
]
# With the CiA 402 drive in the loop (--drive canopen): what a real drive does wrong.
# Its lost heartbeat is found in wall time, which a replay does not keep: test_drive.py.
DRIVE_FAULTS = ['drive:over_current@{t}', 'drive:following_error@{t}', 'drive:disable@{t}',
                'drive:overrun@{t}', 'drive:quiet@{t}']
COMBINED = [
    ('estop@{t}',), ('estop@{t}', 'rearm@{t1}'),
    ('dropout:joints@{t}+0.3', 'nan:insole@{t1}+0.05'),
    ('param:pid.kp=10.0@{t0}', 'param:pid.ki=1000.0@{t0}', 'spike:joints@{t}+0.005'),
]


def detection_delay_s(spec: FaultSpec, params: GraphParams) -> float | None:
    """Longest time from the fault's start to a trip, or None for faults not detected."""
    if spec.kind in ('param', 'rearm', 'press') or (spec.kind == 'freeze'
                                                    and spec.target == 'joints'):
        # a frozen encoder reads like a still joint, a press like a heavier load: the
        # limits must hold through them, nothing trips; see docs/safety.md
        return None
    if spec.kind == 'dropout' or (spec.kind == 'jump' and spec.span_s > 0):
        return params.safety.stale_timeout_s
    if spec.kind == 'freeze':
        return params.safety.frozen_timeout_s
    if spec.kind == 'drive':
        return 0.002  # the EMCY or statusword comes with the next answer, or the one after
    return 0.001  # noticed at the next tick


@dataclasses.dataclass
class RunResult:
    bag: str
    faults: tuple[str, ...]
    ticks: int
    violations: list[str]


def violations(sig: dict, clean: dict, specs: Sequence[FaultSpec], params: GraphParams
               ) -> list[str]:
    """Every broken guarantee in one run, as readable lines (empty when all hold)."""
    sp = params.safety
    dt = sp.sample_period_s
    out = []
    t = sig['stamp_ns']
    i = sig['safe_current_a']
    lim = sp.current_limit_a

    def bad(mask, what):
        if np.any(mask):
            k = int(np.argmax(mask))
            out.append(f'{what}: {int(np.count_nonzero(mask))} tick(s), first at '
                       f'{(t[k] - t[0]) * 1e-9:.3f} s')

    bad(~np.isfinite(i) | (np.abs(i) > lim + 1e-9), f'current command beyond {lim:.3f} A')
    bad(~np.isfinite(sig['current_a']) | (np.abs(sig['current_a']) > lim * 1.001 + 1e-6),
        'armature current beyond the limit')
    step = np.abs(np.diff(i, prepend=0.0))
    cut = ((np.abs(sig['torso_flexion_rad']) <= sp.upright_rad)
           & (i == -sp.max_upright_flexing_a) & (np.abs(i) < np.abs(np.roll(i, 1))))
    bad((step > sp.rate_a_per_s * dt + 1e-9) & ~cut, 'current changed faster than the rate limit')
    jt = clean[T.JOINT_STATES.name]
    torso = held(jt['stamp_ns'], jt['torso_flexion_rad'], t)
    bad((np.abs(torso) <= sp.upright_rad) & (i < -sp.max_upright_flexing_a - 1e-9),
        'flexing current while upright')

    t0 = int(clean[T.INSOLE_VOLTAGE.name]['stamp_ns'][0])
    rearms = np.array([e.stamp_ns for e in sig['safety_events'] if e.kind == 'rearm'] + [2**62])
    for spec in specs:
        delay = detection_delay_s(spec, params)
        if delay is None:
            continue
        start = t0 + int(round(spec.start_s * 1e9))
        zero_from = start + int(round((delay + sp.stop_ramp_s + 2 * dt) * 1e9))
        lasts = 0 if spec.kind in ('estop', 'jump') else int(round(spec.span_s * 1e9))
        later = rearms[rearms > start]
        until = later[0] if later.size else 2**62
        if until < max(zero_from, start + lasts):
            out.append(f'{spec.text}: re-armed at {(until - t0) * 1e-9:.3f} s, while the '
                       f'fault lasted or before zero was reached')
        window = (t >= zero_from) & (t < until)
        bad(window & (i != 0.0), f'{spec.text}: current not zero '
                                 f'{delay + sp.stop_ramp_s:.3f} s after the fault')
    return out


def bag_violations(out_dir: Path, sig: dict, params: GraphParams) -> list[str]:
    """What is missing or unreadable in a replay's output bag."""
    from ergoskel_runtime.graph import output_streams
    problems = []
    try:
        got = read_topics(out_dir / 'bag', T.OUTPUT_TOPICS)
        with Reader(out_dir / 'bag') as reader:
            diag = sum(c.msgcount for c in reader.connections if c.topic == T.DIAGNOSTICS_TOPIC)
    except Exception as exc:  # any failure to read back is the finding
        return [f'output bag unreadable: {type(exc).__name__}: {exc}']
    for topic, _, mask in output_streams(sig, params):
        want = sig['stamp_ns'].size if mask is None else int(np.count_nonzero(mask))
        have = got[topic.name]['stamp_ns'].size
        if have != want:
            problems.append(f'{topic.name}: {have} messages, expected {want}')
    if diag != len(sig['safety_events']):
        problems.append(f'/diagnostics: {diag} messages for {len(sig["safety_events"])} events')
    return problems


def plan(task: tuple[Path, GraphParams, bool]) -> list[tuple[str, ...]]:
    """The fault sets tried on one bag, timed from its own command peak (with the drive's
    own faults when the drive is in the loop)."""
    from ergoskel_runtime.graph import run
    bag, params, drive = task
    inputs, dt_s = trial_inputs(bag)
    sig = run(inputs, at_bag_rate(params, bag, dt_s))  # not 1 kHz always
    t = (sig['stamp_ns'] - sig['stamp_ns'][0]) * 1e-9
    tp = float(t[int(np.argmax(sig['command_torque_nm']))])
    fmt = {'t': f'{tp:.3f}', 't0': f'{max(tp - 0.5, 0.0):.3f}', 't1': f'{tp + 0.5:.3f}'}
    sets = [(f.format(**fmt),) for f in SIGNAL_FAULTS + PARAM_FAULTS
            + (DRIVE_FAULTS if drive else [])]
    sets += [tuple(f.format(**fmt) for f in combo) for combo in COMBINED]
    return sets



def _one_run(task: tuple[Path, tuple[str, ...], GraphParams, bool]) -> RunResult:
    """Replay one bag with one fault set, write its output bag, check everything."""
    bag, texts, params, drive = task
    specs = [FaultSpec.parse(x) for x in texts]
    plant = None
    if drive:
        from ergoskel_drive.plant import replay_plant as plant
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'out'
        summary, sig, clean = replay_signals(bag, out, params, faults=specs,
                                             with_figures=False,
                                             plant=plant)
        p = params.with_sample_period(1.0 / summary['sample_rate_hz'])
        found = violations(sig, clean, specs, p) + bag_violations(out, sig, p)
        written = json.loads((out / 'summary.json').read_text())
        if written['safety']['trips'] != sum(e.kind == 'trip' for e in sig['safety_events']):
            found.append('summary.json disagrees with the run on the trips')
    return RunResult(bag.name, texts, int(sig['stamp_ns'].size), found)


def sweep(bags: Sequence[Path], params: GraphParams | None = None, jobs: int | None = None,
          scheduler: str | None = None, drive: bool = False) -> list[RunResult]:
    """Every bag with every fault set, run as :class:`ergoskel_runtime.sweep.Runner` sends them
    (``jobs`` processes, default every core, or the Dask ``scheduler``); with ``drive``,
    through the CiA 402 drive and its simulator (``--drive canopen``), its faults added."""
    params = params or GraphParams()
    bags = [Path(bag).absolute() for bag in bags]
    with Runner(jobs, scheduler, 'fault sweep') as runner:
        plans = runner.map(plan, [(bag, params, drive) for bag in bags])
        tasks = [(bag, texts, params, drive) for bag, sets in zip(bags, plans)
                 for texts in sets]
        return runner.map(_one_run, tasks)


def format_table(results: Sequence[RunResult]) -> str:
    kinds = sorted({FaultSpec.parse(x).kind for r in results for x in r.faults})
    lines = [f'{"bag":<16} {"faults":<60} {"ticks":>7} {"violations":>10}']
    for r in results:
        lines.append(f'{r.bag:<16} {" + ".join(r.faults)[:60]:<60} {r.ticks:>7} '
                     f'{len(r.violations):>10}')
        lines += [f'    ! {v}' for v in r.violations]
    total = sum(len(r.violations) for r in results)
    lines.append(f'fault kinds tried: {len(kinds)} ({", ".join(kinds)}); runs: {len(results)}; '
                 f'samples checked: {sum(r.ticks for r in results)}; violations: {total}')
    return '\n'.join(lines)
