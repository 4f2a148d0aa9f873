"""Damaged parameter files through ``ergoskel replay --params``: refused in one line, or equal.

A seeded, bounded campaign: bytes flipped, overwritten and cut, values of the
wrong type or out of range, unknown names, binary garbage. Each case either
ends in exit 2 with one error line naming the file and nothing written, or
its output is byte for byte the output of a clean run whose parameter file
holds the values the damaged one was read as.
"""

import contextlib
import io
import random
from pathlib import Path

import pytest

from ergoskel_cli.cli import main
from ergoskel_runtime.config import params_yaml
from ergoskel_runtime.graph import GraphParams
from ergoskel_trials.synth import LiftSpec, write_trial

RATE_HZ = 500.0
BASE = """# fuzz base
pid:
  ros__parameters:
    kp: 0.1
    ki: 80.0
    sample_period_s: 0.002
required_torque:
  ros__parameters:
    assist_percent: 100.0
    load_mass_kg: 1e1
/**:
  ros__parameters:
    loop_max_wait_samples: 2
""".encode()


def _cases(rng: random.Random) -> list[tuple[str, bytes]]:
    cases = []
    for k in range(24):
        raw = bytearray(BASE)
        raw[rng.randrange(len(raw))] ^= 1 << rng.randrange(8)
        cases.append((f'flip{k}', bytes(raw)))
    for k in range(24):
        raw = bytearray(BASE)
        raw[rng.randrange(len(raw))] = rng.randrange(256)
        cases.append((f'overwrite{k}', bytes(raw)))
    for k in range(10):
        cases.append((f'truncate{k}', BASE[:rng.randrange(1, len(BASE))]))
    for old, new in [('0.1', '1'), ('80.0', '80'), ('80.0', '"80.0"'), ('0.1', 'true'),
                     ('0.1', '[0.1]'), ('samples: 2', 'samples: 2.0'), ('0.1', '~'),
                     ('1e1', '1e999')]:
        cases.append((f'type {new}', BASE.replace(old.encode(), new.encode(), 1)))
    for old, new in [('0.1', '-0.1'), ('0.1', '10.5'), ('80.0', '.inf'), ('80.0', '.nan'),
                     ('100.0', '150.0'), ('0.002', '0.001'), ('samples: 2', 'samples: -1')]:
        cases.append((f'range {new}', BASE.replace(old.encode(), new.encode(), 1)))
    for old, new in [('kp:', 'kpp:'), ('pid:', 'pidd:'), ('/**:', '/ns/*:'),
                     ('ros__parameters:\n    kp', 'ros_parameters:\n    kp')]:
        cases.append((f'unknown {new}', BASE.replace(old.encode(), new.encode(), 1)))
    # The same values spelt otherwise (a clean run's output), and one value changed.
    cases.append(('respelt', BASE.replace(b'kp: 0.1', b'"kp": 1e-1').replace(b'80.0', b'0x1.4p6')
                  .replace(b'100.0', b'+100.').replace(b'samples: 2', b'samples: 0x2')))
    cases.append(('changed', BASE.replace(b'kp: 0.1', b'kp: 0.25')))
    cases += [('garbage', bytes(rng.randrange(256) for _ in range(300))),
              ('png', b'\x89PNG\r\n\x1a\n' + bytes(40)),
              ('nul', BASE.replace(b'0.1', b'0\x001', 1)),
              ('utf16-no-bom', BASE.decode().encode('utf-16-le')),
              ('deep', b'pid:\n  ros__parameters:\n    kp: ' + b'[' * 5000 + b'\n'),
              ('empty', b'')]
    return cases


def _run(args) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        rc = main(args)
    return rc, err.getvalue()


def _files(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob('*'))
            if p.is_file()}


def test_damaged_parameter_files_are_refused_in_one_line_or_read_as_written(tmp_path):
    bag = tmp_path / 'trial'
    write_trial(bag, LiftSpec(lift_duration_s=0.3, rate_hz=RATE_HZ))
    clean = {}  # parameter values -> the files a clean run with them writes

    def clean_run(values: GraphParams) -> dict:
        if values not in clean:
            f = tmp_path / f'clean{len(clean)}.yaml'
            f.write_text(params_yaml(values.with_sample_period(1.0 / RATE_HZ), 'clean'))
            out = tmp_path / f'clean{len(clean)}'
            assert _run(['replay', str(bag), '-o', str(out), '-q', '--params', str(f)])[0] == 0
            clean[values] = _files(out)
        return clean[values]

    refused, equal = [], []
    for k, (name, data) in enumerate(_cases(random.Random(13))):
        f = tmp_path / f'case{k}.yaml'
        f.write_bytes(data)
        out = tmp_path / f'out{k}'
        rc, err = _run(['replay', str(bag), '-o', str(out), '-q', '--params', str(f)])
        lines = [x for x in err.splitlines() if x.strip()]
        if rc == 2:
            assert len(lines) == 1 and lines[0].startswith(f'ergoskel: error: {f}: '), (name, err)
            assert not out.exists() and not list(tmp_path.glob(f'.out{k}*')), name
            refused.append(name)
            continue
        assert rc == 0 and not lines, (name, rc, err)
        assert _files(out) == clean_run(GraphParams.from_yaml(f)), name
        equal.append(name)
    # The campaign reaches both outcomes, and a changed value changes the output.
    assert len(refused) >= 70 and {'respelt', 'changed'} <= set(equal), (refused, equal)
    assert len({files[Path('summary.json')] for files in clean.values()}) == len(clean) == 2
