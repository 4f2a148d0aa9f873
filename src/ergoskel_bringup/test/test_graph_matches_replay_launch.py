"""The launched graph, fed by `ros2 bag play`, commands what `ergoskel replay` commands, and
draws what its bag draws (/tf): in each layout of the launch file (composed, split, processes).

Every node computes in float64 from the same float64 inputs as the replay, in
the same sample order (the stamp gates of ergoskel_common.sync), so the
tolerance is 1e-9 in each signal's unit: any larger difference is an ordering
or synchronisation bug, not rounding. Also checks, before the bag plays, that
refused parameters leave the node as it was (the match then proves it).
"""

import unittest

import pytest

launch_testing = pytest.importorskip(
    'launch_testing', reason='launch_testing (ROS 2 Jazzy) is not installed here')

from graph_harness import (LAYOUTS, Collector, assert_matches_replay, bag_path,  # noqa: E402
                           launch_graph, wait_for_outputs)
from ergoskel_runtime import topics as T  # noqa: E402

TOPICS = T.OUTPUT_TOPICS + (T.TF,)


@pytest.mark.launch_test
@launch_testing.parametrize('layout', LAYOUTS)
def generate_test_description(layout):
    return launch_graph(bag_path(), layout=layout)


class TestGraphMatchesReplay(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.collector = Collector(TOPICS)

    @classmethod
    def tearDownClass(cls):
        cls.collector.close()

    def test_graph_matches_replay(self):
        c = self.collector
        # Before the first sample: a refused value changes nothing.
        kp = c.get_parameter('pid', 'kp')
        res = c.set_parameters('pid', kp=-1.0)
        self.assertFalse(res[0].successful)
        res = c.set_parameters('pid', sample_period_s=0.002)
        self.assertFalse(res[0].successful)  # read-only
        res = c.set_parameters('required_torque', engage_full_rad=0.05)  # below the start
        self.assertFalse(res[0].successful)
        self.assertIn('must exceed', res[0].reason)
        self.assertEqual(c.get_parameter('pid', 'kp'), kp)

        done, counts = wait_for_outputs(c, TOPICS)
        self.assertTrue(done, f'not every output arrived: {counts}')
        assert_matches_replay(c, TOPICS)
