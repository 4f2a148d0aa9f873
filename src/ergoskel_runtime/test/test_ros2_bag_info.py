"""`ros2 bag info` (rosbag2's own reader of the metadata and the MCAP file) lists every
topic of a replay's bag, the view's among them, with its type and count."""

import re
import shutil
import subprocess

import pytest

pytest.importorskip('rosbag2_py', reason='rosbag2 (ROS 2 Jazzy) is not installed here')

from ergoskel_runtime import topics as T  # noqa: E402
from ergoskel_runtime.replay import replay  # noqa: E402


def test_ros2_bag_info_lists_the_view_topics(tmp_path, stoop_bag):
    if shutil.which('ros2') is None:
        pytest.skip('the ros2 command is not on PATH (source a ROS 2 Jazzy setup)')
    summary = replay(stoop_bag, tmp_path / 'out')
    text = subprocess.run(['ros2', 'bag', 'info', str(tmp_path / 'out' / 'bag')], check=True,
                          capture_output=True, text=True, timeout=120).stdout
    listed = {m['topic']: (m['type'], int(m['count'])) for m in re.finditer(
        r'Topic: (?P<topic>\S+) \| Type: (?P<type>\S+) \| Count: (?P<count>\d+)', text)}
    assert listed[T.TF.name] == (T.TF_MESSAGE, 390)
    assert listed[T.VIEW_MARKERS.name] == (T.MARKER_ARRAY, 390)
    assert listed[T.TF_STATIC_TOPIC] == (T.TF_MESSAGE, 1)
    assert listed[T.ROBOT_DESCRIPTION_TOPIC] == (T.STRING, 1)
    assert sum(n for _, n in listed.values()) == summary['messages_written']
