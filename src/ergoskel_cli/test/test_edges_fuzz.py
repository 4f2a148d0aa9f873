"""Fuzz-style: every edge of the command line refuses cleanly, or does exactly what it says.

Each case is one ``ergoskel`` command line with one bad input, in one of the classes
below. Seeded, so a failure reproduces; every case is judged, and a class's test fails
with the list of every case that broke a rule:

* refused: exit 2, and on stderr one line of at most 300 characters that names the input
  at fault; nothing is left where an output would go (the case folder holds what the case
  put there, no more), and the inputs are unchanged;
* accepted: only where a case says so, and then its output is checked (a filled gap is
  reported, and no number that is not finite reaches the bag);
* never: an exception out of ``main``, or a case running past :data:`TIMEOUT_S`.

``ERGOSKEL_EDGE_ROUNDS`` (default 1) sets how many random cases each randomised kind
adds, ``ERGOSKEL_EDGE_SEED`` (default 29) the seed. A campaign by hand:
``ERGOSKEL_EDGE_ROUNDS=8 pytest -s src/ergoskel_cli/test/test_edges_fuzz.py`` prints a
tally per class.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import math
import os
import shutil
import signal
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from ergoskel_cli.cli import main
from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import read_topics
from ergoskel_trials import synth
from ergoskel_trials.c3d_write import COP_X_M, DEVICE, write_c3d

ROUNDS = int(os.environ.get('ERGOSKEL_EDGE_ROUNDS', '1'))
SEED = int(os.environ.get('ERGOSKEL_EDGE_SEED', '29'))
LOG = os.environ.get('ERGOSKEL_EDGE_LOG')  # a file: every case's outcome, a line each
TIMEOUT_S = 60.0
MAX_CHARS = 300
REPO = Path(__file__).resolve().parents[3]
STOOP = REPO / 'bags' / 'stoop_10kg'
WEIGHT_SHIFT = REPO / 'bags' / 'weight_shift'
POINT_HZ = 100
ANALOG_HZ = 1000
STEP = ANALOG_HZ // POINT_HZ


@dataclasses.dataclass
class Case:
    """One command line: ``argv(folder)`` after ``setup(folder)`` has laid out its inputs."""

    name: str
    argv: Callable[[Path], list[str]]
    names: Callable[[Path], str | tuple]  # what a refusal names (a path, an option; or any of)
    setup: Callable[[Path], None] = lambda d: None
    accept: Callable[[Path, str], None] | None = None  # accepted: check the output


@dataclasses.dataclass
class Outcome:
    case: str
    how: str        # 'refused' | 'accepted' | 'broken'
    why: str = ''


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang()


def _digest(folder: Path) -> dict:
    """Every file under ``folder`` with its hash, every folder and link by name."""
    out = {}
    for p in sorted(folder.rglob('*')):
        rel = str(p.relative_to(folder))
        if p.is_symlink():
            out[rel] = 'link:' + os.readlink(p)
        elif p.is_file():
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[rel] = 'dir'
    return out


def run_case(case: Case, folder: Path) -> Outcome:
    folder.mkdir()
    case.setup(folder)
    argv = case.argv(folder)
    before = _digest(folder)
    err, out = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, TIMEOUT_S)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main(argv)
            except SystemExit as exc:  # argparse
                rc = exc.code
    except _Hang:
        return Outcome(case.name, 'broken', f'still running at {TIMEOUT_S:g} s')
    except Exception as exc:  # noqa: BLE001 - a traceback is what this test looks for
        return Outcome(case.name, 'broken', f'traceback: {type(exc).__name__}: {exc}'[:300])
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    lines = [x for x in err.getvalue().splitlines() if x.strip()]
    if rc == 0:
        if case.accept is None:
            return Outcome(case.name, 'broken', 'accepted a bad input')
        try:
            case.accept(folder, out.getvalue())
        except AssertionError as exc:
            return Outcome(case.name, 'broken', f'accepted, and wrong: {exc}'[:300])
        return Outcome(case.name, 'accepted')
    if rc != 2:
        return Outcome(case.name, 'broken', f'exit {rc}')
    if len(lines) != 1:
        return Outcome(case.name, 'broken', f'{len(lines)} lines on stderr: {lines[:3]}')
    line, named = lines[0], case.names(folder)
    if len(line) > MAX_CHARS or line.endswith('[...]'):  # too long, or cut for being so
        return Outcome(case.name, 'broken', f'{len(line)} characters: {line[:120]}')
    if not any(n in line for n in ((named,) if isinstance(named, str) else named)):
        return Outcome(case.name, 'broken', f'does not name {named!r}: {line}')
    after = _digest(folder)
    if after != before:
        new = sorted(set(after) - set(before)) or sorted(
            k for k in after if after[k] != before.get(k))
        return Outcome(case.name, 'broken', f'refused, but left or changed {new[:3]}')
    return Outcome(case.name, 'refused', line)


# ---- material ---------------------------------------------------------------------------

@pytest.fixture(scope='module')
def trial():
    """A 5.4 s lift at 1 kHz: what the C3D and CSV cases are made from."""
    return synth.simulate(synth.LiftSpec(lift_duration_s=0.6))


def _c3d(trial, path: Path, edit=None, plate=True, drop=(), units=None) -> Path:
    """``trial`` as a lab's C3D (markers at 100 Hz in mm, analogs at 1 kHz), after
    ``edit(copy)`` has changed its arrays; ``units`` rewrites POINT:UNITS."""
    t = {k: (dict(v) if isinstance(v, dict) else v.copy()) for k, v in trial.items()}
    t['markers'] = {m: v.copy() for m, v in trial['markers'].items()}
    if edit:
        edit(t)
    with np.errstate(invalid='ignore'):  # NaN forces make NaN plate channels, as meant
        write_c3d(path, t, point_rate=float(POINT_HZ), plate=plate, drop=drop,
                  point_units=units or 'mm')
    return path


def _cut(trial, n: int) -> dict:
    """The first ``n`` samples of every signal of ``trial``."""
    def cut(v):
        if isinstance(v, dict):
            return {k: cut(x) for k, x in v.items()}
        return v[:n] if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == trial['t_s'].size \
            else v
    return cut(trial)


def _plate_csv(trial, path: Path, edit=None, header='time,fx,fy,fz,copx,copy,copz') -> Path:
    f = trial['grf_n']
    n = f.shape[0]
    rows = np.column_stack([np.arange(n) / ANALOG_HZ, f, np.full(n, COP_X_M), trial['cop_y_m'],
                            np.zeros(n)])
    if edit:
        edit(rows)
    text = io.StringIO()
    np.savetxt(text, rows, delimiter=',', fmt='%.6f',
               header=header if header else '', comments='')
    path.write_text(text.getvalue() if header else text.getvalue().lstrip('\n'))
    return path


def _no_nonfinite(bag: Path) -> None:
    """What the graph reads from an imported bag holds only finite numbers (the COP is
    undefined, NaN, only where the plate is unloaded)."""
    topics = read_topics(bag, [T.INSOLE_VOLTAGE, T.JOINT_STATES, T.FORCEPLATE_WRENCH,
                               T.FORCEPLATE_COP, *T.MARKER_TOPICS.values()])
    for name, cols in topics.items():
        for field, v in cols.items():
            if name == T.FORCEPLATE_COP.name:
                fz = topics[T.FORCEPLATE_WRENCH.name]['fz']
                v = v[fz >= 20.0]
            assert np.all(np.isfinite(v)), f'{name} {field} is not finite in the bag'


def _filled(what: str):
    def check(folder: Path, printed: str) -> None:
        assert 'gaps filled' in printed and what in printed, f'no fill of {what} reported'
        _no_nonfinite(folder / 'out')
    return check


# ---- the classes ------------------------------------------------------------------------

def _out_kinds():
    """Output paths a command must refuse: (name, setup, the out path, what is named)."""
    def mk(f):
        return f

    def nonempty(d):
        (d / 'out').mkdir()
        (d / 'out' / 'keep.txt').write_text('mine')

    def file(d):
        (d / 'out').write_text('mine')

    def dangling(d):
        (d / 'out').symlink_to(d / 'nowhere')

    def link_to_dir(d):
        (d / 'real').mkdir()
        (d / 'out').symlink_to(d / 'real')

    def under_file(d):
        (d / 'f').write_text('mine')

    def readonly(d):
        (d / 'ro').mkdir()
        (d / 'ro').chmod(0o555)

    kinds = [
        ('existing folder', nonempty, lambda d: d / 'out'),
        ('existing empty folder', lambda d: (d / 'out').mkdir(), lambda d: d / 'out'),
        ('existing file', file, lambda d: d / 'out'),
        ('dangling symlink', dangling, lambda d: d / 'out'),
        ('symlink to a folder', link_to_dir, lambda d: d / 'out'),
        ('path under a file', under_file, lambda d: d / 'f' / 'out'),
        ('missing parent', mk(lambda d: None), lambda d: d / 'no' / 'such' / 'out'),
        ('read-only filesystem', mk(lambda d: None), lambda d: Path('/sys/ergoskel_out')),
        ('new folder under read-only filesystem', mk(lambda d: None),
         lambda d: Path('/sys/ergoskel/out')),
        ('a name too long', mk(lambda d: None), lambda d: d / ('n' * 300), lambda d: str(d)),
        ('a link loop', lambda d: (d / 'loop').symlink_to(d / 'loop'),
         lambda d: d / 'loop' / 'out'),
    ]
    if os.geteuid() != 0:  # root writes through mode bits: /sys stands for read-only there
        kinds.append(('read-only folder', readonly, lambda d: d / 'ro' / 'out'))
    return kinds


def _out_commands(c3d_path: Callable[[Path], Path], bag: Path = STOOP,
                  weight_shift: Path = WEIGHT_SHIFT):
    """Every command that writes, with its arguments around the output path."""
    lifts = [str(bag)]
    return {
        'replay': lambda d, o: ['replay', str(bag), '-o', o, '-q'],
        'synth': lambda d, o: ['synth', o],
        'c3d2bag': lambda d, o: ['c3d2bag', str(c3d_path(d)), o],
        'calibrate': lambda d, o: ['calibrate', '--weight-shift', str(weight_shift), '-o', o],
        'validate': lambda d, o: ['validate', *lifts, '-o', o],
        'experiments': lambda d, o: ['experiments', *lifts, '-o', o],
        'tune': lambda d, o: ['tune', *lifts, '-o', o, '--grid', '2', '--max-evals', '0'],
    }


def output_cases(trial, shared: Path) -> list[Case]:
    c3d = _c3d(trial, shared / 'base.c3d')
    cases = []
    for cmd, argv in _out_commands(lambda d: c3d).items():
        for kind, setup, out, *named in _out_kinds():
            cases.append(Case(f'{cmd}: {kind}', lambda d, a=argv, o=out: a(d, str(o(d))),
                              (named or [lambda d, o=out: str(o(d))])[0], setup))
        cases.append(Case(f'{cmd}: empty path', lambda d, a=argv: a(d, ''),
                          lambda d: 'path is empty'))
        cases.append(Case(f'{cmd}: a NUL in the path', lambda d, a=argv: a(d, str(d / 'o\0ut')),
                          lambda d: 'NUL'))
    for kind, setup, out, *named in _out_kinds():
        if 'folder' in kind and 'existing' in kind:
            continue  # the library regenerates its trials into an existing folder
        cases.append(Case(f'library: {kind}', lambda d, o=out: ['library', str(o(d))],
                          (named or [lambda d, o=out: str(o(d))])[0], setup))
    cases.append(Case('replay: into its own input bag',
                      lambda d: ['replay', str(d / 'bag'), '-o', str(d / 'bag' / 'out'), '-q'],
                      lambda d: str(d / 'bag' / 'out'),
                      lambda d: shutil.copytree(STOOP, d / 'bag')))
    return cases


def _nan_runs(rng, n: int, longest: int) -> list[tuple[int, int]]:
    """One or two runs (start, length) of samples within ``n``, each at most ``longest``."""
    starts = rng.integers(100, n - 100, int(rng.integers(1, 3)))
    return [(int(s), int(rng.integers(1, longest + 1))) for s in starts]


def nonfinite_cases(trial, shared: Path, rng) -> list[Case]:
    """NaN and inf in the channels the graph uses: filled when short, refused when long."""
    n = trial['t_s'].size
    bad_values = (np.nan, np.inf, -np.inf)
    channels = {  # name: (how to spoil the trial's copy, what the refusal names)
        'insole voltage': (lambda t, s, v: t['voltage_v'].__setitem__(
            (s, int(rng.integers(0, 4))), v), 'voltage'),
        'hip angle channel': (lambda t, s, v: t['hip_flexion_rad'].__setitem__(s, v),
                              'hip_flexion_rad'),
        'torso rate channel': (lambda t, s, v: t['torso_velocity_rad_s'].__setitem__(s, v),
                               'torso_velocity_rad_s'),
        'plate force': (lambda t, s, v: t['grf_n'].__setitem__((s, 2), v), 'plate'),
        'plate COP': (lambda t, s, v: t['cop_y_m'].__setitem__(s, v), 'plate'),
    }
    cases = []
    for k in range(2 * ROUNDS):
        for name, (spoil, named) in channels.items():
            value = bad_values[int(rng.integers(len(bad_values)))]
            short = k % 2 == 0
            runs = _nan_runs(rng, n, 10 if short else 400)
            if not short:
                runs[0] = (runs[0][0], int(rng.integers(11, 400)))

            def edit(t, spoil=spoil, runs=runs, value=value):
                for s, length in runs:
                    spoil(t, slice(s, s + length), value)
            path = shared / f'nf_{name.replace(" ", "_")}_{k}.c3d'
            _c3d(trial, path, edit)
            cases.append(Case(
                f'{name}: {value} x {[r[1] for r in runs]} samples',
                lambda d, p=path: ['c3d2bag', str(p), str(d / 'out')],
                lambda d, named=named: named,
                accept=_filled(named.split('_')[0]) if short else None))
    for k in range(ROUNDS):  # plate CSV cells
        short = k % 2 == 0
        runs = _nan_runs(rng, n, 10 if short else 300)
        if not short:
            runs[0] = (runs[0][0], int(rng.integers(11, 300)))
        col = int(rng.integers(1, 7))
        value = (np.nan, np.inf, -np.inf)[int(rng.integers(3))]

        def edit(rows, runs=runs, col=col, value=value):
            for s, length in runs:
                rows[s:s + length, col] = value
        c3d = _c3d(trial, shared / f'csvbase_{k}.c3d', plate=False)
        csv = _plate_csv(trial, shared / f'nan_{k}.csv', edit)
        cases.append(Case(f'plate CSV column {col}: {value} x {[r[1] for r in runs]}',
                          lambda d, c=c3d, v=csv: ['c3d2bag', str(c), str(d / 'out'),
                                                   '--plate-csv', str(v)],
                          lambda d, v=csv: str(v),
                          accept=_filled('plate') if short else None))
    for k in range(ROUNDS):  # a marker the graph's angles need, NaN for a while
        m = ('RSHO', 'RASI', 'RPSI', 'RKNE')[int(rng.integers(4))]
        frames = int(rng.integers(1, 11)) if k % 2 == 0 else int(rng.integers(11, 100))
        s = int(rng.integers(50, 400)) * STEP

        def edit(t, m=m, s=s, frames=frames):
            t['markers'][m][s:s + frames * STEP, int(rng.integers(3))] = np.nan
        path = _c3d(trial, shared / f'nanmarker_{k}.c3d', edit, drop=DEVICE)
        cases.append(Case(f'{m} NaN for {frames} frames',
                          lambda d, p=path: ['c3d2bag', str(p), str(d / 'out')],
                          lambda d, p=path: str(p), accept=_filled(m) if frames <= 10 else None))
    c3d = _c3d(trial, shared / 'csvbase.c3d', plate=False)
    csv = _plate_csv(trial, shared / 'allnan.csv', lambda rows: rows[:, 1:].fill(np.nan))
    cases.append(Case('plate CSV all NaN', lambda d: ['c3d2bag', str(c3d), str(d / 'out'),
                                                      '--plate-csv', str(csv)],
                      lambda d: str(csv)))
    return cases


def units_cases(trial, shared: Path, rng) -> list[Case]:
    cases = []
    for units in ('m', 'km', 'mm', 'um'):  # written in mm: 'mm' is right, the rest are not
        path = _c3d(trial, shared / f'units_{units}.c3d', drop=DEVICE, units=units)
        ok = units == 'mm'
        cases.append(Case(f'POINT:UNITS {units} on mm data',
                          lambda d, p=path: ['c3d2bag', str(p), str(d / 'out')],
                          lambda d, p=path: 'POINT:UNITS',
                          accept=(lambda d, out: _no_nonfinite(d / 'out')) if ok else None))

    def scaled(key, factor):
        def edit(t):
            for v in (t[key].values() if key == 'markers' else [t[key]]):
                v *= factor
        return edit

    wrong = {  # name: (what is scaled, by what, channels left out)
        'cm data labelled mm': ('markers', 0.1, DEVICE),
        'hip angle in degrees labelled rad': ('hip_flexion_rad', 180 / np.pi, ()),
        'insole in mV labelled V': ('voltage_v', 1e3, ()),
        'plate force in mN, labelled N': ('grf_n', 1e3, DEVICE[:4]),
        'plate force in kN, labelled N': ('grf_n', 1e-3, DEVICE[:4]),
    }
    for k, (name, (key, factor, drop)) in enumerate(wrong.items()):
        path = _c3d(trial, shared / f'scaled_{k}.c3d', scaled(key, factor), drop=drop)
        cases.append(Case(name, lambda d, p=path: ['c3d2bag', str(p), str(d / 'out')],
                          lambda d, p=path: str(p)))
    c3d = _c3d(trial, shared / 'csv_units.c3d', plate=False, drop=DEVICE[:4])
    csv = _plate_csv(trial, shared / 'cop_mm.csv', lambda rows: rows.__imul__(
        np.array([1, 1, 1, 1, 1e3, 1e3, 1e3])))
    cases.append(Case('plate CSV COP in mm, read as m',
                      lambda d: ['c3d2bag', str(c3d), str(d / 'out'), '--plate-csv', str(csv)],
                      lambda d: str(csv)))
    metres = _plate_csv(trial, shared / 'cop_m.csv')
    cases.append(Case('plate CSV COP in m, read as mm',
                      lambda d: ['c3d2bag', str(c3d), str(d / 'out'), '--plate-csv', str(metres),
                                 '--plate-unit', 'mm'], lambda d: str(metres)))
    for k in range(ROUNDS):  # a marker at exactly (0, 0, 0), residual 0: a gap
        m = ('RSHO', 'RASI', 'RPSI', 'RKNE')[int(rng.integers(4))]
        frames = int(rng.integers(1, 11)) if k % 2 == 0 else int(rng.integers(11, 200))
        s = int(rng.integers(50, 400)) * STEP

        def edit(t, m=m, s=s, frames=frames):
            t['markers'][m][s:s + frames * STEP] = 0.0
        path = _c3d(trial, shared / f'zero_{k}.c3d', edit, drop=DEVICE)
        short = frames <= 10
        cases.append(Case(f'{m} at (0, 0, 0) for {frames} frames',
                          lambda d, p=path: ['c3d2bag', str(p), str(d / 'out')],
                          lambda d, p=path: str(p),
                          accept=_filled(m) if short else None))
    for frames in (1, 2, 11, 99):  # under a second of markers
        path = shared / f'frames_{frames}.c3d'
        _c3d(_cut(trial, frames * STEP), path)
        cases.append(Case(f'C3D of {frames} frames',
                          lambda d, p=path: ['c3d2bag', str(p), str(d / 'out')],
                          lambda d, p=path: str(p)))
    return cases


def map_cases(trial, shared: Path, rng) -> list[Case]:
    c3d = _c3d(trial, shared / 'maps.c3d', drop=DEVICE)
    csv_c3d = _c3d(trial, shared / 'maps_csv.c3d', plate=False, drop=DEVICE[:4])
    texts = {
        'duplicate key': 'markers:\n  RSHO: RSHO\n  RSHO: RASI\n',
        'two markers from one label': 'markers:\n  RSHO: RSHO\n  RKNE: RSHO\n',
        'a label another marker reads as it is spelt': 'markers:\n  RKNE: " r sho"\n',
        'a channel another signal reads': 'analogs:\n  hip_flexion_rad: TORSO_FLEXION\n',
        'two analogs from one channel': 'analogs:\n  voltage0: FFS1\n  voltage1: FFS1\n',
        'a default channel taken twice': 'analogs:\n  voltage0: FFS2\n',
        'nested 3000 deep': 'markers: ' + '[' * 3000 + '\n',
        'over the size limit': 'markers:\n' + ''.join(f'  K{i}: L{i}\n' for i in range(20000)),
        'not a mapping': '- RSHO\n',
        'unknown marker': 'markers:\n  RSHOULDER: RSHO\n',
        'binary': '\x00\x01\x02',
        'billion laughs': 'a: &a ["x","x","x","x","x","x","x","x","x"]\n' + ''.join(
            f'{c}: &{c} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]\n'
            for p, c in zip('abcdefgh', 'bcdefghi')) + 'markers:\n  RSHO: *i\n',
        'a label that is a list': 'markers:\n  RSHO: [a, b]\n',
        'a number as a key': 'markers:\n  1: RSHO\n',
        'a 10 000-character label': 'markers:\n  RSHO: ' + 'L' * 10_000 + '\n',
        'markers: a list': 'markers: [RSHO]\n',
        'empty': '',
    }
    cases = []
    for name, text in texts.items():
        def setup(d, text=text):
            (d / 'map.yaml').write_text(text)
        cases.append(Case(f'marker map: {name}',
                          lambda d: ['c3d2bag', str(c3d), str(d / 'out'), '--marker-map',
                                     str(d / 'map.yaml')],
                          lambda d: (str(d / 'map.yaml'), str(c3d)), setup))
    headers = {
        'duplicated column': 'time,fx,fy,fz,copx,copy,fz',
        'duplicated column, case': 'time,FX,fy,fz,copx,copy,fx',
    }
    for name, header in headers.items():
        csv = _plate_csv(trial, shared / f'hdr_{len(cases)}.csv', header=header)
        cases.append(Case(f'plate CSV: {name}',
                          lambda d, v=csv: ['c3d2bag', str(csv_c3d), str(d / 'out'),
                                            '--plate-csv', str(v)],
                          lambda d, v=csv: str(v)))
    csv = _plate_csv(trial, shared / 'plain.csv')
    for spec in ('fx=fy,fy=fx', 'fz=fx', 'copx=copy,copy=copx', 'fx=1,fy=1', 'fz=3,fz=3',
                 'time=time,fx=fz'):
        cases.append(Case(f'--plate-columns {spec}',
                          lambda d, s=spec: ['c3d2bag', str(csv_c3d), str(d / 'out'),
                                             '--plate-csv', str(csv), '--plate-columns', s],
                          lambda d: (str(csv), '--plate-columns')))
    return cases


def size_cases(trial, shared: Path, rng) -> list[Case]:
    """Huge and deep text inputs: each refused at once, naming the limit or the depth."""
    big = {
        'param file: 700 000 unknown keys': 'pid:\n  ros__parameters:\n' + ''.join(
            f'    k{i}: 1.0\n' for i in range(700_000)),
        'param file: a 2 000 000-element array':
            'pid:\n  ros__parameters:\n    kp: [' + ','.join(['1.0'] * 2_000_000) + ']\n',
        'param file: a 100 kB string': 'required_torque:\n  ros__parameters:\n    model: "'
                                       + 'x' * 100_000 + '"\n',
        'param file: nested 5000 deep': 'pid:\n  ros__parameters:\n    kp: ' + '[' * 5000,
    }
    cases = []
    for name, text in big.items():
        path = shared / f'size_{len(cases)}.yaml'
        path.write_text(text)
        cases.append(Case(name, lambda d, p=path: ['replay', str(STOOP), '-o', str(d / 'out'),
                                                   '-q', '--params', str(p)],
                          lambda d, p=path: str(p)))
    for k in range(ROUNDS):  # a string parameter of random length past the quote limit
        path = shared / f'longstr_{k}.yaml'
        path.write_text('required_torque:\n  ros__parameters:\n    model: "'
                        + 'y' * int(rng.integers(61, 100_000)) + '"\n')
        cases.append(Case(f'param file: a long string ({path.stat().st_size} B)',
                          lambda d, p=path: ['replay', str(STOOP), '-o', str(d / 'out'),
                                             '-q', '--params', str(p)],
                          lambda d, p=path: str(p)))
    sparse = shared / 'sparse.csv'
    with open(sparse, 'wb') as f:
        f.truncate(65 * 1024 * 1024)
    c3d = _c3d(trial, shared / 'size.c3d', plate=False, drop=DEVICE[:4])
    cases.append(Case('plate CSV over the size limit',
                      lambda d: ['c3d2bag', str(c3d), str(d / 'out'), '--plate-csv',
                                 str(sparse)], lambda d: str(sparse)))
    cases.append(Case('reference CSV over the size limit',
                      lambda d: ['c3d2bag', str(c3d), str(d / 'out'), '--plate-csv',
                                 str(_plate_csv(trial, d / 'p.csv')), '--reference-moment',
                                 str(sparse)], lambda d: str(sparse)))
    for name, path in (('param file: /dev/zero', '/dev/zero'), ('param file: a folder', '.')):
        cases.append(Case(name, lambda d, p=path: ['replay', str(STOOP), '-o',
                                                   str(d / 'out'), '-q', '--params', p],
                          lambda d, p=path: p))
    for option in ('--plate-columns', '--axes'):
        value = 'x' * 100_000
        cases.append(Case(f'{option} of 100 kB', lambda d, o=option, v=value: [
            'c3d2bag', str(c3d), str(d / 'out'), o, v], lambda d, o=option: o))
    huge = shared / 'huge.c3d'
    huge.write_bytes((shared / 'size.c3d').read_bytes())
    with open(huge, 'r+b') as f:
        f.truncate(300 * 1024 * 1024)  # sparse: its header says C3D, its size says no
    cases.append(Case('a 300 MB C3D', lambda d: ['c3d2bag', str(huge), str(d / 'out')],
                      lambda d: str(huge)))
    fault = 'nan:insole@2+' + '1' * 10_000
    cases.append(Case('a 10 kB fault spec', lambda d: ['replay', str(STOOP), '-o',
                                                       str(d / 'out'), '-q', '--fault', fault],
                      lambda d: 'fault'))
    cases.append(Case('65 faults', lambda d: ['replay', str(STOOP), '-o', str(d / 'out'), '-q',
                                              *[x for _ in range(65) for x in
                                                ('--fault', 'estop@1')]],
                      lambda d: '--fault'))
    return cases


def _bad_number(rng) -> str:
    return str(rng.choice(['nan', 'inf', '-inf', '-1', '0', '1e400', '-1e9', '1e12', 'abc',
                           '', '0x10', '1,5', '--', str(float(rng.normal(0, 1e6)))]))


def argument_cases(trial, shared: Path, rng) -> list[Case]:
    """Every numeric option out of its range, and fault specs that miss the trial."""
    fixed = [
        (['compare', str(STOOP), str(STOOP), '--tolerance', 'nan'], '--tolerance'),
        (['compare', str(STOOP), str(STOOP), '--tolerance', '-1'], '--tolerance'),
        (['synth', 'OUT', '--body-mass-kg', '-70'], '--body-mass-kg'),
        (['synth', 'OUT', '--repetitions', '0'], '--repetitions'),
        (['synth', 'OUT', '--rate-hz', '0'], '--rate-hz'),
        (['tune', str(STOOP), '-o', 'OUT', '--assist', '0'], '--assist'),
        (['tune', str(STOOP), '-o', 'OUT', '--assist', *['50'] * 3], '--assist'),
        (['tune', str(STOOP), '-o', 'OUT', '--assist', *[str(a) for a in range(1, 40)]],
         '--assist'),
        (['synth', 'OUT', '--repetitions', '20', '--rate-hz', '10000', '--lift-duration-s', '5'],
         'samples'),
        (['experiments', str(STOOP), '-o', 'OUT', '--jobs', '1000'], '--jobs'),
        (['replay', str(STOOP), '-o', 'OUT', '-q', '--params', ''], '--params'),
        (['c3d2bag', 'C3D', 'OUT', '--plate-csv', ''], '--plate-csv'),
        (['calibrate', '-o', 'OUT'], 'calibrate'),
        (['frobnicate'], 'frobnicate'),
        (['synth', 'OUT', '--posture', 'handstand' * 20], '--posture'),
        (['replay', str(STOOP), '-o', 'OUT', '-q', '--fault', 'dropout:joints@999+0.1'],
         'dropout:joints@999+0.1'),
        (['replay', str(STOOP), '-o', 'OUT', '-q', '--fault', 'nan:insole@-1+0.5'],
         'nan:insole@-1+0.5'),
        (['replay', str(STOOP), '-o', 'OUT', '-q', '--fault', 'rearm@5'], 'rearm@5'),
        (['replay', str(STOOP), '-o', 'OUT', '-q', '--fault', 'nan:insole@2.0001+0.0001'],
         'nan:insole@2.0001+0.0001'),
        (['replay', str(STOOP), '-o', 'OUT', '-q', '--fault', 'reorder:joints@2+0.001'],
         'reorder:joints@2+0.001'),
        (['replay', str(STOOP), '-o', 'OUT', '-q', '--fault', 'jump:joints@2+1e12'],
         'jump:joints@2+1e12'),
        (['replay', str(STOOP), '-o', 'OUT', '-q', '--fault', 'param:pid.kp=' + '[' * 190
          + '@2'], 'fault'),
    ]
    options = {  # command line with OUT and VALUE, what a refusal names
        'synth --body-mass-kg': (['synth', 'OUT', '--body-mass-kg', 'VALUE'], '--body-mass-kg'),
        'synth --height-m': (['synth', 'OUT', '--height-m', 'VALUE'], '--height-m'),
        'synth --load-kg': (['synth', 'OUT', '--load-kg', 'VALUE'], '--load-kg'),
        'synth --lift-duration-s': (['synth', 'OUT', '--lift-duration-s', 'VALUE'],
                                    '--lift-duration-s'),
        'synth --repetitions': (['synth', 'OUT', '--repetitions', 'VALUE'], '--repetitions'),
        'synth --rate-hz': (['synth', 'OUT', '--rate-hz', 'VALUE'], '--rate-hz'),
        'synth --seed': (['synth', 'OUT', '--seed', 'VALUE'], '--seed'),
        'compare --tolerance': (['compare', str(STOOP), str(STOOP), '--tolerance', 'VALUE'],
                                '--tolerance'),
        'tune --assist': (['tune', str(STOOP), '-o', 'OUT', '--assist', 'VALUE'], '--assist'),
        'tune --grid': (['tune', str(STOOP), '-o', 'OUT', '--grid', 'VALUE'], '--grid'),
        'tune --max-evals': (['tune', str(STOOP), '-o', 'OUT', '--max-evals', 'VALUE'],
                             '--max-evals'),
        'experiments --jobs': (['experiments', str(STOOP), '-o', 'OUT', '--jobs', 'VALUE'],
                               '--jobs'),
        'c3d2bag --rate': (['c3d2bag', 'C3D', 'OUT', '--rate', 'VALUE'], '--rate'),
        'c3d2bag --plate': (['c3d2bag', 'C3D', 'OUT', '--plate', 'VALUE'], '--plate'),
    }
    c3d = _c3d(trial, shared / 'args.c3d')
    start = ('dropout:joints', 'nan:insole', 'freeze:insole', 'spike:joints', 'estop', 'rearm',
             'param:pid.kp=0.1')

    def fill(argv, value):
        return lambda d: [str(d / 'out') if a == 'OUT' else str(c3d) if a == 'C3D' else
                          value if a == 'VALUE' else a for a in argv]

    cases = [Case(f'{" ".join(a[:1] + a[-2:])[:60]}', fill(a, ''), lambda d, w=w: w)
             for a, w in fixed]
    for _ in range(ROUNDS):
        for name, (argv, named) in options.items():
            value = _bad_number(rng)
            if value in ('', '--') or (value.startswith('-') and value[1:2].isalpha()):
                value = 'x' + value  # argparse reads a leading '-' word as an option
            try:  # every range here starts at 0 or above: a number in it is made negative
                if 0 <= float(value) < math.inf:
                    value = '-1' if float(value) == 0 else '-' + value
            except ValueError:
                pass
            cases.append(Case(f'{name} {value[:20]}', fill(argv, value),
                              lambda d, n=named: n))
        kind = start[int(rng.integers(len(start)))]
        at = float(rng.choice([-1e3, -0.5, 8.0, 50.0, 1e5, 1e300]))
        spec = f'{kind}@{at:g}' + ('' if kind in ('estop', 'rearm') or kind.startswith('param')
                                   else f'+{rng.uniform(0.01, 1):.3f}')
        argv = ['replay', str(STOOP), '-o', 'OUT', '-q', '--fault', spec]
        cases.append(Case(f'fault {spec}', fill(argv, ''), lambda d, s=spec: s[:40]))
    return cases


@pytest.mark.parametrize('kind', [k[0] for k in _out_kinds()])
@pytest.mark.parametrize('command', list(_out_commands(lambda d: d)))
def test_an_output_path_is_refused_before_any_work(command, kind, tmp_path):
    # Every input is missing: a refusal that names the output was made before any reading.
    setup, out, *named = next(k[1:] for k in _out_kinds() if k[0] == kind)
    missing = tmp_path / 'missing'
    argv = _out_commands(lambda d: missing, bag=missing, weight_shift=missing)[command]
    case = Case(f'{command}: {kind}', lambda d: argv(d, str(out(d))),
                (named or [lambda d: str(out(d))])[0], setup)
    outcome = run_case(case, tmp_path / 'case')
    with contextlib.suppress(OSError):
        (tmp_path / 'case' / 'ro').chmod(0o755)
    assert outcome.how == 'refused', outcome.why
    assert str(missing) not in outcome.why


CLASSES = {
    'output paths': lambda trial, shared, rng: output_cases(trial, shared),
    'non-finite imports': nonfinite_cases,
    'units': units_cases,
    'maps and columns': map_cases,
    'sizes': size_cases,
    'arguments': argument_cases,
}


@pytest.mark.parametrize('name', list(CLASSES))
def test_every_edge_refuses_in_one_line_or_is_right(name, trial, tmp_path):
    rng = np.random.default_rng([SEED, list(CLASSES).index(name)])
    shared = tmp_path / 'inputs'
    shared.mkdir()
    cases = CLASSES[name](trial, shared, rng)
    before = _digest(shared)
    t0 = time.monotonic()
    outcomes = [run_case(c, tmp_path / f'case{k}') for k, c in enumerate(cases)]
    for k in range(len(cases)):
        with contextlib.suppress(OSError):
            (tmp_path / f'case{k}' / 'ro').chmod(0o755)  # so that pytest can clear it
        shutil.rmtree(tmp_path / f'case{k}', ignore_errors=True)
    tally = {h: sum(o.how == h for o in outcomes) for h in ('refused', 'accepted', 'broken')}
    longest = max((len(o.why) for o in outcomes if o.how == 'refused'), default=0)
    print(f'\n{name}: {len(cases)} cases in {time.monotonic() - t0:.1f} s: {tally}, '
          f'longest refusal {longest} characters')
    if LOG:
        with open(LOG, 'a', encoding='utf-8') as f:
            f.writelines(f'{name}\t{o.case}\t{o.how}\t{o.why}\n' for o in outcomes)
    assert _digest(shared) == before, 'an input was changed'
    broken = [f'{o.case}: {o.why}' for o in outcomes if o.how == 'broken']
    assert not broken, '\n'.join(broken)
    assert tally['refused'] > 0
