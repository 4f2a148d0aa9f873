"""`ergoskel replay --drive canopen` and `ergoskel compare --drive canopen`: the bundled stoop
through the CiA 402 drive and its simulator, against the motor model's replay."""

import json
from pathlib import Path

import pytest

from ergoskel_cli.cli import main

STOOP = Path(__file__).resolve().parents[3] / 'bags' / 'stoop_10kg'


@pytest.fixture(scope='module')
def replays(tmp_path_factory):
    out = tmp_path_factory.mktemp('drive_cli')
    assert main(['replay', str(STOOP), '-o', str(out / 'motor'), '-q']) == 0
    assert main(['replay', str(STOOP), '-o', str(out / 'drive'), '-q', '--drive', 'canopen']) == 0
    return out


def test_the_replay_through_the_drive_says_what_the_drive_reported(replays):
    summary = json.loads((replays / 'drive' / 'summary.json').read_text())
    assert summary['drive_faults'] == []
    assert 'drive_faults' not in json.loads((replays / 'motor' / 'summary.json').read_text())


def test_compare_takes_the_drive_tolerance_when_told_the_recording_drove_it(replays, capsys):
    drive, motor = str(replays / 'drive' / 'bag'), str(replays / 'motor' / 'bag')
    capsys.readouterr()
    assert main(['compare', drive, motor]) == 1
    said = capsys.readouterr().out
    assert '/motor/electrical: current_a' in said
    assert said.rstrip().endswith('DIFFER: tolerance 1e-09 in the units of each signal')
    assert main(['compare', drive, motor, '--drive', 'canopen']) == 0
    assert capsys.readouterr().out.rstrip().splitlines()[-1].startswith('agree')
