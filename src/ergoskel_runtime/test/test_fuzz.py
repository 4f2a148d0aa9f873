"""Fuzz-style: damaged bags to the replay, random but well-formed streams to the graph.

Seeded, so a failure reproduces. A damaged bag gives one BagError line naming
it and writes nothing, or, where the damage is harmless, exactly the clean
run's output; nothing else may escape. The graph and the supervisor may never
crash nor break a limit, whatever they read.

``ERGOSKEL_FUZZ_ROUNDS`` (default 2) sets the cases per record kind and damage,
``ERGOSKEL_FUZZ_SEED`` (default 13) the seed; a campaign by hand:
``ERGOSKEL_FUZZ_ROUNDS=8 pytest -s -k damaged_mcap``.
"""

import json
import math
import os
import shutil
import struct

import numpy as np
import pytest
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

from ergoskel_control.safety import SafetyParams, Supervisor
from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import BagError, read_topics, write_bag
from ergoskel_runtime.graph import GraphParams, run
from ergoskel_runtime.replay import replay_signals
from ergoskel_safety_proof.fault_sweep import violations
from ergoskel_trials.synth import LiftSpec, write_trial

SEEDS = range(12)
ROUNDS = int(os.environ.get('ERGOSKEL_FUZZ_ROUNDS', '2'))
SEED = int(os.environ.get('ERGOSKEL_FUZZ_SEED', '13'))
KINDS = {0x01: 'header', 0x06: 'chunk', 0x07: 'message index', 0x0C: 'metadata',
         0x0F: 'data end', 0x03: 'schema', 0x04: 'channel', 0x08: 'chunk index',
         0x0D: 'metadata index', 0x0B: 'statistics', 0x0E: 'summary offset', 0x02: 'footer'}
DAMAGE = ('flip', 'overwrite', 'truncate')


def _mcap(bag):
    return next(bag.glob('*.mcap'))


def _records(data: bytes) -> dict[str, list[tuple[int, int]]]:
    """(start, end) of every top-level record of an MCAP file, by kind, and its two magics."""
    out = {'magic': [(0, 8), (len(data) - 8, len(data))]}
    p = 8
    while p < len(data) - 8:
        op, n = struct.unpack_from('<BQ', data, p)
        out.setdefault(KINDS[op], []).append((p, p + 9 + n))
        p += 9 + n
    return out


def _rosbags_copy(src, dst):
    """The same messages written by rosbags, which leaves every CRC at zero."""
    from rosbags.rosbag2 import Reader
    writer = Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with Reader(src) as r, writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=T.TYPESTORE)
                 for c in r.connections}
        for c, t, raw in r.messages():
            writer.write(conns[c.id], t, raw)
    return dst


@pytest.fixture(scope='module')
def trials(tmp_path_factory):
    """A short lift, written with CRCs and by rosbags without, and each one's clean replay."""
    d = tmp_path_factory.mktemp('fuzz')
    write_trial(d / 'crc', LiftSpec(lift_duration_s=0.6))
    _rosbags_copy(d / 'crc', d / 'nocrc')
    return {name: (d / name, _outcome(d / name, d / f'{name}_clean')) for name in ('crc', 'nocrc')}


def _outcome(bag, out):
    """What a replay leaves: its summary (less the input's path) and the output bag's bytes."""
    summary = replay_signals(bag, out, with_figures=False)[0]
    summary.pop('input_bag')
    return json.dumps(summary, sort_keys=True), _mcap(out / 'bag').read_bytes()


def _damage(rng, data: bytes, start: int, end: int, how: str) -> bytes:
    data = bytearray(data)
    at = int(rng.integers(start, end))
    if how == 'flip':
        data[at] ^= int(rng.integers(1, 256))
    elif how == 'overwrite':
        n = int(rng.integers(1, 9))
        data[at:at + n] = rng.integers(0, 256, n, dtype=np.uint8).tobytes()[:len(data) - at]
    else:
        del data[at:]
    return bytes(data)


def _cases(data: bytes, yaml_text: bytes, seed: int):
    """(kind, damage, which file, damaged bytes): ROUNDS of each damage in each record kind."""
    rng = np.random.default_rng(seed)
    spans = _records(data)
    for kind, where in sorted(spans.items()):
        for how in DAMAGE:
            for _ in range(ROUNDS):
                start, end = where[int(rng.integers(len(where)))]
                yield kind, how, 'mcap', _damage(rng, data, start, end, how)
    for how in DAMAGE:
        for _ in range(ROUNDS):
            yield 'metadata.yaml', how, 'yaml', _damage(rng, yaml_text, 0, len(yaml_text), how)


@pytest.mark.parametrize('family', ['crc', 'nocrc'])
def test_damaged_mcap_records_give_one_error_or_the_clean_output(trials, tmp_path, family):
    bag, clean = trials[family]
    data, yaml_text = _mcap(bag).read_bytes(), (bag / 'metadata.yaml').read_bytes()
    tally = {'refused': 0, 'identical': 0, 'different': 0}
    for k, (kind, how, target, damaged) in enumerate(_cases(data, yaml_text, SEED + len(family))):
        case = tmp_path / f'case{k}'
        shutil.copytree(bag, case / 'bag')
        (_mcap(case / 'bag') if target == 'mcap' else case / 'bag' / 'metadata.yaml'
         ).write_bytes(damaged)
        out = case / 'out'
        try:
            got = _outcome(case / 'bag', out)
        except BagError as exc:
            text = str(exc)
            assert str(case / 'bag') in text and '\n' not in text, (kind, how, text)
            assert sorted(p.name for p in case.iterdir()) == ['bag'], (kind, how)  # no output
            tally['refused'] += 1
        else:
            if got == clean:
                tally['identical'] += 1
            else:
                # Without CRCs a changed byte may change a number unseen: that is what the
                # reader's notice says. With them, never.
                assert family == 'nocrc', (kind, how, 'accepted and different')
                tally['different'] += 1
        shutil.rmtree(case)
    print(f'\n{family}: {sum(tally.values())} cases: {tally}')
    assert tally['refused'] > 0


