"""Parameter files read as rcl_yaml_param_parser and rclpy read them.

The scalar typing is checked against the C library's own strtoll/strtod
(through ctypes, where the C library is glibc, as on every ROS 2 Linux
machine), following rcl's parse.c step by step; the file structure and the
type refusals against hand-worked cases from parse.c and rclpy.
"""

import ctypes
import ctypes.util
import dataclasses
import math
import random

import pytest

from ergoskel_common.param_file import load_nodes, load_yaml, matches, scalar, type_error
from ergoskel_common.params import ParamError, param, read_text


def _libc():
    name = ctypes.util.find_library('c')
    if name is None:
        return None
    libc = ctypes.CDLL(name, use_errno=True)
    try:
        libc.gnu_get_libc_version  # glibc: the C library rcl runs on in ROS 2 Linux
    except AttributeError:
        return None
    libc.strtoll.restype = ctypes.c_longlong
    libc.strtoll.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p), ctypes.c_int]
    libc.strtod.restype = ctypes.c_double
    libc.strtod.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p)]
    return libc


LIBC = _libc()


def rcl_get_value(text: str):
    """parse.c's get_value for an untagged plain scalar, with the real strtoll and strtod."""
    if text in 'Y y yes Yes YES true True TRUE on On ON'.split():
        return True
    if text in 'N n no No NO false False FALSE off Off OFF'.split():
        return False
    raw = text.encode()
    buf = ctypes.create_string_buffer(raw)
    end = ctypes.c_char_p()
    ctypes.set_errno(0)
    ival = LIBC.strtoll(buf, ctypes.byref(end), 0)
    used = ctypes.cast(end, ctypes.c_void_p).value - ctypes.addressof(buf)
    if ctypes.get_errno() == 0 and raw and used > 0 and used == len(raw):
        return ival
    specials = '.nan .NaN .NAN .inf .Inf .INF +.inf +.Inf +.INF -.inf -.Inf -.INF'.split()
    ctypes.set_errno(0)
    if text in specials:
        start = next(i for i, c in enumerate(text) if c.isalpha())
        tail = ctypes.create_string_buffer(raw[start:])
        dval = LIBC.strtod(tail, ctypes.byref(end))
        dval = -dval if text[0] == '-' else dval
        used = len(raw)
    else:
        dval = LIBC.strtod(buf, ctypes.byref(end))
        used = ctypes.cast(end, ctypes.c_void_p).value - ctypes.addressof(buf)
    if ctypes.get_errno() == 0 and raw and used > 0 and used == len(raw):
        return dval
    return text


TRICKY = ['5e-3', '1e308', '1e309', '-1e309', '.inf', '-.inf', '+.INF', '.nan', '.NaN', '-.nan',
          'inf', '-Infinity', 'INF', 'nan', 'NaN', 'nan(7)', 'nan(', 'infinit', '80', '80.0',
          '+5', '-0', '010', '08', '0x1F', '0X', '0x', '-0x10', '0x1p-3', '0x1.8p1', '0x.8',
          '0x1p1024', '0x1p-1074', '0x1p-1075', '9223372036854775807', '9223372036854775808',
          '-9223372036854775808', '-9223372036854775809', '1.', '.5', '1.e5', '1e', '1e+',
          '1_000', '1,5', '1e-320', '4.9406564584124654e-324', '2.2250738585072011e-308',
          '2.2250738585072014e-308', '1e-400', '0e-999', '1e99999999999999', '0.1', '~', 'null',
          'yes', 'yES', 'On', 'y', 'n', 'O', '1 ', ' 1', '0b101', '0o17', '1:30', '12e3.5']


def _same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


@pytest.mark.skipif(LIBC is None, reason='no glibc here to compare strtoll/strtod with')
def test_scalars_are_typed_as_rcl_types_them_with_the_c_library():
    rng = random.Random(13)
    alphabet = '0123456789+-.eExXpPaAfFinINtyYs_ '
    generated = [''.join(rng.choice(alphabet) for _ in range(rng.randint(1, 8)))
                 for _ in range(3000)]
    generated += [f'{rng.choice("+-")}{rng.random():.{rng.randint(1, 20)}g}'
                  f'e{rng.randint(-330, 330)}' for _ in range(2000)]
    differ = [(t, scalar(t), rcl_get_value(t)) for t in TRICKY + generated
              if not _same(scalar(t), rcl_get_value(t))]
    assert differ == []


