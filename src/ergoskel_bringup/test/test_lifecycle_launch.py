"""The managed nodes taken through their lifecycle mid-lift, in each layout with each drive.

The launch file brings the supervisor, the PID and the motor or drive to active by
itself. While the bundled stoop plays, in its first lift, the test deactivates all
three as ``ros2 lifecycle set`` does (through their change_state services), lets
the lift go on, and activates them again. Then:

* from IN_FLIGHT samples after the last one was deactivated until they are asked to
  activate again, the supervisor commands zero current, and the motor or drive has
  zero current (to 1e-12 A);
* after the activation the assistance comes back in the same lift (the current
  rises above 1 A again);
* the supervisor never trips: a lifecycle pause is not a fault, and needs no re-arm;
* every sample of the bag is still answered, once.
"""

import unittest

import numpy as np
import pytest

launch_testing = pytest.importorskip(
    'launch_testing', reason='launch_testing (ROS 2 Jazzy) is not installed here')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from lifecycle_msgs.msg import Transition  # noqa: E402

from graph_harness import (LAYOUT_DRIVES, SAMPLES, Collector, launch_layout,  # noqa: E402
                           wait_for_outputs, wait_until_active)
from ergoskel_common import contract as C  # noqa: E402
from ergoskel_runtime import topics as T  # noqa: E402

TOPICS = (T.SAFETY_COMMAND, T.MOTOR_ELECTRICAL)
# The first lift of the stoop needs 6 to 11 A from sample 1600 to 3000: the loop is
# stopped inside it and started again before it ends.
DEACTIVATE_AT, ACTIVATE_AT = 1900, 2400
# Samples already past a node when it was deactivated (at the test's 0.1x, 50 samples are
# half a second of wall time) and the drive's stop ramp (stop_ramp_s, 50 samples).
IN_FLIGHT = 100


@pytest.mark.launch_test
@launch_testing.parametrize('layout, drive', LAYOUT_DRIVES)
def generate_test_description(layout, drive):
    return launch_layout(layout, drive)


class TestLifecycleMidLift(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.c = Collector(TOPICS)
        cls.diag = []
        cls.c.node.create_subscription(DiagnosticArray, C.DIAGNOSTICS, cls.diag.append, 100)

    @classmethod
    def tearDownClass(cls):
        cls.c.close()

    def test_deactivated_mid_lift_the_current_is_zero_and_comes_back(self, layout, drive):
        c = self.c
        loop = ('safety', 'pid', C.DRIVES[drive])
        states = wait_until_active(c, loop)  # the launch brought them up
        self.assertEqual(set(states.values()), {'active'}, states)

        commands = c.rows[T.SAFETY_COMMAND.name]
        self.assertTrue(c.spin_until(lambda: len(commands) >= DEACTIVATE_AT, 300),
                        f'the lift did not reach sample {DEACTIVATE_AT}: {len(commands)}')
        for name in loop:
            self.assertTrue(c.change_state(name, Transition.TRANSITION_DEACTIVATE), name)
            self.assertEqual(c.state(name), 'inactive', name)
        stopped = len(commands)
        self.assertTrue(c.spin_until(lambda: len(commands) >= ACTIVATE_AT, 300))
        started = len(commands)
        for name in reversed(loop):  # the drive first: it enables at its next command
            self.assertTrue(c.change_state(name, Transition.TRANSITION_ACTIVATE), name)
            self.assertEqual(c.state(name), 'active', name)

        done, counts = wait_for_outputs(c, TOPICS)
        self.assertTrue(done, f'not every sample was answered: {counts}')
        command = c.columns(T.SAFETY_COMMAND.name)
        measured = c.columns(T.MOTOR_ELECTRICAL.name)
        for cols in (command, measured):  # each sample answered once, in order
            self.assertEqual(cols['stamp_ns'].size, SAMPLES)
            self.assertTrue(np.all(np.diff(cols['stamp_ns']) > 0))
        # The stamps arrived in order: the k-th message received is sample k.
        inactive = slice(stopped + IN_FLIGHT, started)
        self.assertGreater(inactive.stop - inactive.start, 300)
        np.testing.assert_array_equal(command['safe_current_a'][inactive], 0.0)
        # the motor model's current settles on 1e-19 A, not on 0.0: its float residue
        np.testing.assert_allclose(measured['current_a'][inactive], 0.0, rtol=0, atol=1e-12)
        self.assertGreater(np.abs(measured['current_a'][:stopped]).max(), 1.0)  # assisting
        back = measured['current_a'][started:started + 600]
        self.assertGreater(np.abs(back).max(), 1.0, 'the assistance did not come back')

        trips = [s.message for m in self.diag for s in m.status
                 if s.name == C.SAFETY_STATUS_NAME and s.level == DiagnosticStatus.ERROR]
        self.assertEqual(trips, [], 'a lifecycle pause tripped the supervisor')