def test_random_bytes_give_bag_error(tmp_path, stoop_bag):
    rng = np.random.default_rng(0)
    for k in range(4):
        bag = tmp_path / f'bag{k}'
        shutil.copytree(stoop_bag, bag)
        _mcap(bag).write_bytes(rng.integers(0, 256, int(rng.integers(0, 5000)),
                                            dtype=np.uint8).tobytes())
        with pytest.raises(BagError) as err:
            read_topics(bag, T.REQUIRED_INPUTS)
        assert str(bag) in str(err.value)


def _random_stream(rng, n, fields, scale):
    """Stamps near 1 kHz with gaps, repeats and reversals; values sane, wild, NaN or inf."""
    step = rng.choice([1_000_000, 1_000_000, 1_000_000, 0, 3_000_000, -2_000_000, 80_000_000],
                      size=n, p=[0.5, 0.2, 0.15, 0.03, 0.05, 0.04, 0.03])
    stamps = 10 ** 18 + np.cumsum(step).astype(np.int64)
    cols = {'stamp_ns': stamps}
    for name in fields:
        v = rng.normal(0.0, scale[name], n)
        wild = rng.random(n)
        v[wild < 0.01] = np.nan
        v[(wild >= 0.01) & (wild < 0.015)] = np.inf * rng.choice([-1, 1])
        v[(wild >= 0.015) & (wild < 0.03)] *= 1e6
        cols[name] = v
    return cols


@pytest.mark.parametrize('seed', SEEDS)
def test_random_streams_never_break_a_limit(seed, tmp_path):
    rng = np.random.default_rng(1000 + seed)
    n = 3000
    scale = {f'voltage{i}': 1.5 for i in range(T.SENSOR_COUNT)}
    scale.update({f'x{i}': 0.1 for i in range(T.SENSOR_COUNT)})
    inputs = {T.INSOLE_VOLTAGE.name: _random_stream(rng, n, list(scale), scale)}
    jscale = {'hip_flexion_rad': 0.8, 'torso_flexion_rad': 0.6, 'hip_velocity_rad_s': 2.0,
              'torso_velocity_rad_s': 2.0}
    inputs[T.JOINT_STATES.name] = _random_stream(rng, n, list(jscale), jscale)
    # Through a real bag and the reader first (write_bag stamps both topics with the insole's
    # stamps, and the reader returns messages in log-time order).
    stamps = inputs[T.INSOLE_VOLTAGE.name]['stamp_ns']
    write_bag(tmp_path / 'random', stamps, [
        (topic, {k: v for k, v in inputs[topic.name].items() if k != 'stamp_ns'}, None)
        for topic in T.REQUIRED_INPUTS])
    inputs = read_topics(tmp_path / 'random', T.REQUIRED_INPUTS)
    assert all(inputs[t.name]['stamp_ns'].size == n for t in T.REQUIRED_INPUTS)
    params = GraphParams().with_sample_period(0.001)
    # The plant moves with a sane hip: a broken reading does not break a hip.
    plant = dict(inputs[T.JOINT_STATES.name])
    plant['hip_velocity_rad_s'] = np.nan_to_num(np.clip(plant['hip_velocity_rad_s'], -3, 3))
    sig = run(inputs, params, plant_joints=plant)
    assert violations(sig, inputs, (), params) == []
    assert np.all(np.isfinite(sig['safe_current_a']))


@pytest.mark.parametrize('seed', SEEDS)
def test_the_supervisor_alone_holds_its_limits_on_any_input(seed):
    rng = np.random.default_rng(2000 + seed)
    p = SafetyParams()
    sup = Supervisor(p)
    prev = 0.0
    values = [0.0, 1.0, -1.0, 5.0, 50.0, -50.0, 1e9, math.nan, math.inf, -math.inf]
    for k in range(5000):
        cmd = float(rng.choice(values)) * float(rng.random())
        torso = float(rng.choice([0.0, 0.05, 0.6, math.nan, 7.0]))
        faults = int(rng.integers(0, 1 << 15)) if rng.random() < 0.05 else 0
        meas = [float(rng.choice(values)) if rng.random() < 0.01 else 0.0 for _ in range(3)]
        if rng.random() < 0.002:
            sup.estop(k)
        if rng.random() < 0.01:
            sup.rearm(k)
        i = sup.step(k * 1_000_000, cmd, faults, torso, *meas)
        upright = abs(torso) <= p.upright_rad
        assert math.isfinite(i) and abs(i) <= p.current_limit_a
        cut = upright and i == -p.max_upright_flexing_a and abs(i) < abs(prev)
        assert abs(i - prev) <= p.rate_a_per_s * 1e-3 + 1e-12 or cut
        assert not (upright and i < -p.max_upright_flexing_a)
        prev = i
