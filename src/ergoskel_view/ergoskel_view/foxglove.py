"""The Foxglove layout that opens a replay's output bag (docs/foxglove/ergoskel.json).

A 3D panel with the URDF (from /robot_description), the frames (/tf, /tf_static)
and the markers; plots of the hip torques, the motor current and the load. The
topics and message paths are the contract's, so the layout and the bag cannot
drift apart (a test checks each path against a replay's bag).

    python -m ergoskel_view.foxglove > docs/foxglove/ergoskel.json
"""

from __future__ import annotations

import json

from ergoskel_common import contract as C

THREE_D = '3D!ergoskel'
PLOTS = {
    'Plot!torque': ('hip torque, one side [N.m]', (
        (C.REQUIRED_TORQUE + '.wrench.torque.x', 'required tau_1', '#d62728'),
        (C.SPRING_TORQUE + '.wrench.torque.x', 'spring tau_2', '#2ca02c'),
        (C.TORQUE_COMMAND + '.wrench.torque.x', 'motor command tau*', '#9467bd'),
        (C.MOTOR_JOINT + '.effort[0]', 'motor delivered', '#1f77b4'))),
    'Plot!current': ('motor current [A]', (
        (C.CURRENT_COMMAND + '.vector.x', 'PID command', '#ff7f0e'),
        (C.SAFETY_COMMAND + '.vector.x', 'let through by the supervisor', '#8c564b'),
        (C.MOTOR_ELECTRICAL + '.vector.x', 'armature', '#1f77b4'))),
    'Plot!load': ('load: mass [kg], state (0 none, 1 lifting, 2 holding)', (
        (C.LOAD + '.vector.x', 'estimated mass', '#8c564b'),
        (C.LOAD + '.vector.y', 'state', '#7f7f7f'))),
}


def _plot(title: str, series) -> dict:
    return {'title': title, 'paths': [
        {'value': path, 'enabled': True, 'timestampMethod': 'headerStamp', 'label': label,
         'color': colour} for path, label, colour in series],
        'showLegend': True, 'legendDisplay': 'floating', 'showXAxisLabels': True,
        'showYAxisLabels': True, 'isSynced': True, 'xAxisVal': 'timestamp'}


def layout() -> dict:
    """The layout as Foxglove imports it (Layouts, Import from file)."""
    three_d = {
        'followTf': C.WORLD_FRAME, 'followMode': 'follow-pose',
        'scene': {'transforms': {'showLabel': False, 'axisScale': 0.1}},
        'cameraState': {'perspective': True, 'distance': 3.2, 'phi': 70, 'thetaOffset': 60,
                        'targetOffset': [0.1, 0, 0.9], 'target': [0, 0, 0],
                        'targetOrientation': [0, 0, 0, 1], 'fovy': 45, 'near': 0.01,
                        'far': 100},
        'transforms': {},
        'topics': {C.VIEW_MARKERS: {'visible': True}},
        'layers': {
            'grid': {'layerId': 'foxglove.Grid', 'instanceId': 'grid', 'label': 'ground',
                     'visible': True, 'frameLocked': True, 'frameId': C.WORLD_FRAME,
                     'size': 4, 'divisions': 16, 'lineWidth': 1, 'color': '#248eff80',
                     'position': [0, 0, 0], 'rotation': [0, 0, 0], 'order': 1},
            'wearer': {'layerId': 'foxglove.Urdf', 'instanceId': 'wearer', 'label': 'wearer',
                       'visible': True, 'frameLocked': True, 'sourceType': 'topic',
                       'topic': C.ROBOT_DESCRIPTION, 'url': '', 'filePath': '',
                       'parameter': '', 'framePrefix': '', 'displayMode': 'visual',
                       'fallbackColor': '#d9b89e', 'order': 2},
        },
    }
    config = {THREE_D: three_d, **{k: _plot(title, series)
                                   for k, (title, series) in PLOTS.items()}}
    plots = list(PLOTS)
    return {
        'configById': config, 'globalVariables': {}, 'userNodes': {},
        'playbackConfig': {'speed': 1},
        'layout': {'first': THREE_D, 'direction': 'row', 'splitPercentage': 55,
                   'second': {'first': plots[0], 'direction': 'column',
                              'splitPercentage': 40,
                              'second': {'first': plots[1], 'second': plots[2],
                                         'direction': 'column'}}},
    }


def plot_paths() -> list[str]:
    """Every message path the layout's plots read."""
    return [path for _, series in PLOTS.values() for path, _, _ in series]


def main() -> None:
    print(json.dumps(layout(), indent=2))


if __name__ == '__main__':
    main()
