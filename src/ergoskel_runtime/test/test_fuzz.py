"""Fuzz-style: random bytes to the bag reader, random but well-formed streams to the graph.

Seeded, so a failure reproduces. The reader may only ever raise BagError; the
graph and the supervisor may never crash nor break a limit, whatever they read.
"""

import math
import shutil

import numpy as np
import pytest

from ergoskel_control.safety import SafetyParams, Supervisor
from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import BagError, read_topics, write_bag
from ergoskel_safety_proof.fault_sweep import violations
from ergoskel_runtime.graph import GraphParams, run

SEEDS = range(12)


def _mcap(bag):
    return next(bag.glob('*.mcap'))


@pytest.mark.parametrize('seed', SEEDS)
def test_damaged_bags_give_bag_error_or_data(tmp_path, stoop_bag, seed):
    rng = np.random.default_rng(seed)
    bag = tmp_path / 'bag'
    shutil.copytree(stoop_bag, bag)
    raw = bytearray(_mcap(stoop_bag).read_bytes())
    how = seed % 3
    if how == 0:                                   # random bytes of random length
        raw = bytearray(rng.integers(0, 256, int(rng.integers(0, 5000)), dtype=np.uint8))
    elif how == 1:                                 # cut anywhere
        raw = raw[: int(rng.integers(0, len(raw)))]
    else:                                          # bytes flipped anywhere
        for pos in rng.integers(0, len(raw), 20):
            raw[pos] ^= int(rng.integers(1, 256))
    _mcap(bag).write_bytes(bytes(raw))
    try:
        got = read_topics(bag, T.REQUIRED_INPUTS)
    except BagError as exc:
        assert str(bag) in str(exc)
    else:
        assert set(got) == {t.name for t in T.REQUIRED_INPUTS}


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
