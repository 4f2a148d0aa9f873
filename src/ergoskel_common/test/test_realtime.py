"""The loop's real-time priority: taken where the user may, refused in one line where not.

Each case runs in a child process of its own: the scheduling policy, the memory lock and
the CPU set must not leak into the test process."""

import json
import os
import subprocess
import sys

import pytest

from ergoskel_common.realtime import go_realtime, parse_cpus

CHILD = '''
import json, os, resource, sys
from ergoskel_common.realtime import go_realtime
unprivileged, cpus = json.loads(sys.argv[1])
if unprivileged:  # no real-time rights: no rtprio, 64 KiB of memlock, no root to override
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    resource.setrlimit(resource.RLIMIT_MEMLOCK, (65536, 65536))
    if os.getuid() == 0:
        try:
            os.setuid(65534)
        except PermissionError:  # a container's root without CAP_SETUID
            pass
refused = go_realtime(priority=10, cpus=set(cpus) if cpus else None)
print(json.dumps({'refused': refused, 'fifo': os.sched_getscheduler(0) == os.SCHED_FIFO,
                  'cpus': sorted(os.sched_getaffinity(0)), 'root': os.getuid() == 0}))
'''


def child(unprivileged=False, cpus=None) -> dict:
    out = subprocess.run([sys.executable, '-c', CHILD, json.dumps([unprivileged, cpus])],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def test_fifo_is_taken_exactly_when_not_refused():
    got = child()
    said = any('SCHED_FIFO' in line for line in got['refused'])
    assert got['fifo'] != said, got


def test_without_real_time_rights_each_refusal_is_one_line_and_it_goes_on():
    got = child(unprivileged=True)
    if got['root']:
        pytest.skip('root here cannot drop to an unprivileged user: no refusal to see')
    assert not got['fifo']
    fifo, memory = got['refused']
    assert 'SCHED_FIFO priority 10 refused' in fifo and 'rtprio' in fifo
    assert memory.startswith('memory not locked') and 'memlock' in memory


def test_the_process_is_pinned_to_the_cpus_asked_for():
    assert child(cpus=[0])['cpus'] == [0]
    got = child(cpus=[4096])
    assert got['cpus'] == sorted(os.sched_getaffinity(0))  # left as it was
    assert any(line.startswith('CPUs [4096] refused') for line in got['refused'])


def test_a_priority_outside_fifos_range_is_refused_before_anything_changes():
    with pytest.raises(ValueError, match='SCHED_FIFO takes 1 to 99'):
        go_realtime(priority=0)


def test_cpu_lists():
    assert parse_cpus('') is None and parse_cpus(' ') is None
    assert parse_cpus('1') == {1}
    assert parse_cpus('0,2-3') == {0, 2, 3}
    with pytest.raises(ValueError, match="give numbers, ranges or both"):
        parse_cpus('one')
