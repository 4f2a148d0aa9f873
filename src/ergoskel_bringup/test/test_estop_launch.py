"""The e-stop in the live graph: mid-lift, the motor current ramps to zero, stays there, and
comes back only after a deliberate re-arm with the wearer upright; in each layout of the
launch file (composed, split, processes)."""

import unittest

import numpy as np
import pytest

launch_testing = pytest.importorskip(
    'launch_testing', reason='launch_testing (ROS 2 Jazzy) is not installed here')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from std_msgs.msg import Bool  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from graph_harness import (LAYOUTS, PLAY_DELAY_S, RATE, SAMPLES, Collector,  # noqa: E402
                           bag_path, launch_graph)
from ergoskel_common import contract as C  # noqa: E402
from ergoskel_control.safety import SafetyParams  # noqa: E402
from ergoskel_runtime import topics as T  # noqa: E402

STOP_AT = 2300  # commands received: mid-lift, near the peak of the command


@pytest.mark.launch_test
@launch_testing.parametrize('layout', LAYOUTS)
def generate_test_description(layout):
    return launch_graph(bag_path(), layout=layout)


class TestEmergencyStop(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.c = Collector([T.SAFETY_COMMAND, T.TORQUE_COMMAND])
        cls.diag = []
        cls.c.node.create_subscription(DiagnosticArray, C.DIAGNOSTICS, cls.diag.append, 100)
        cls.estop = cls.c.node.create_publisher(Bool, C.ESTOP, 10)
        cls.rearm = cls.c.node.create_client(Trigger, C.REARM_SERVICE)

    @classmethod
    def tearDownClass(cls):
        cls.c.close()

    def call_rearm(self):
        future = self.rearm.call_async(Trigger.Request())
        self.c.executor.spin_until_future_complete(future, timeout_sec=10.0)
        return future.result()

    def test_estop_ramps_to_zero_and_rearm_needs_upright(self):
        c, p = self.c, SafetyParams()
        cmds = c.rows[T.SAFETY_COMMAND.name]
        duration = SAMPLES / 1000.0 / RATE
        self.assertTrue(self.rearm.wait_for_service(timeout_sec=30.0))
        self.assertTrue(c.spin_until(lambda: len(cmds) >= STOP_AT,
                                     timeout_s=PLAY_DELAY_S + 3 * duration))
        self.estop.publish(Bool(data=True))
        self.assertTrue(c.spin_until(lambda: any(
            s.level == DiagnosticStatus.ERROR and 'emergency stop' in s.message
            for m in self.diag for s in m.status), timeout_s=10.0))
        refused = self.call_rearm()                  # mid-lift: the wearer is bent over
        self.assertFalse(refused.success)
        self.assertIn('upright', refused.message)
        self.assertTrue(c.spin_until(lambda: len(c.rows[T.TORQUE_COMMAND.name]) >= SAMPLES,
                                     timeout_s=3 * duration + 30))
        self.assertTrue(c.spin_until(lambda: len(cmds) >= SAMPLES, timeout_s=30))

        trip = next(int(kv.value) for m in self.diag for s in m.status for kv in s.values
                    if kv.key == 'stamp_ns' and 'emergency stop' in s.message)
        got = c.columns(T.SAFETY_COMMAND.name)
        t, i = got['stamp_ns'], got['safe_current_a']
        after = t >= trip
        self.assertGreater(i[np.argmax(after) - 1], 3.0, 'the stop came mid-lift')
        ramp = np.diff(i[np.argmax(after) - 1:])
        self.assertTrue(np.all(np.abs(ramp) <= p.stop_rate_a_per_s * 1e-3 + 1e-9))
        zero_from = trip + int((p.stop_ramp_s + 0.002) * 1e9)
        self.assertTrue(np.all(i[t >= zero_from] == 0.0), 'not zero 0.1 s after the e-stop')

        accepted = self.call_rearm()                 # the bag has ended upright
        self.assertTrue(accepted.success, accepted.message)
