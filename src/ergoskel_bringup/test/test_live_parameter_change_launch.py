"""`ros2 param set` mid-bag: the torque command changes from the next sample on, and only then."""

import math
import unittest

import numpy as np
import pytest

launch_testing = pytest.importorskip(
    'launch_testing', reason='launch_testing (ROS 2 Jazzy) is not installed here')

from graph_harness import (PLAY_DELAY_S, RATE, SAMPLES, Collector, bag_path,  # noqa: E402
                           launch_graph)
from ergoskel_estimation import required_torque as rt  # noqa: E402
from ergoskel_runtime import topics as T  # noqa: E402
from ergoskel_runtime.bagio import read_topics  # noqa: E402

CHANGE_AFTER = 2000  # commands received; the lift is fully engaged by then


@pytest.mark.launch_test
def generate_test_description():
    return launch_graph(bag_path())


class TestLiveParameterChange(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.collector = Collector([T.REQUIRED_TORQUE, T.SPRING_TORQUE, T.TORQUE_COMMAND])

    @classmethod
    def tearDownClass(cls):
        cls.collector.close()

    def test_assist_change_takes_effect_at_one_sample(self):
        c = self.collector
        commands = c.rows[T.TORQUE_COMMAND.name]
        duration = SAMPLES / 1000.0 / RATE
        self.assertTrue(c.spin_until(lambda: len(commands) >= CHANGE_AFTER,
                                     timeout_s=PLAY_DELAY_S + 3 * duration))
        received_at_change = len(commands)
        res = c.set_parameters('required_torque', assist_percent=50.0)
        self.assertTrue(res[0].successful)
        self.assertTrue(c.spin_until(lambda: all(len(r) >= SAMPLES for r in c.rows.values()),
                                     timeout_s=3 * duration + 30))

        body = c.columns(T.REQUIRED_TORQUE.name)['body_torque_nm']
        spring = c.columns(T.SPRING_TORQUE.name)['spring_torque_nm']
        cmd = c.columns(T.TORQUE_COMMAND.name)['command_torque_nm']
        theta = read_topics(bag_path(), [T.JOINT_STATES])[T.JOINT_STATES.name][
            'torso_flexion_rad']
        full = rt.command_torque_nm(body, spring, theta, rt.TorqueParams())
        engaged = np.abs(full) > 1.0
        at_half = np.isclose(cmd, 0.5 * full, rtol=0, atol=1e-12) & engaged
        at_full = np.isclose(cmd, full, rtol=0, atol=1e-12) & engaged
        self.assertTrue(np.all(at_half | at_full | ~engaged))
        first_half = int(np.argmax(at_half))
        self.assertTrue(at_half.any() and not at_full[first_half:].any(),
                        'the command went back to 100 % after the change')
        self.assertFalse(at_half[:first_half].any())
        # It switched after the commands already received when the change was asked for,
        # and within a second of bag time (250 samples at this play rate) of it.
        self.assertGreaterEqual(first_half, received_at_change)
        self.assertLess(first_half, received_at_change + math.ceil(1000 * RATE) + 250)
