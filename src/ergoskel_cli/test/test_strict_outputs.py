"""summary.json is strict JSON, and a run names what it would otherwise silently replace."""

import json
from pathlib import Path

import pytest

from ergoskel_cli.cli import main

STOOP_BAG = Path(__file__).resolve().parents[3] / 'bags' / 'stoop_10kg'


@pytest.fixture
def stoop_bag():
    return STOOP_BAG


def _no_bare_constants(text):
    raise AssertionError(f'summary.json holds {text}, which is not JSON')


def test_a_nan_fault_gives_null_with_the_reason_not_bare_nan(stoop_bag, tmp_path, capsys):
    out = tmp_path / 'out'
    assert main(['replay', str(stoop_bag), '-o', str(out), '-q',
                 '--fault', 'nan:insole@2+0.01']) == 0
    s = json.loads((out / 'summary.json').read_text(), parse_constant=_no_bare_constants)
    # 10 insole messages at 1 kHz from 2.000 s carry NaN: the required torque is undefined there.
    assert s['peak_required_torque_nm'] is None
    assert s['peak_required_torque_nm_why'] == ('body_torque_nm is not finite at 10 of 7800 '
                                                'samples (first at t = 2.000 s)')
    assert s['peak_bcf_reduction_percent'] is None
    assert s['peak_bcf_reduction_percent_why'].startswith('bcf_n is not finite at 10 of 7800')
    assert s['peak_command_torque_nm'] > 0 and 'peak_command_torque_nm_why' not in s
    assert 'required peak undefined N.m' in capsys.readouterr().out


@pytest.mark.parametrize('node', ['pid', 'safety', 'motor'])
def test_a_sample_period_the_bag_contradicts_is_refused_not_replaced(node, stoop_bag, tmp_path,
                                                                     capsys):
    f = tmp_path / 'p.yaml'
    f.write_text(f'{node}:\n  ros__parameters:\n    sample_period_s: 0.002\n')
    out = tmp_path / 'out'
    assert main(['replay', str(stoop_bag), '-o', str(out), '-q', '--params', str(f)]) == 2
    (line,) = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert line == (f'ergoskel: error: {f}: {node}.sample_period_s is 0.002 s but {stoop_bag} is '
                    f'sampled every 0.001 s (1000 Hz); the replay runs at the bag\'s period, as '
                    f'the live nodes must: set 0.001 or leave it out')
    assert not out.exists()
