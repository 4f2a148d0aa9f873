"""Bad bags and bad parameters: one clear error naming the problem, and nothing written."""

import hashlib

import numpy as np
import pytest

from ergoskel_common.outputs import OutputError
from ergoskel_common.params import ParamError
from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import BagError, read_topics, write_bag
from ergoskel_cli.cli import main
from ergoskel_runtime.graph import GraphParams
from ergoskel_runtime.replay import replay, replay_signals
from ergoskel_runtime.report import human_summary


def _rewrite(src, dst, edit=None, drop=()):
    """A copy of the bundled bag's two required topics, edited."""
    cols = read_topics(src, T.REQUIRED_INPUTS)
    stamps = cols[T.INSOLE_VOLTAGE.name]['stamp_ns']
    streams = []
    for topic in T.REQUIRED_INPUTS:
        if topic.name in drop:
            continue
        sig = {k: v.copy() for k, v in cols[topic.name].items() if k != 'stamp_ns'}
        if edit:
            edit(topic, sig)
        streams.append((topic, sig, None))
    write_bag(dst, stamps, streams)
    return dst


def _fails(bag, out, words):
    before = sorted(p.name for p in out.parent.iterdir())
    with pytest.raises(BagError) as err:
        replay(bag, out)
    assert words in str(err.value) and str(bag) in str(err.value)
    assert not out.exists()
    assert sorted(p.name for p in out.parent.iterdir()) == before  # no partial files


def test_truncated_bag(bag_copy, tmp_path):
    (mcap,) = bag_copy.glob('*.mcap')
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    _fails(bag_copy, tmp_path / 'out', 'cannot read bag')


def test_missing_topic(stoop_bag, tmp_path):
    bag = _rewrite(stoop_bag, tmp_path / 'nojoints', drop=(T.JOINT_STATES.name,))
    _fails(bag, tmp_path / 'out', 'missing topic(s) /exo/joint_states')


def test_nan_reading(stoop_bag, tmp_path):
    def poison(topic, sig):
        if topic is T.INSOLE_VOLTAGE:
            sig['voltage2'][1234] = np.nan
    bag = _rewrite(stoop_bag, tmp_path / 'nan', edit=poison)
    _fails(bag, tmp_path / 'out', 'voltage2 is not finite at message 1234')


def test_not_a_bag(tmp_path):
    (tmp_path / 'empty').mkdir()
    _fails(tmp_path / 'empty', tmp_path / 'out', 'not a rosbag2 bag')
    _fails(tmp_path / 'nothing', tmp_path / 'out', 'no such bag')


def test_wrong_message_type(stoop_bag, tmp_path):
    fake = T.Topic(T.JOINT_STATES.name, T.POINT_STAMPED, 'x', {'x': 'point.x'}, '')
    cols = read_topics(stoop_bag, [T.INSOLE_VOLTAGE])[T.INSOLE_VOLTAGE.name]
    v = {k: x for k, x in cols.items() if k != 'stamp_ns'}
    bag = tmp_path / 'wrongtype'
    write_bag(bag, cols['stamp_ns'],
              [(T.INSOLE_VOLTAGE, v, None), (fake, {'x': v['voltage0']}, None)])
    _fails(bag, tmp_path / 'out', 'has type geometry_msgs/msg/PointStamped, expected '
                                  'sensor_msgs/msg/JointState')


def test_existing_output_is_not_touched(stoop_bag, tmp_path):
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'keep.txt').write_text('mine')
    with pytest.raises(OutputError, match='out: exists; output folder must be a new path'):
        replay(stoop_bag, out)
    assert [p.name for p in out.iterdir()] == ['keep.txt']


def test_input_bag_is_not_modified(bag_copy, tmp_path):
    def digest():
        return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in bag_copy.iterdir()}
    before = digest()
    replay(bag_copy, tmp_path / 'out')
    assert digest() == before


@pytest.mark.parametrize('text, words', [
    ('pid:\n  ros__parameters:\n    kp: -3.0\n', 'kp: -3.0 is below its minimum'),
    ('pid:\n  ros__parameters:\n    kp: -3\n', "kp' to '-3' of type 'INTEGER', expecting type "
                                               "'DOUBLE'"),
    ('pid:\n  ros__parameters:\n    kpp: 1.0\n', "/pid has no parameter 'kpp'"),
    ('pidd:\n  ros__parameters:\n    kp: 1.0\n', 'no node is called /pidd'),
    ('pid: [\n', 'not valid YAML'),
])
def test_bad_parameter_file(tmp_path, text, words):
    f = tmp_path / 'p.yaml'
    f.write_text(text)
    with pytest.raises(ParamError) as err:
        GraphParams.from_yaml(f)
    assert words in str(err.value) and str(f) in str(err.value)


