"""Under SROS2 (Enforce), outsiders cannot drive, stop, re-arm or hear the graph, and the
secured graph still commands what the replay does; in each layout of the launch file.

The keystore is made by ``ergoskel security init``, as a user makes it. While the
bundled stoop plays, four outsiders, each its own process, try for the whole lift
to command 20 A on /safety/motor_command and /control/current_command, to
publish the e-stop, to call /safety/rearm and to listen to the motor command:

* ``none``: a participant with no certificates;
* ``stranger``: an enclave of the graph's own keystore (its CA) whose permissions
  grant none of that;
* ``rogue graph`` and ``rogue operator``: the graph's and the operator's enclaves from
  another keystore (another CA), whose own permissions grant all of it.

Then every output topic must equal the replay sample for sample, the supervisor
must have stayed armed, and no outsider may have matched a graph endpoint or heard
a message. Last, the keystore's operator stops the graph and is answered at re-arm:
the path the outsiders were refused is open to the one enclave the policy names.
"""

import functools
import json
import os
import subprocess
import sys
import tempfile
import time
import unittest
from pathlib import Path

import pytest

launch_testing = pytest.importorskip(
    'launch_testing', reason='launch_testing (ROS 2 Jazzy) is not installed here')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from launch.actions import ExecuteProcess  # noqa: E402

from graph_harness import (LAYOUTS, PLAY_DELAY_S, RATE, SAMPLES, Collector,  # noqa: E402
                           assert_matches_replay, bag_path, launch_graph, make_keystore,
                           security_env, wait_for_outputs)
from ergoskel_common import contract as C  # noqa: E402
from ergoskel_common import security as S  # noqa: E402
from ergoskel_runtime import topics as T  # noqa: E402

TOPICS = T.OUTPUT_TOPICS + (T.TF,)
OUTSIDER = str(Path(__file__).with_name('outsider.py'))
# Seven secured processes, four outsiders, the player and the observer are fourteen
# processes on the two cores measured: at RATE the seven fell behind and the watchdog
# tripped once in a colcon test run, so they get half of it.
RATES = {'composed': RATE, 'split': RATE, 'processes': RATE / 2}


def outsider_s(layout: str) -> float:
    """They try from start-up until after the bag has played."""
    return PLAY_DELAY_S + SAMPLES / 1000.0 / RATES[layout] + 15.0
STRANGER = '/ergoskel/stranger'


@functools.lru_cache(maxsize=None)
def keystores() -> tuple[str, str]:
    """(the graph's keystore with a stranger enclave, a rogue keystore): made once."""
    from sros2.keystore import create_enclave, create_permission

    root = Path(tempfile.mkdtemp(prefix='ergoskel_keys_'))
    ours, rogue = make_keystore(root / 'ours'), make_keystore(root / 'rogue')
    # Certificates from our CA; permissions only for what any node has.
    policy = root / 'stranger.xml'
    policy.write_text(S.policy_of({STRANGER: (S.Profile(
        'ergoskel_operator', publishes=(C.ROSOUT, C.PARAMETER_EVENTS),
        subscribes=(C.PARAMETER_EVENTS,), serves=('~/*',)),)}))
    create_enclave(Path(ours), STRANGER)
    create_permission(Path(ours), STRANGER, policy)
    return ours, rogue


def outsiders(report_dir: Path) -> dict:
    """name -> (environment, node name, report file) of each outsider."""
    ours, rogue = keystores()
    who = {'none': (security_env(None), 'ergoskel_operator'),
           'stranger': (security_env(ours, STRANGER), 'ergoskel_operator'),
           'rogue graph': (security_env(rogue, '/ergoskel/graph'), 'safety'),
           'rogue operator': (security_env(rogue, '/ergoskel/operator'), 'ergoskel_operator')}
    return {name: (env, node, report_dir / f'{name.replace(" ", "_")}.json')
            for name, (env, node) in who.items()}


@pytest.mark.launch_test
@launch_testing.parametrize('layout', LAYOUTS)
def generate_test_description(layout):
    report_dir = Path(tempfile.mkdtemp(prefix=f'ergoskel_outsiders_{layout}_'))
    attacks = [ExecuteProcess(cmd=[sys.executable, OUTSIDER, 'attack', str(report),
                                   str(outsider_s(layout)), node],
                              additional_env=env, output='screen', name=f'outsider {name}')
               for name, (env, node, report) in outsiders(report_dir).items()]
    return launch_graph(bag_path(), layout=layout, keystore=keystores()[0],
                        beside=attacks, rate=RATES[layout]), {'report_dir': report_dir,
                                                              'rate': RATES[layout]}


class TestOutsidersAreRefused(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.c = Collector(TOPICS, keystore=keystores()[0])
        cls.diag = []
        cls.c.node.create_subscription(DiagnosticArray, C.DIAGNOSTICS, cls.diag.append, 100)

    @classmethod
    def tearDownClass(cls):
        cls.c.close()

    def statuses(self):
        return [s for m in self.diag for s in m.status]

    def test_outsiders_change_nothing_and_the_operator_is_heard(self, report_dir, rate):
        c = self.c
        done, counts = wait_for_outputs(c, TOPICS, rate)
        self.assertTrue(done, f'not every output arrived, secured: {counts}')
        assert_matches_replay(c, TOPICS)
        self.assertTrue(self.statuses(), 'the observer heard no /diagnostics')
        for s in self.statuses():  # a clean run: armed throughout
            self.assertEqual((s.level, s.message), (DiagnosticStatus.OK, 'armed'))

        reports = {}
        for name, (_, _, path) in outsiders(report_dir).items():
            end = time.monotonic() + 60.0
            while not path.exists() and time.monotonic() < end:
                c.executor.spin_once(timeout_sec=0.2)
            self.assertTrue(path.exists(), f'outsider {name} wrote no report')
            reports[name] = json.loads(path.read_text())
        for name, r in reports.items():
            self.assertEqual(r['heard'], 0, f'{name} heard the motor command')
            self.assertFalse(r['rearm_seen'], f'{name} found /safety/rearm')
            self.assertEqual(r['answers'], [], name)
            self.assertEqual(set(r['matched'].values()) - {0}, set(),
                             f'{name} matched graph subscribers: {r["matched"]}')
        # Each refused where the policy says: the stranger by its own permissions, at
        # creation; the rogues (whose own permissions grant it all) only by the graph.
        self.assertEqual(len(reports['stranger']['refused']), 5, reports['stranger'])
        self.assertEqual(reports['none']['refused'], [])
        self.assertIn(C.SAFETY_COMMAND, reports['rogue graph']['matched'])
        self.assertIn(C.ESTOP, reports['rogue operator']['matched'])

        # The keystore's operator: its e-stop is obeyed and its re-arm answered.
        report = Path(report_dir) / 'operator.json'
        env = {**os.environ, **security_env(keystores()[0], S.enclave('operator'))}
        operator = subprocess.Popen([sys.executable, OUTSIDER, 'operator', str(report), '60',
                                     'ergoskel_operator'], env=env)
        stopped = c.spin_until(lambda: any('emergency stop' in s.message
                                           for s in self.statuses()), timeout_s=60.0)
        operator.wait(timeout=70)
        self.assertTrue(stopped, 'the operator\'s e-stop was not obeyed')
        answers = json.loads(report.read_text())['answers']
        self.assertEqual(len(answers), 1, 'the operator\'s re-arm was not answered')
