"""A keystore whose permissions do not grant the graph its own topics stops the process at
start with one line naming the enclave and the topic, in each layout of `ros2 launch ...
secure:=true`; it does not run half-connected."""

import os
import signal
import subprocess
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytest.importorskip('sros2', reason='sros2 (ROS 2 Jazzy) is not installed here')

from graph_harness import LAYOUTS, make_keystore, params_file_for_tests  # noqa: E402
from ergoskel_common import contract as C  # noqa: E402
from ergoskel_common import security as S  # noqa: E402

SUPERVISOR = {'composed': 'graph', 'split': 'loop', 'processes': 'safety'}


def without(enclave_path: str, node: str, topic: str) -> str:
    """The graph's policy with ``node`` of ``enclave_path`` not let publish ``topic``."""
    tree = ET.fromstring(S.policy_xml())
    for e in tree.iter('enclave'):
        if e.get('path') == enclave_path:
            for profile in e.iter('profile'):
                if profile.get('node') == node:
                    for block in profile.findall("topics[@publish='ALLOW']"):
                        for t in [t for t in block if t.text == topic]:
                            block.remove(t)
    return ET.tostring(tree, 'unicode')


@pytest.mark.parametrize('layout', LAYOUTS)
def test_a_keystore_without_the_graphs_topic_stops_it_with_one_line(tmp_path, layout):
    from sros2.keystore import create_permission

    keystore = make_keystore(tmp_path / 'keys')
    path = S.enclave(SUPERVISOR[layout])
    policy = tmp_path / 'policy.xml'
    policy.write_text(without(path, 'safety', C.SAFETY_COMMAND))
    create_permission(Path(keystore), path, policy)
    launch = subprocess.Popen(
        ['ros2', 'launch', 'ergoskel_bringup', 'ergoskel.launch.py', 'secure:=true',
         f'keystore:={keystore}', f'layout:={layout}',
         f'params_file:={params_file_for_tests()}'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines, end = [], time.monotonic() + 60.0
    try:
        os.set_blocking(launch.stdout.fileno(), False)
        while time.monotonic() < end and not any('process has died' in ln for ln in lines):
            lines += launch.stdout.readlines()
            time.sleep(0.2)
        time.sleep(2.0)  # what the others print as they come up
        lines += launch.stdout.readlines()
    finally:
        os.killpg(launch.pid, signal.SIGINT)
        launch.communicate(timeout=30)
    # what it printed before the Ctrl-C, which ends the others
    said = [ln for ln in lines if 'ergoskel: security:' in ln]
    assert len(said) == 1, ''.join(lines[-60:])
    assert f'enclave {path} (ROS_SECURITY_KEYSTORE={keystore}) may not publish ' \
           f'{C.SAFETY_COMMAND}:' in said[0]
    died = [ln for ln in lines if 'process has died' in ln]
    assert len(died) == 1 and 'exit code 1' in died[0], ''.join(died)
    assert 'Traceback' not in ''.join(lines)