@pytest.mark.parametrize('text, style, tag, want', [
    ('5e-3', None, None, 0.005),          # PyYAML (YAML 1.1) reads this as a string
    ('1e308', None, None, 1e308),
    ('.inf', None, None, math.inf),
    ('-.inf', None, None, -math.inf),
    ('80', None, None, 80),               # an integer: a double parameter refuses it
    ('010', None, None, 8),               # strtoll base 0: octal
    ('08', None, None, 8.0),              # not octal, so strtod: a double
    ('1e309', None, None, '1e309'),       # strtod overflows (ERANGE): a string
    ('yes', None, None, True),
    ('off', None, None, False),
    ('null', None, None, 'null'),         # no null in rcl
    ('5', '"', None, '5'),                # quoted: a string
    ('true', "'", None, 'true'),
    ('5', None, 'tag:yaml.org,2002:str', '5'),
    ('5', None, 'tag:yaml.org,2002:float', 5),   # other tags are ignored
    ('5\n', '|', None, '5\n'),            # a literal block keeps its newline: a string
])
def test_hand_worked_scalars(text, style, tag, want):
    assert _same(scalar(text, style, tag), want)


def _file(tmp_path, text, name='p.yaml'):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_nodes_namespaces_and_dotted_names(tmp_path):
    f = _file(tmp_path, '/pid:\n  ros__parameters:\n    kp: 0.2\n    filter: {tau_s: 5e-3}\n'
                        'lab:\n  exo:\n    ros__parameters:\n      x: [1, 2]\n'
                        '/**:\n  ros__parameters:\n    flag: y\n'
                        'motor:\n  ros__parameters: {}\n')
    assert load_yaml(f) == {'/pid': {'kp': 0.2, 'filter.tau_s': 0.005},
                            '/lab/exo': {'x': [1, 2]}, '/**': {'flag': True}, '/motor': {}}


def test_later_values_and_documents_win_as_in_rcl(tmp_path):
    f = _file(tmp_path, 'pid:\n  ros__parameters:\n    kp: 0.2\n    kp: 0.3\n---\n'
                        'pid:\n  ros__parameters:\n    ki: 10.0\n')
    assert load_yaml(f) == {'/pid': {'kp': 0.3, 'ki': 10.0}}


@pytest.mark.parametrize('text, words', [
    ('pid: [1, 2', 'not valid YAML at line 1'),
    ('- 1\n- 2\n', 'line 1: expected a mapping of node names'),
    ('pid:\n  kp: 1\n', "line 2: a value before ros__parameters (under 'kp')"),
    ('ros__parameters:\n  kp: 1.0\n', 'no node name before ros__parameters'),
    ('pid:\n  ros__parameters:\n    kp:\n', 'line 3: no value'),
    ('pid:\n  ros__parameters:\n    w: [1.0, 2]\n', 'a list must hold values of one type'),
    ('pid:\n  ros__parameters:\n    w: []\n', 'empty list'),
    ('pid:\n  ros__parameters:\n    w: [[1.0]]\n', 'only plain values'),
    ('pid:\n  ros__parameters:\n    a: &g 1.0\n    b: *g\n', 'aliases are not supported'),
    ('9pid:\n  ros__parameters:\n    kp: 1.0\n', "invalid node name '9pid'"),
    ('a//pid:\n  ros__parameters:\n    kp: 1.0\n', 'repeated forward slash'),
])
def test_files_rcl_refuses_are_refused_with_file_and_line(tmp_path, text, words):
    f = _file(tmp_path, text, 'bad.yaml')
    with pytest.raises(ParamError) as err:
        load_yaml(f)
    assert str(err.value).startswith(f'{f}: ') and words in str(err.value)


def test_wildcards_match_as_in_rclpy():
    assert matches('/**', '/pid') and matches('/*', '/pid') and matches('/pid', '/pid')
    assert matches('/**/pid', '/pid') and matches('/*/pid', '/ns/pid')
    assert not matches('/*/pid', '/pid') and not matches('/cop', '/pid')


@dataclasses.dataclass(frozen=True)
class Gains:
    kp: float = param(0.1, unit='A/(N.m)', doc='gain', low=0.0, high=10.0)
    n: int = param(2, unit='1', doc='count', low=0, high=10)
    w: tuple = param((1.0, 2.0), unit='1', doc='weights', low=0.0, high=10.0)
    period_s: float = param(0.001, unit='s', doc='period', low=1e-5, high=0.1)


@dataclasses.dataclass(frozen=True)
class Motor:
    period_s: float = param(0.001, unit='s', doc='period', low=1e-5, high=0.1)


NODES = {'pid': Gains, 'motor': Motor}


@pytest.mark.parametrize('value, shown, kind', [
    ('80', '80', 'INTEGER'), ('"0.2"', '0.2', 'STRING'), ('true', 'True', 'BOOL'),
    ('1e309', '1e309', 'STRING'),
])
def test_a_value_of_another_type_is_refused_in_rclpys_words(tmp_path, value, shown, kind):
    f = _file(tmp_path, f'pid:\n  ros__parameters:\n    kp: {value}\n')
    with pytest.raises(ParamError) as err:
        load_nodes(f, NODES)
    assert str(err.value) == (f"{f}: line 3: /pid: Trying to set parameter 'kp' to '{shown}' of "
                              f"type '{kind}', expecting type 'DOUBLE': kp")


