"""Every executable of the stack starts with `ros2 run`, brings up its nodes, and stops cleanly
on Ctrl-C: each node alone, and the processes of each launch layout with each drive."""

import os
import signal
import subprocess
import time

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: these tests need the real rclpy')

from graph_harness import params_file_for_tests  # noqa: E402
from ergoskel_common import contract as C  # noqa: E402


def _executable(process, nodes):
    return (C.NODES[process].package, process) if nodes == (process,) \
        else ('ergoskel_bringup', process)


# (package, executable) started together -> the nodes they bring up between them: each layout,
# with each drive
ROUNDS = {f'{layout}-{drive}': (tuple(_executable(*p) for p in procs.items()),
                                {n for nodes in procs.values() for n in nodes})
          for layout in C.LAYOUTS for drive in C.DRIVES
          for procs in (C.layout(layout, drive),)}


@pytest.fixture(scope='module')
def observer():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('ergoskel_test_observer', context=context)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


@pytest.mark.parametrize('executables, nodes', ROUNDS.values(), ids=list(ROUNDS))
def test_executables_start_and_stop_cleanly(observer, executables, nodes):
    def up():
        return nodes & set(observer.get_node_names())
    end = time.monotonic() + 20.0
    while up() and time.monotonic() < end:  # the last round's nodes have left the graph
        time.sleep(0.2)
    assert not up(), f'still there from before: {sorted(up())}'
    params = params_file_for_tests()
    procs = [subprocess.Popen(['ros2', 'run', pkg, exe, '--ros-args', '--params-file', params],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)
             for pkg, exe in executables]
    try:
        end = time.monotonic() + 30.0
        while up() != nodes and time.monotonic() < end:
            time.sleep(0.2)
        assert up() == nodes, f'missing: {sorted(nodes - up())}'
        assert all(p.poll() is None for p in procs)
    finally:
        for p in procs:
            os.killpg(p.pid, signal.SIGINT)
        outs = [p.communicate(timeout=20) for p in procs]
    for (pkg, exe), p, (_, err) in zip(executables, procs, outs):
        assert p.returncode == 0, f'{pkg} {exe} exited {p.returncode}: {err[-2000:]}'
        assert 'Traceback' not in err and 'RCLError' not in err, f'{pkg} {exe}: {err[-2000:]}'
