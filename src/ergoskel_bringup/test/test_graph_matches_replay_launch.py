"""The launched graph, fed by `ros2 bag play`, commands what `ergoskel replay` commands, and
draws what its bag draws (/tf): in each layout of the launch file (composed, split, processes).

Every node computes in float64 from the same float64 inputs as the replay, in
the same sample order (the stamp gates of ergoskel_common.sync), so the
tolerance is 1e-9 in each signal's unit: any larger difference is an ordering
or synchronisation bug, not rounding. Also checks, before the bag plays, that
refused parameters leave the node as it was (the match then proves it).
"""

import tempfile
import unittest
from pathlib import Path

import numpy as np
import pytest

launch_testing = pytest.importorskip(
    'launch_testing', reason='launch_testing (ROS 2 Jazzy) is not installed here')

from graph_harness import (LAYOUTS, PLAY_DELAY_S, RATE, Collector, bag_path,  # noqa: E402
                           launch_graph)
from ergoskel_runtime import topics as T  # noqa: E402
from ergoskel_runtime.bagio import read_topics  # noqa: E402
from ergoskel_runtime.replay import replay  # noqa: E402

TOLERANCE = 1e-9
SAMPLES = 7800
VIEWS = 390  # the first sample of each 20 ms (view.publish_period_s)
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

        duration = SAMPLES / 1000.0 / RATE
        want = {t.name: VIEWS if t is T.TF else SAMPLES for t in TOPICS}
        done = c.spin_until(lambda: all(len(c.rows[k]) >= n for k, n in want.items()),
                            timeout_s=PLAY_DELAY_S + 3 * duration + 30)
        counts = {k: len(v) for k, v in c.rows.items()}
        self.assertTrue(done, f'not every output arrived: {counts}')

        with tempfile.TemporaryDirectory() as tmp:
            replay(bag_path(), Path(tmp) / 'ref')
            ref = read_topics(Path(tmp) / 'ref' / 'bag', TOPICS)
        for topic in TOPICS:
            live = c.columns(topic.name)
            np.testing.assert_array_equal(live['stamp_ns'], ref[topic.name]['stamp_ns'],
                                          err_msg=topic.name)
            for sig in topic.fields:
                np.testing.assert_allclose(live[sig], ref[topic.name][sig], rtol=0,
                                           atol=TOLERANCE, err_msg=f'{topic.name} {sig}')
