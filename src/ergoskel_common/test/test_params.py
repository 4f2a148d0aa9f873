import dataclasses

import pytest

from ergoskel_common.params import ParamError, build, infos, param


@dataclasses.dataclass(frozen=True)
class Demo:
    gain: float = param(1.0, unit='A/(N.m)', doc='a gain', low=0.0, high=5.0)
    limits: tuple = param((1.0, 2.0), unit='A', doc='two limits', low=0.0, high=10.0)
    count: int = param(4, unit='1', doc='a count', low=1, high=8, read_only=True)
    lo: float = param(0.1, unit='rad', doc='lower edge')
    hi: float = param(0.2, unit='rad', doc='upper edge')

    def check(self):
        return 'hi must exceed lo' if self.hi <= self.lo else None


def test_defaults_and_metadata():
    cfg = build(Demo)
    assert cfg == Demo()
    gain = infos(Demo)[0]
    assert (gain.name, gain.low, gain.high) == ('gain', 0.0, 5.0)
    assert gain.description == 'a gain [A/(N.m)]'
    assert infos(Demo)[2].read_only


def test_update_keeps_other_values_and_converts_ints():
    cfg = build(Demo, {'gain': 2})
    assert cfg.gain == 2.0 and isinstance(cfg.gain, float)
    assert build(Demo, {'hi': 0.5}, base=cfg).gain == 2.0


@pytest.mark.parametrize('values, words', [
    ({'gain': 5.5}, 'gain: 5.5 is above its maximum 5.0'),
    ({'gain': -1}, 'below its minimum'),
    ({'gain': float('nan')}, 'must be finite'),
    ({'gain': 'fast'}, 'expected a number'),
    ({'gain': True}, 'expected a number'),
    ({'limits': [1.0]}, 'expected 2 numbers'),
    ({'limits': [1.0, 11.0]}, 'above its maximum'),
    ({'count': 2.5}, 'expected an integer'),
    ({'speed': 1.0}, 'unknown parameter(s) speed'),
    ({'hi': 0.05}, 'hi must exceed lo'),
])
def test_refused_values_name_the_parameter(values, words):
    with pytest.raises(ParamError) as err:
        build(Demo, values)
    assert words in str(err.value)


def test_a_binary_yaml_file_is_named_not_a_codec_error(tmp_path):
    from ergoskel_common.params import read_yaml
    f = tmp_path / 'labels.yaml'
    f.write_bytes(b'markers:\n  RSHO: \xc3\x28\n')
    with pytest.raises(ValueError) as err:
        read_yaml(f, 'label map', ValueError)
    assert str(err.value) == (f'{f}: label map is not a text file (byte 0xc3 at offset 17: '
                              'not UTF-8)')
