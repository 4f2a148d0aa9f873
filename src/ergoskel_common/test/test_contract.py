"""The layouts of the launch file with each drive at the loop's end."""

import pytest

from ergoskel_common import contract as C


def test_each_layout_with_the_sim_drive_is_the_motor_graph():
    for name in C.LAYOUTS:
        assert C.layout(name) == C.LAYOUTS[name]
    assert C.LAYOUTS['composed']['graph'] == tuple(n for n in C.NODES if n != 'drive')


def test_canopen_puts_the_drive_where_the_motor_was_in_processes_of_their_own_names():
    assert C.layout('composed', 'canopen') == {'graph_canopen': (
        'insole', 'cop', 'hd', 'required_torque', 'view', 'pid', 'safety', 'drive')}
    assert C.layout('split', 'canopen') == {'estimation': C.ESTIMATION_NODES,
                                            'loop_canopen': ('pid', 'safety', 'drive')}
    procs = C.layout('processes', 'canopen')
    assert 'motor' not in procs and procs['drive'] == ('drive',) and len(procs) == 8


def test_an_unknown_layout_or_drive_is_named():
    with pytest.raises(ValueError, match="no layout 'seven'"):
        C.layout('seven')
    with pytest.raises(ValueError, match="no drive 'ethercat'; the drives are sim, canopen"):
        C.layout('split', 'ethercat')
