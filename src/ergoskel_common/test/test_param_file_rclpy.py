"""The same parameter files through the real rclpy (and so the real rcl_yaml_param_parser).

Every scalar spelling is typed by rcl itself (a node that declares its
parameters from the file's overrides), and every file is loaded by nodes that
declare the stage parameters with StageParameters: a file this reader accepts,
the nodes accept with the same values; a file it refuses, they refuse, in the
same words for a wrong type; except where ROS ignores what this reader
refuses (a node entry nothing matches, an undeclared name, no parameters).
"""

import dataclasses
import importlib.util
import math
import random
from pathlib import Path

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: the comparison needs the real '
                    'rclpy and rcl_yaml_param_parser')

from rclpy.exceptions import InvalidParameterTypeException  # noqa: E402

from ergoskel_common.param_file import load_nodes, scalar  # noqa: E402
from ergoskel_common.params import ParamError, param  # noqa: E402
from ergoskel_common.ros_params import StageParameters  # noqa: E402


@dataclasses.dataclass(frozen=True)
class Gains:
    kp: float = param(0.1, unit='A/(N.m)', doc='gain', low=0.0, high=10.0)
    kd: float = param(0.0, unit='A.s/(N.m)', doc='gain', low=0.0, high=1.0)
    n: int = param(2, unit='1', doc='count', low=0, high=1000)
    w: tuple = param((1.0, 2.0), unit='1', doc='weights', low=0.0, high=10.0)
    period_s: float = param(0.001, unit='s', doc='period', low=1e-5, high=0.1)


@dataclasses.dataclass(frozen=True)
class Motor:
    period_s: float = param(0.001, unit='s', doc='period', low=1e-5, high=0.1)


NODES = {'pid': Gains, 'motor': Motor}


@pytest.fixture
def ros_with(tmp_path):
    """rclpy initialised with ``--params-file`` of the given text; shut down afterwards."""
    started = []

    def start(text: str):
        f = tmp_path / f'p{len(started)}.yaml'
        f.write_text(text)
        rclpy.init(args=['--ros-args', '--params-file', str(f)])
        started.append(f)
        return f
    yield start
    if started and rclpy.ok():
        rclpy.shutdown()


def _spellings() -> list[str]:
    spec = importlib.util.spec_from_file_location('spellings', Path(__file__).with_name(
        'test_param_file.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rng = random.Random(7)
    alphabet = '0123456789+-.eExXpPinfINFaty'
    out = module.TRICKY + [''.join(rng.choice(alphabet) for _ in range(rng.randint(1, 7)))
                    for _ in range(400)]
    # Only spellings that stay one plain scalar in a mapping value (no YAML indicators).
    return [t for t in dict.fromkeys(out) if t and t.strip() == t and ': ' not in t
            and t[0] not in '-?:,[]{}#&*!|>\'"%@`' and ' #' not in t and not t.endswith(':')]


def test_rcl_types_every_spelling_as_scalar_does(ros_with):
    texts = _spellings()
    ros_with('typed:\n  ros__parameters:\n' + ''.join(f'    p{k}: {t}\n'
                                                      for k, t in enumerate(texts)))
    node = rclpy.create_node('typed', automatically_declare_parameters_from_overrides=True)
    differ = []
    for k, t in enumerate(texts):
        got = node.get_parameter(f'p{k}').value
        want = scalar(t)
        same = type(got) is type(want) and (got == want or (isinstance(got, float)
                                                            and math.isnan(got)
                                                            and math.isnan(want)))
        if not same:
            differ.append((t, want, got))
    node.destroy_node()
    assert differ == []


def _through_rclpy(ros_with, text):
    """Each node's config as StageParameters builds it from the file, or the exception."""
    try:
        ros_with(text)
    except Exception as exc:  # noqa: BLE001 - rcl refused the file
        return exc
    configs = {}
    for name, cls in NODES.items():
        node = rclpy.create_node(name)
        try:
            configs[name] = StageParameters(node, cls).config
        except Exception as exc:  # noqa: BLE001 - whatever rclpy refuses with is the result
            return exc
        finally:
            node.destroy_node()
    return configs


AGREE = [
    'pid:\n  ros__parameters:\n    kp: 5e-1\n    kd: 5e-3\n',
    'pid:\n  ros__parameters:\n    kp: 80\n',
    'pid:\n  ros__parameters:\n    kp: "0.2"\n',
    'pid:\n  ros__parameters:\n    kp: yes\n',
    'pid:\n  ros__parameters:\n    kp: 1e308\n',
    'pid:\n  ros__parameters:\n    kp: .inf\n',
    'pid:\n  ros__parameters:\n    kd: 1e-320\n',
    'pid:\n  ros__parameters:\n    kp: 0x1p-2\n    n: 010\n',
    'pid:\n  ros__parameters:\n    n: 08\n',
    'pid:\n  ros__parameters:\n    n: 0x10\n    w: [0.5, 3.]\n',
    'pid:\n  ros__parameters:\n    w: [1, 2]\n',
    'pid:\n  ros__parameters:\n    w: [1.0, 2]\n',
    'pid:\n  ros__parameters:\n    w: [1.0]\n',
    'pid:\n  ros__parameters:\n    a: &x 1.0\n    kp: *x\n',
    'pid:\n  ros__parameters:\n    kp:\n',
    '/**:\n  ros__parameters:\n    period_s: 2e-3\n',
    'pid:\n  ros__parameters:\n    period_s: 0.002\n'
    '/**:\n  ros__parameters:\n    period_s: 0.004\n',
    '/**:\n  ros__parameters:\n    period_s: 0.004\n'
    'pid:\n  ros__parameters:\n    period_s: 0.002\n',
    '/*:\n  ros__parameters:\n    kp: 0.3\n',
    '/pid:\n  ros__parameters:\n    kp: 1.0\n/**:\n  ros__parameters:\n    kp: 2.0\n'
    'pid:\n  ros__parameters:\n    kp: 3.0\n',
    'pid:\n  ros__parameters:\n    kp: 0.1\n---\npid:\n  ros__parameters:\n    kp: 0.7\n',
]
ROS_IGNORES = [
    'cop:\n  ros__parameters:\n    kp: 1.0\n',
    '/ns/pid:\n  ros__parameters:\n    kp: 1.0\n',
    'pid:\n  ros__parameters:\n    kpp: 1.0\n',
    '# nothing\n',
]


@pytest.mark.parametrize('text', AGREE)
def test_rclpy_and_this_reader_agree(ros_with, tmp_path, text):
    theirs = _through_rclpy(ros_with, text)
    f = tmp_path / 'ours.yaml'
    f.write_text(text)
    try:
        ours = load_nodes(f, NODES)[0]
    except ParamError as exc:
        assert isinstance(theirs, Exception), f'rclpy accepts what this reader refuses: {exc}'
        if isinstance(theirs, InvalidParameterTypeException):
            assert str(exc).endswith(str(theirs))
        return
    assert ours == theirs


@pytest.mark.parametrize('text', ROS_IGNORES)
def test_what_ros_ignores_is_refused_here(ros_with, tmp_path, text):
    assert _through_rclpy(ros_with, text) == {n: cls() for n, cls in NODES.items()}
    f = tmp_path / 'ours.yaml'
    f.write_text(text)
    with pytest.raises(ParamError):
        load_nodes(f, NODES)
