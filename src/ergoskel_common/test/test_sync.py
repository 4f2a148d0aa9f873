import itertools

import pytest

from ergoskel_common.sync import Joiner, LoopGate


def test_exact_join_waits_for_every_input():
    j = Joiner(['load', 'cop'])
    assert j.add('load', 10, 'L10') == []
    assert j.add('cop', 10, 'C10') == [(10, {'load': 'L10', 'cop': 'C10'})]


def test_hold_is_the_latest_at_or_before_the_stamp():
    j = Joiner(['v'], hold=['js'])
    assert j.add('js', 5, 'J5') == []
    assert j.add('v', 10, 'V10') == []          # js might still bring a stamp <= 10
    assert j.add('js', 9, 'J9') == []           # still below 10
    assert j.add('js', 12, 'J12') == [(10, {'v': 'V10', 'js': 'J9'})]
    assert j.add('v', 11, 'V11') == [(11, {'v': 'V11', 'js': 'J9'})]
    assert j.add('v', 12, 'V12') == [(12, {'v': 'V12', 'js': 'J12'})]


def test_samples_before_any_hold_value_are_dropped_like_the_replay():
    j = Joiner(['v'], hold=['js'])
    j.add('v', 1, 'a')
    assert j.add('js', 2, 'J2') == []
    assert j.dropped == 1
    assert j.add('v', 2, 'b') == [(2, {'v': 'b', 'js': 'J2'})]


@pytest.mark.parametrize('order', list(itertools.permutations(range(3))))
def test_any_interleaving_gives_the_same_samples(order):
    streams = [[('a', t, f'a{t}') for t in range(4)],
               [('b', t, f'b{t}') for t in range(4)],
               [('h', t, f'h{t}') for t in (0, 2, 3)]]
    j = Joiner(['a', 'b'], hold=['h'])
    out = []
    queues = [list(s) for s in streams]
    while any(queues):
        for i in order:  # round-robin in this topic order
            if queues[i]:
                out += j.add(*queues[i].pop(0))
    assert [(t, s['h']) for t, s in out] == [(0, 'h0'), (1, 'h0'), (2, 'h2'), (3, 'h3')]


def test_pending_is_bounded():
    j = Joiner(['a', 'b'], max_pending=3)
    for t in range(5):
        j.add('a', t, t)
    assert j.dropped == 2          # stamps 0 and 1 given up
    assert j.add('b', 0, 0) == []  # too old: given up at once
    assert j.dropped == 3
    assert [t for t, _ in j.add('b', 2, 2)] == [2]
    assert [t for t, _ in j.add('b', 3, 3)] == [3]


def test_loop_gate_orders_the_closed_loop():
    g = LoopGate(max_wait=5)
    assert g.setpoint(0, 's0') == [(0, 's0', None)]       # first sample: no measurement yet
    assert g.setpoint(1, 's1') == []                       # waits for the answer to 0
    assert g.measurement(0, 'm0') == [(1, 's1', 'm0')]
    assert g.measurement(1, 'm1') == []                    # nothing queued
    assert g.setpoint(2, 's2') == [(2, 's2', 'm1')]
    assert g.late == 0


def test_loop_gate_waits_a_bounded_number_of_samples():
    g = LoopGate(max_wait=2)
    assert g.setpoint(0, 's0') == [(0, 's0', None)]
    assert g.setpoint(1, 's1') == [] and g.setpoint(2, 's2') == []
    # A third setpoint behind the unanswered command: the oldest goes, without its answer.
    assert g.setpoint(3, 's3') == [(1, 's1', None)]
    assert g.late == 1
    # The late answer to 0 is still the newest measurement; 1 is now the awaited one.
    assert g.measurement(0, 'm0') == []
    assert g.measurement(1, 'm1') == [(2, 's2', 'm1')]
    assert g.measurement(0, 'stale') == []                 # older than m1: ignored
    assert g.measurement(2, 'm2') == [(3, 's3', 'm2')]


def test_loop_gate_with_no_wait_acts_on_the_newest_measurement():
    g = LoopGate(max_wait=0)
    assert [r[0] for r in g.setpoint(0, 's0') + g.setpoint(1, 's1')] == [0, 1]
    assert g.measurement(1, 'm1') == [] and g.setpoint(2, 's2') == [(2, 's2', 'm1')]