def test_cli_prints_one_error_line_and_fails(tmp_path, capsys):
    assert main(['replay', str(tmp_path / 'none'), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f'ergoskel: error: {tmp_path / "none"}: no such bag']
    assert not (tmp_path / 'o').exists()


def _empty_mcap(bag):
    (mcap,) = bag.glob('*.mcap')
    mcap.write_bytes(b'')


def _random_mcap(bag):
    (mcap,) = bag.glob('*.mcap')
    mcap.write_bytes(np.random.default_rng(7).integers(0, 256, 4096, dtype=np.uint8).tobytes())


def _no_samples(bag, tmp_path):
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin
    dst = tmp_path / 'nosamples'
    with Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for topic in T.REQUIRED_INPUTS:
            w.add_connection(topic.name, topic.msgtype, typestore=T.TYPESTORE)
    return dst


def _unknown_topics(bag, tmp_path):
    fake = T.Topic('/some/other', T.POINT_STAMPED, 'x', {'x': 'point.x'}, '')
    dst = tmp_path / 'unknown'
    write_bag(dst, np.arange(1, 11, dtype=np.int64) * 1_000_000, [(fake, {'x': np.zeros(10)},
                                                                     None)])
    return dst


@pytest.mark.parametrize('case, words', [
    ('truncated', 'cannot read bag'), ('empty', 'cannot read bag'),
    ('corrupted', 'cannot read bag'), ('no_samples', 'has no messages'),
    ('unknown_topics', 'missing topic(s) /exo/joint_states, /insole/right/voltage '
                       '(it has /some/other)'),
    ('bad_yaml', 'not valid YAML'), ('yaml_not_params', 'a value before ros__parameters'),
    ('param_out_of_range', 'assist_percent: 150.0 is above its maximum 100.0')])
def test_every_bad_file_gives_one_error_line_exit_2_and_no_output(
        case, words, bag_copy, stoop_bag, tmp_path, capsys):
    bag, args, named = bag_copy, [], bag_copy
    if case == 'truncated':
        (mcap,) = bag.glob('*.mcap')
        mcap.write_bytes(mcap.read_bytes()[:100_000])
    elif case == 'empty':
        _empty_mcap(bag)
    elif case == 'corrupted':
        _random_mcap(bag)
    elif case == 'no_samples':
        bag = named = _no_samples(stoop_bag, tmp_path)
    elif case == 'unknown_topics':
        bag = named = _unknown_topics(stoop_bag, tmp_path)
    else:
        named = tmp_path / 'params.yaml'
        named.write_text({'bad_yaml': 'pid: {kp: [\n',
                          'yaml_not_params': 'pid:\n  kp: 1\n',
                          'param_out_of_range': 'required_torque:\n  ros__parameters:\n'
                                                '    assist_percent: 150.0\n'}[case])
        args = ['--params', str(named)]
    out = tmp_path / 'out'
    assert main(['replay', str(bag), '--out', str(out), '--quiet', *args]) == 2
    lines = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert len(lines) == 1
    assert lines[0].startswith(f'ergoskel: error: {named}') and words in lines[0]
    assert not out.exists() and not list(tmp_path.glob('.out.*'))


def test_a_rate_the_parameters_refuse_names_the_bag(stoop_bag, tmp_path, capsys):
    slow = stoop_bag.parent / 'weight_shift'  # 100 Hz: one sample outlasts the anti-windup
    assert main(['replay', str(slow), '--out', str(tmp_path / 'o'), '--quiet']) == 2
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert len(err) == 1 and f'{slow}: at its 100 Hz sample rate' in err[0]
    assert 'antiwindup_tau_s' in err[0] and not (tmp_path / 'o').exists()


def test_gaps_in_the_inputs_are_reported_with_their_times(stoop_bag, tmp_path):
    cols = read_topics(stoop_bag, T.REQUIRED_INPUTS)
    stamps = cols[T.INSOLE_VOLTAGE.name]['stamp_ns']
    keep = np.ones(stamps.size, bool)
    keep[2000:2100] = False  # the insole falls silent after its sample at 1.999 s
    sig = {t.name: {k: v for k, v in cols[t.name].items() if k != 'stamp_ns'}
           for t in T.REQUIRED_INPUTS}
    write_bag(tmp_path / 'gap', stamps, [(T.INSOLE_VOLTAGE, sig[T.INSOLE_VOLTAGE.name], keep),
                                         (T.JOINT_STATES, sig[T.JOINT_STATES.name], None)])
    summary = replay_signals(tmp_path / 'gap', tmp_path / 'out', with_figures=False)[0]
    (gap,) = summary['input_gaps']
    assert gap['topic'] == T.INSOLE_VOLTAGE.name and gap['missing_samples'] == 100
    assert gap['from_s'] == pytest.approx(1.999) and gap['to_s'] == pytest.approx(2.100)
    assert 'inputs  1 gap(s): /insole/right/voltage 1.999-2.100 s (100 missing)' in \
        human_summary(summary).splitlines()
    assert summary['samples'] == stamps.size - 100  # and the watchdog ticked through it
    assert summary['watchdog_ticks'] > 0


def test_progress_stays_out_of_piped_output(stoop_bag, tmp_path, capsys):
    assert main(['replay', str(stoop_bag), '--out', str(tmp_path / 'o')]) == 0
    captured = capsys.readouterr()
    assert captured.err == ''  # stderr is not a terminal here: tqdm shows no bar
    assert '\r' not in captured.out and 'wrote' in captured.out
