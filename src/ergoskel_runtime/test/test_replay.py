"""The embedded replay on the bundled stoop bag: the closed loop behaves as the physics says."""

import json
import math
import multiprocessing
import os
import time
import types

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader

from ergoskel_estimation import required_torque as rt
from ergoskel_runtime import replay as replay_module
from ergoskel_runtime import report
from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import read_topics, write_bag
from ergoskel_runtime.graph import GraphParams
from ergoskel_trials.synth import LiftSpec, simulate


@pytest.fixture(scope='module')
def out(stoop_replay):
    out_dir, summary = stoop_replay
    sig = read_topics(out_dir / 'bag', T.OUTPUT_TOPICS)
    return out_dir, summary, sig


def test_one_output_message_per_input_sample(out, stoop_bag):
    out_dir, summary, _ = out
    with Reader(stoop_bag) as r:
        n_in = next(c.msgcount for c in r.connections if c.topic == T.INSOLE_VOLTAGE.name)
    with Reader(out_dir / 'bag') as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        types = {c.topic: c.msgtype for c in r.connections}
    views = int(np.ceil(n_in * 0.001 / GraphParams().view.publish_period_s))  # 1 kHz bag
    assert counts == {**{t.name: n_in for t in T.OUTPUT_TOPICS},
                      **{t.name: views for t in T.VIEW_TOPICS},
                      T.TF_STATIC_TOPIC: 1, T.ROBOT_DESCRIPTION_TOPIC: 1}
    assert types == {**{t.name: t.msgtype for t in T.OUTPUT_TOPICS + T.VIEW_TOPICS},
                     T.TF_STATIC_TOPIC: T.TF_MESSAGE, T.ROBOT_DESCRIPTION_TOPIC: T.STRING}
    assert summary['samples'] == n_in
    assert summary['messages_written'] == sum(counts.values())


def test_output_opens_in_an_independent_mcap_reader(out):
    out_dir, summary, _ = out
    (mcap_file,) = (out_dir / 'bag').glob('*.mcap')
    with open(mcap_file, 'rb') as f:
        s = make_reader(f).get_summary()
    assert s.statistics.message_count == summary['messages_written']
    assert {c.topic for c in s.channels.values()} == {t.name for t in T.OUTPUT_TOPICS
                                                      + T.VIEW_TOPICS} | {
        T.TF_STATIC_TOPIC, T.ROBOT_DESCRIPTION_TOPIC}
    assert {sc.encoding for sc in s.schemas.values()} == {'ros2msg'}


def test_stamps_are_the_input_samples(out, stoop_bag):
    _, _, sig = out
    t_in = read_topics(stoop_bag, [T.INSOLE_VOLTAGE])[T.INSOLE_VOLTAGE.name]['stamp_ns']
    for topic in T.OUTPUT_TOPICS:
        np.testing.assert_array_equal(sig[topic.name]['stamp_ns'], t_in)


def test_zero_torque_while_upright(out, stoop_bag):
    _, _, sig = out
    theta = read_topics(stoop_bag, [T.JOINT_STATES])[T.JOINT_STATES.name]['torso_flexion_rad']
    cmd = sig[T.TORQUE_COMMAND.name]['command_torque_nm']
    upright = theta < rt.TorqueParams().engage_start_rad
    assert upright.sum() > 1000  # the trial starts and ends standing
    assert np.all(cmd[upright] == 0.0)
    assert np.all(cmd >= 0.0)


def test_current_never_above_limit(out):
    _, summary, sig = out
    limit = summary['current_limit_a']
    assert np.max(np.abs(sig[T.CURRENT_COMMAND.name]['current_cmd_a'])) <= limit
    assert np.max(np.abs(sig[T.MOTOR_ELECTRICAL.name]['current_a'])) <= limit + 1e-9


def test_tracking_within_the_seeds_band(out):
    # The PI loop crosses over near 94 Hz; a command ramping at <= 150 N.m/s then trails by
    # ~150 / (Ki N Kt) = 0.27 N.m, plus the rotor inertia the loop must cancel. The seed
    # reports +-1.25 N.m; this loop should hold that band over the whole trial.
    _, summary, sig = out
    err = sig[T.TORQUE_COMMAND.name]['command_torque_nm'] - sig[T.MOTOR_JOINT.name][
        'joint_torque_nm']
    assert np.max(np.abs(err)) < 1.25
    assert np.sqrt(np.mean(err ** 2)) < 0.3
    assert summary['tracking_max_abs_error_nm'] == pytest.approx(np.max(np.abs(err)))


def test_peak_torque_matches_the_lifters_physics(out):
    # The true trunk angle and hand distance of the trial, through Eq. 2 by hand.
    _, summary, _ = out
    truth = simulate(LiftSpec())['true']
    p = rt.TorqueParams()
    ubw_ctm = 0.48 * p.body_mass_kg * 0.23 * p.height_m
    tau_true = 0.5 * 9.81 * (ubw_ctm * np.sin(truth['torso_flexion_rad'])
                             + p.load_mass_kg * truth['hd_m'])
    assert np.max(tau_true) == pytest.approx(0.5 * 9.81 * (ubw_ctm * math.sin(math.radians(80))
                                                          + 10 * 0.431), rel=0.01)
    # the insole's HD estimate errs by centimetres: the peak within 6 %
    assert summary['peak_required_torque_nm'] == pytest.approx(np.max(tau_true), rel=0.06)
    # motor share at 100 % assist: required minus spring, which peaks at k * hip flexion
    spring_peak = p.spring_k_nm_per_rad * np.max(truth['hip_flexion_rad'])
    assert summary['peak_spring_torque_nm'] == pytest.approx(spring_peak, rel=0.01)


