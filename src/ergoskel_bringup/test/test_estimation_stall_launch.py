"""Split layout: mid-lift the estimation process stalls, then dies; the supervisor, in the
loop's own process, finds its inputs stale, ramps the motor current to zero, and keeps
running and answering."""

import os
import signal
import unittest
from pathlib import Path

import numpy as np
import pytest

launch_testing = pytest.importorskip(
    'launch_testing', reason='launch_testing (ROS 2 Jazzy) is not installed here')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from graph_harness import (PLAY_DELAY_S, RATE, SAMPLES, Collector, bag_path,  # noqa: E402
                           launch_graph, params_file_for_tests)
from ergoskel_common import contract as C  # noqa: E402
from ergoskel_control.safety import SafetyParams  # noqa: E402
from ergoskel_runtime import topics as T  # noqa: E402

STALL_AT = 2300  # commands received: mid-lift, near the peak of the command


@pytest.mark.launch_test
def generate_test_description():
    params_file = params_file_for_tests()
    return (launch_graph(bag_path(), layout='split', params_file=params_file),
            {'params_file': params_file})


def pids_of(executable: str, params_file: str) -> list[int]:
    """Processes running ergoskel_bringup's ``executable`` with this test's parameter file."""
    found = []
    for proc in Path('/proc').iterdir():
        try:
            argv = (proc / 'cmdline').read_bytes().split(b'\0')
        except OSError:  # not a process, or gone meanwhile
            continue
        args = [a.decode(errors='replace') for a in argv]
        if params_file in args and any(a.endswith('ergoskel_bringup/' + executable)
                                       for a in args):
            found.append(int(proc.name))
    return found


class TestEstimationStall(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.c = Collector([T.SAFETY_COMMAND])
        cls.diag = []
        cls.c.node.create_subscription(DiagnosticArray, C.DIAGNOSTICS, cls.diag.append, 100)
        cls.rearm = cls.c.node.create_client(Trigger, C.REARM_SERVICE)

    @classmethod
    def tearDownClass(cls):
        cls.c.close()

    def test_stall_and_crash_of_estimation_trip_the_watchdog_not_the_loop(self, params_file):
        c, p = self.c, SafetyParams()
        cmds = c.rows[T.SAFETY_COMMAND.name]
        duration = SAMPLES / 1000.0 / RATE
        self.assertTrue(self.rearm.wait_for_service(timeout_sec=30.0))
        self.assertTrue(c.spin_until(lambda: len(cmds) >= STALL_AT,
                                     timeout_s=PLAY_DELAY_S + 3 * duration))
        [estimation] = pids_of('estimation', params_file)
        [loop] = pids_of('loop', params_file)
        os.kill(estimation, signal.SIGSTOP)                       # a stall
        try:
            def trips(since=0):
                return [s for m in self.diag[since:] for s in m.status
                        if s.level == DiagnosticStatus.ERROR and 'trip' in
                        [kv.value for kv in s.values if kv.key == 'event']]
            before = len(self.diag)
            self.assertEqual([s.message for s in trips()], [], 'a trip before the stall')

            def tripped():
                return [s for s in trips(before) if 'stale_input' in
                        [kv.value for kv in s.values if kv.key == 'faults']]
            self.assertTrue(c.spin_until(lambda: tripped(), timeout_s=30.0))
            # The ramp: one command a period, on the loop's own, down to exactly zero.
            self.assertTrue(c.spin_until(lambda: cmds[-1][1]['safe_current_a'] == 0.0,
                                         timeout_s=30.0))
        finally:
            os.kill(estimation, signal.SIGKILL)                   # then a crash
        trip = int(next(kv.value for kv in tripped()[0].values if kv.key == 'stamp_ns'))
        got = c.columns(T.SAFETY_COMMAND.name)
        t, i = got['stamp_ns'], got['safe_current_a']
        self.assertGreater(i[t < trip][-1], 3.0, 'the stall came mid-lift')
        ramp = np.diff(i[np.searchsorted(t, trip) - 1:])
        self.assertTrue(np.all(np.abs(ramp) <= p.stop_rate_a_per_s * 1e-3 + 1e-9))
        self.assertEqual(i[-1], 0.0)
        # The loop's process outlives estimation's and still answers: the re-arm is refused,
        # since no sound sample has come since.
        heard = len(self.diag)
        future = self.rearm.call_async(Trigger.Request())
        c.executor.spin_until_future_complete(future, timeout_sec=10.0)
        self.assertFalse(future.result().success)
        self.assertTrue(Path(f'/proc/{loop}').exists())
        self.assertEqual(pids_of('estimation', params_file), [])
        self.assertTrue(c.spin_until(lambda: len(self.diag) > heard, timeout_s=10.0))
