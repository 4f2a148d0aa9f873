"""The launched graph, fed by `ros2 bag play`, commands what `ergoskel replay` commands, and
draws what its bag draws (/tf): in each layout of the launch file (composed, split, processes),
with each drive.

Every node computes in float64 from the same float64 inputs as the replay, in
the same sample order (the stamp gates of ergoskel_common.sync), so the
tolerance is 1e-9 in each signal's unit: any larger difference is an ordering
or synchronisation bug, not rounding. With ``drive:=canopen`` (the CiA 402 drive
node and the simulated drive in its process) the loop's signals differ from the
motor model's by the drive's integer steps, within ergoskel_drive.plant.TOLERANCE;
every other signal is still equal to 1e-9. Also checks, before the bag plays, that
the launch brought every managed node to active, and that refused parameters leave
the node as it was (the match then proves it).
"""

import unittest

import pytest

launch_testing = pytest.importorskip(
    'launch_testing', reason='launch_testing (ROS 2 Jazzy) is not installed here')

from graph_harness import (LAYOUT_DRIVES, Collector, assert_matches_replay,  # noqa: E402
                           launch_layout, wait_for_outputs, wait_until_active)
from ergoskel_common import contract as C  # noqa: E402
from ergoskel_drive.plant import TOLERANCE  # noqa: E402
from ergoskel_runtime import topics as T  # noqa: E402

TOPICS = T.OUTPUT_TOPICS + (T.TF,)


@pytest.mark.launch_test
@launch_testing.parametrize('layout, drive', LAYOUT_DRIVES)
def generate_test_description(layout, drive):
    return launch_layout(layout, drive)


class TestGraphMatchesReplay(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.collector = Collector(TOPICS)

    @classmethod
    def tearDownClass(cls):
        cls.collector.close()

    def test_graph_matches_replay(self, layout, drive):
        c = self.collector
        managed = [n for nodes in C.layout(layout, drive).values() for n in nodes
                   if C.NODES[n].managed]
        states = wait_until_active(c, managed)  # brought up by the launch file
        self.assertEqual(set(states.values()), {'active'}, states)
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
        assert_matches_replay(c, TOPICS, TOLERANCE if drive == 'canopen' else None)