def test_bcf_is_relieved_wherever_the_device_extends(out):
    _, summary, sig = out
    bcf0 = sig[T.BCF.name]['bcf_n']
    bcf1 = sig[T.BCF_ASSISTED.name]['bcf_assisted_n']
    device = sig[T.SPRING_TORQUE.name]['spring_torque_nm'] + sig[T.MOTOR_JOINT.name][
        'joint_torque_nm']
    assert np.all(bcf1[device >= 0] <= bcf0[device >= 0] + 1e-9)
    # Standing, the motor only cancels its own rotor inertia: a few tenths of a N.m either
    # way, a few newtons of BCF at most.
    assert np.max(bcf1 - bcf0) < 5.0
    assert 30.0 < summary['peak_bcf_reduction_percent'] < 90.0
    assert summary['peak_bcf_unassisted_n'] == pytest.approx(np.max(bcf0))


def test_summary_and_figures_written(out):
    out_dir, summary, sig = out
    on_disk = json.loads((out_dir / 'summary.json').read_text())
    assert on_disk['peak_current_a'] == pytest.approx(
        np.max(np.abs(sig[T.MOTOR_ELECTRICAL.name]['current_a'])))
    assert on_disk['samples'] == summary['samples']
    for name in summary['figures']:
        assert (out_dir / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert sorted(p.name for p in out_dir.iterdir()) == sorted(
        ['bag', 'summary.json', *summary['figures']])


def _fails(sig, path):
    raise ValueError('cannot draw this')


@pytest.mark.parametrize('first', [True, False], ids=['in_the_figure_process', 'here'])
def test_a_figure_that_fails_fails_the_replay_and_writes_nothing(stoop_bag, tmp_path,
                                                                 monkeypatch, first):
    """The first figure renders in another process, a short trial's second in the replay's;
    only the replay's own process writes, so nothing is left either way."""
    fails = ('fails.png', _fails)
    monkeypatch.setattr(replay_module, 'FIGURES', (fails, report.FIGURES[0]) if first
                        else (report.FIGURES[0], fails))
    with pytest.raises(ValueError, match='cannot draw this'):
        replay_module.replay(stoop_bag, tmp_path / 'o')
    assert not (tmp_path / 'o').exists() and not list(tmp_path.glob('.o.*'))


def test_the_figures_are_those_drawn_in_one_process(stoop_bag, tmp_path):
    summary, sig, _ = replay_module.replay_signals(stoop_bag, tmp_path / 'o')
    assert summary['figures'] == [name for name, _ in report.FIGURES]
    (tmp_path / 'here').mkdir()
    for path in report.figures(sig, tmp_path / 'here'):
        assert (tmp_path / 'o' / path.name).read_bytes() == path.read_bytes()


def _pid(sig, path):
    path.write(str(os.getpid()).encode())


def _pid_slowly(sig, path):
    time.sleep(1.0)
    _pid(sig, path)


def _chunk_count(bag, tmp_path):
    """How many chunks the replay of ``bag`` writes."""
    replay_module.replay_signals(bag, tmp_path / 'count', with_figures=False)
    with open(tmp_path / 'count' / 'bag' / 'bag.mcap', 'rb') as f:
        return make_reader(f).get_summary().statistics.chunk_count


def _pid_once(log, lines):
    """:func:`_pid`, once ``log`` holds ``lines`` lines: the other process has built every
    chunk, however loaded the machine (a fixed sleep can run out first)."""
    def draw(sig, path):
        end = time.monotonic() + 60.0
        while time.monotonic() < end and not (
                log.exists() and len(log.read_text().splitlines()) >= lines):
            time.sleep(0.01)
        _pid(sig, path)
    return draw


def _one_process_bag(sig, path):
    """The replay's bag as write_bag writes it, every chunk built in this process."""
    params = replay_module.at_bag_rate(replay_module.GraphParams(), path,
                                       float(np.median(np.diff(sig['stamp_ns']))) * 1e-9)
    write_bag(path, sig['stamp_ns'], *replay_module.bag_contents(sig, params))
    return (path / f'{path.name}.mcap').read_bytes()


def _noting_builds(monkeypatch, log):
    """build_chunk, noting which process built which chunk (both: the other is forked after)."""
    build = replay_module.build_chunk

    def build_noted(plan, j):
        with open(log, 'a') as f:
            f.write(f'{os.getpid()} {j}\n')
        return build(plan, j)
    monkeypatch.setattr(replay_module, 'build_chunk', build_noted)


@pytest.mark.parametrize('slow', ['first_figure', 'last_figure'])
def test_two_processes_meet_in_the_middle(stoop_bag, tmp_path, monkeypatch, slow):
    """The other process takes the first figure, then the chunks from the front; this one
    the last figure, then the chunks from the back. Whoever is free builds the chunks
    the other has not begun, and the bag is the one one process writes, byte for byte."""
    log = tmp_path / 'chunks'
    slowly = _pid_once(log, _chunk_count(stoop_bag, tmp_path))
    _noting_builds(monkeypatch, log)
    first, last = (slowly, _pid) if slow == 'first_figure' else (_pid, slowly)
    monkeypatch.setattr(replay_module, 'FIGURES', (('a.png', first), ('b.png', last)))
    summary, sig, _ = replay_module.replay_signals(stoop_bag, tmp_path / 'o')
    a, b = (int((tmp_path / 'o' / name).read_text()) for name in summary['figures'])
    assert a != os.getpid() and b == os.getpid()
    builds = [tuple(map(int, line.split())) for line in log.read_text().splitlines()]
    assert sorted(j for _, j in builds) == list(range(len(builds))) and len(builds) > 2
    assert {pid for pid, _ in builds} == ({os.getpid()} if slow == 'first_figure' else {a})
    written = (tmp_path / 'o' / 'bag' / 'bag.mcap').read_bytes()
    assert written == _one_process_bag(sig, tmp_path / 'one' / 'bag')
    with open(tmp_path / 'o' / 'bag' / 'bag.mcap', 'rb') as f:
        assert summary['messages_written'] == sum(1 for _ in make_reader(f).iter_messages())


@pytest.mark.parametrize('slow', ['first_figure', 'last_figure'], ids=['here', 'in_the_other'])
def test_a_chunk_that_fails_fails_the_replay_and_writes_nothing(stoop_bag, tmp_path,
                                                                monkeypatch, slow):
    def fails(plan, j):
        raise ValueError('cannot build this chunk')
    monkeypatch.setattr(replay_module, 'build_chunk', fails)
    first, last = (_pid_slowly, _pid) if slow == 'first_figure' else (_pid, _pid_slowly)
    monkeypatch.setattr(replay_module, 'FIGURES', (('a.png', first), ('b.png', last)))
    with pytest.raises(ValueError, match='cannot build this chunk'):
        replay_module.replay(stoop_bag, tmp_path / 'o')
    assert not (tmp_path / 'o').exists() and not list(tmp_path.glob('.o.*'))


def test_chunks_past_the_shared_space_come_back_pickled(stoop_bag, tmp_path, monkeypatch):
    """The other process leaves its chunks in memory shared with this one while they fit,
    and sends the rest through the pipe: the bag is the same either way."""
    log = tmp_path / 'how'
    put = replay_module._ChunkSpace.put

    def put_noted(self, chunk):
        out = put(self, chunk)
        with open(log, 'a') as f:
            f.write('pickled\n' if out is chunk else 'shared\n')
        return out
    slowly = _pid_once(log, _chunk_count(stoop_bag, tmp_path))
    monkeypatch.setattr(replay_module._ChunkSpace, 'put', put_noted)
    monkeypatch.setattr(replay_module._ChunkSpace, 'MAX_BYTES', 3 << 20)
    monkeypatch.setattr(replay_module, 'FIGURES', (('a.png', _pid), ('b.png', slowly)))
    summary, sig, _ = replay_module.replay_signals(stoop_bag, tmp_path / 'o')
    how = log.read_text().split()
    assert 'shared' in how and 'pickled' in how and how == sorted(how, reverse=True)
    assert (tmp_path / 'o' / 'bag' / 'bag.mcap').read_bytes() == _one_process_bag(
        sig, tmp_path / 'one' / 'bag')


def test_no_shared_space_means_every_chunk_comes_back_pickled(stoop_bag, tmp_path, monkeypatch):
    """Where the shared space cannot be mapped (strict overcommit), the replay goes on."""
    def refused(*args, **kwargs):
        raise OSError(12, 'Cannot allocate memory')
    monkeypatch.setattr(replay_module, 'mmap', types.SimpleNamespace(mmap=refused))
    monkeypatch.setattr(replay_module, 'FIGURES', (('a.png', _pid), ('b.png', _pid_slowly)))
    summary, sig, _ = replay_module.replay_signals(stoop_bag, tmp_path / 'o')
    assert (tmp_path / 'o' / 'bag' / 'bag.mcap').read_bytes() == _one_process_bag(
        sig, tmp_path / 'one' / 'bag')


def test_a_failed_replay_waits_for_the_other_process(stoop_bag, tmp_path, monkeypatch):
    """After a failure, tasks already queued to the other process still run and claim in
    the shared array, whose memory the next replay's may reuse: the failed replay returns
    only once that process has gone (a successful one need not wait: nothing is left)."""
    monkeypatch.setattr(replay_module, 'FIGURES', (('a.png', _pid_slowly), ('b.png', _fails)))
    with pytest.raises(ValueError, match='cannot draw this'):
        replay_module.replay(stoop_bag, tmp_path / 'failed')
    assert multiprocessing.active_children() == []