def test_integer_lists_and_float_counts_are_refused_too(tmp_path):
    f = _file(tmp_path, 'pid:\n  ros__parameters:\n    w: [1, 2]\n')
    with pytest.raises(ParamError, match=r"to '\[1, 2\]' of type 'INTEGER_ARRAY', expecting "
                                         r"type 'DOUBLE_ARRAY': w"):
        load_nodes(f, NODES)
    f = _file(tmp_path, 'pid:\n  ros__parameters:\n    n: 2.0\n')
    with pytest.raises(ParamError, match="of type 'DOUBLE', expecting type 'INTEGER'"):
        load_nodes(f, NODES)
    assert type_error('x', [True], 'DOUBLE') == ("Trying to set parameter 'x' to '[True]' of type "
                                                 "'BOOL_ARRAY', expecting type 'DOUBLE': x")


def test_exponents_infinities_and_wildcards_reach_the_nodes(tmp_path):
    f = _file(tmp_path, '/**:\n  ros__parameters:\n    period_s: 2e-3\n'
                        'pid:\n  ros__parameters:\n    kp: 5e-1\n    w: [0x1p-1, 3.]\n'
                        '    n: 010\n')
    configs, given = load_nodes(f, NODES)
    assert configs == {'pid': Gains(kp=0.5, n=8, w=(0.5, 3.0), period_s=0.002),
                       'motor': Motor(period_s=0.002)}
    assert given == {'pid.period_s', 'motor.period_s', 'pid.kp', 'pid.w', 'pid.n'}


def test_a_later_wildcard_overrides_an_earlier_node_entry(tmp_path):
    f = _file(tmp_path, 'pid:\n  ros__parameters:\n    period_s: 0.002\n'
                        '/**:\n  ros__parameters:\n    period_s: 0.004\n')
    assert load_nodes(f, NODES)[0]['pid'].period_s == 0.004


def test_pid_and_slash_pid_are_two_entries_in_file_order_as_in_rcl(tmp_path):
    f = _file(tmp_path, '/pid:\n  ros__parameters:\n    kp: 1.0\n'
                        '/**:\n  ros__parameters:\n    kp: 2.0\n'
                        'pid:\n  ros__parameters:\n    kp: 3.0\n')
    assert load_nodes(f, NODES)[0]['pid'].kp == 3.0


@pytest.mark.parametrize('text, words', [
    ('cop:\n  ros__parameters:\n    kp: 1.0\n',
     'no node is called /cop; the nodes are /pid, /motor'),
    ('pid:\n  ros__parameters:\n    kpp: 1.0\n', "line 3: /pid has no parameter 'kpp'; its "
                                                 'parameters: kp, n, w, period_s'),
    ('/**:\n  ros__parameters:\n    kpp: 1.0\n', "/** has no parameter 'kpp'"),
    ('pid:\n  ros__parameters:\n    kp: .inf\n', '/pid: kp: must be finite, got inf'),
    ('pid:\n  ros__parameters:\n    kp: 1e308\n', '/pid: kp: 1e+308 is above its maximum 10.0'),
    ('', 'sets no parameters'),
    ('# only a comment\n', 'sets no parameters'),
])
def test_what_ros_would_ignore_or_the_stage_refuses_is_refused(tmp_path, text, words):
    f = _file(tmp_path, text)
    with pytest.raises(ParamError) as err:
        load_nodes(f, NODES)
    assert str(err.value).startswith(f'{f}: ') and words in str(err.value)


@pytest.mark.parametrize('data, words', [
    (b'pid:\n  ros__parameters:\n    kp: \xff\n', 'byte 0xff at offset 32: not UTF-8'),
    (b'\x89PNG\r\n\x1a\n', 'byte 0x89 at offset 0: not UTF-8'),
    (b'pid: 1\x00\n', 'byte 0x00 at offset 6'),
    (b'\xef\xbb\xbfpid: \x07', 'byte 0x07 at offset 8'),
])
def test_a_binary_file_is_named_with_the_byte_and_its_offset(tmp_path, data, words):
    f = tmp_path / 'bin.yaml'
    f.write_bytes(data)
    with pytest.raises(ParamError) as err:
        load_nodes(f, NODES)
    assert str(err.value) == f'{f}: parameter file is not a text file ({words})'


def test_utf16_and_utf8_with_a_byte_order_mark_are_read_as_libyaml_reads_them(tmp_path):
    text = 'pid:\n  ros__parameters:\n    kp: 0.5\n'
    for data in (text.encode('utf-16'), b'\xef\xbb\xbf' + text.encode()):
        f = tmp_path / 'p.yaml'
        f.write_bytes(data)
        assert read_text(f, 'parameter file', ParamError) == text
        assert load_nodes(f, NODES)[0]['pid'].kp == 0.5


def test_missing_file(tmp_path):
    with pytest.raises(ParamError, match='none.yaml: no such parameter file'):
        load_yaml(tmp_path / 'none.yaml')
