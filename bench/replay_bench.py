"""Replay cost against a plain rosbags read of the same bag, for ~10 s, ~30 s and ~100 s trials.

Run by hand:  .venv/bin/python bench/replay_bench.py
Prints, side by side and measured in this one run: the whole `ergoskel replay`
(read, every stage, output bag, summary and figures written), the same without what a
viewer draws (no URDF, /tf, markers or lift strip: the replay before ergoskel_view), rosbags alone
reading and deserializing every message of the input bag one by one, and the
trial's own duration; then the ratios, a straight line fitted to replay time
against trial length (fixed cost + cost per trial second, and how far the
points fall from it), and where the replay's time goes (each phase timed
alone, in this process: the replay itself shares the figures and the bag's
chunks with one forked process, the two meeting in the middle of the list).
Best of --repeat runs each, interleaved.

Both sides are timed warm, as a sweep of replays runs them: rosbags, numpy,
matplotlib and ergoskel are imported before any timing. What a cold start
adds, one `ergoskel replay` command run as a new process on the ~10 s trial
(Python start, every import, the replay), is printed last, beside the same
bag read by rosbags in a new process.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader

from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import read_topics, write_bag
from ergoskel_runtime.graph import GraphParams, run
from ergoskel_runtime.replay import at_bag_rate, bag_contents, check_inputs, replay
from ergoskel_runtime.report import figures, pyplot
from ergoskel_runtime.view import view_drawing
from ergoskel_trials.synth import LiftSpec, write_trial

TRIALS = {'~10 s': LiftSpec(lift_duration_s=1.9, repetitions=1),
          '~30 s': LiftSpec(lift_duration_s=1.5, repetitions=4),
          '~100 s': LiftSpec(lift_duration_s=1.2, repetitions=14)}


def plain_read_s(bag: Path) -> tuple[float, int]:
    t0 = time.perf_counter()
    n = 0
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            n += 1
    return time.perf_counter() - t0, n


TYPESTORE = T.TYPESTORE


def replay_s(bag: Path, work: Path, with_view: bool = True) -> float:
    out = work / 'out'
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    replay(bag, out, with_view=with_view)
    return time.perf_counter() - t0


def phases_s(bag: Path, work: Path) -> dict[str, float]:
    """Each phase of a replay alone, warm (matplotlib imported)."""
    pyplot()
    out = {}
    t0 = time.perf_counter()
    inputs = read_topics(bag, T.REQUIRED_INPUTS)
    out['read'] = time.perf_counter() - t0
    t0 = time.perf_counter()
    params = at_bag_rate(GraphParams(), bag, check_inputs(bag, inputs))
    sig = run(inputs, params, plant_joints=inputs[T.JOINT_STATES.name])
    out['graph'] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sig['view'] = view_drawing(sig, params)
    out['view'] = time.perf_counter() - t0
    shutil.rmtree(work / 'phase', ignore_errors=True)
    (work / 'phase').mkdir()
    t0 = time.perf_counter()
    write_bag(work / 'phase' / 'bag', sig['stamp_ns'], *bag_contents(sig, params))
    out['write'] = time.perf_counter() - t0
    t0 = time.perf_counter()
    figures(sig, work / 'phase')
    out['figures'] = time.perf_counter() - t0
    return out


def cold_s(argv: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


COLD_READ = ('import sys\nfrom rosbags.rosbag2 import Reader\nfrom rosbags.typesys import '
             'Stores, get_typestore\nts = get_typestore(Stores.ROS2_JAZZY)\nwith Reader(sys.argv[1]) '
             'as r:\n    for c, _, raw in r.messages():\n        ts.deserialize_cdr(raw, c.msgtype)\n')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=3)
    args = ap.parse_args()
    pyplot()   # warm, as rosbags is: imports are a process's cost, not a trial's
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for label, spec in TRIALS.items():
            bag = work / label.strip('~ ').replace(' ', '')
            trial = write_trial(bag, spec)
            duration = trial['t_s'].size / spec.rate_hz
            read, whole, bare, phases = [], [], [], []
            for _ in range(args.repeat):  # interleaved, so a busy spell hits all alike
                read.append(plain_read_s(bag)[0])
                whole.append(replay_s(bag, work))
                bare.append(replay_s(bag, work, with_view=False))
                phases.append(phases_s(bag, work))
            n_msgs = plain_read_s(bag)[1]
            best = {k: min(p[k] for p in phases) for k in phases[0]}
            rows.append((label, duration, n_msgs, min(whole), min(read), best, min(bare)))
        first = work / '10s'
        cli = [str(Path(sys.executable).with_name('ergoskel')), 'replay', '-q', str(first),
               '-o', str(work / 'cold')]
        cold = []
        for _ in range(args.repeat):
            shutil.rmtree(work / 'cold', ignore_errors=True)
            cold.append((cold_s(cli), cold_s([sys.executable, '-c', COLD_READ, str(first)])))
    print(f'{"trial":>8} {"duration":>9} {"in msgs":>8} {"replay":>8} {"rosbags read":>13} '
          f'{"replay/read":>12} {"replay/duration":>16}')
    for label, duration, n, whole, read, _, _ in rows:
        print(f'{label:>8} {duration:8.1f}s {n:8d} {whole:7.2f}s {read:12.2f}s '
              f'{whole / read:12.2f} {whole / duration:16.3f}')
    print('what the view adds (URDF, /tf, markers, lift strip), same run:')
    for label, _, _, whole, _, _, bare in rows:
        print(f'{label:>8} without {bare:6.2f}s  with {whole:6.2f}s  '
              f'growth {100.0 * (whole / bare - 1.0):+5.1f} %')
    d = np.array([r[1] for r in rows])
    w = np.array([r[3] for r in rows])
    per_s, fixed = np.polyfit(d, w, 1)
    off = w - (fixed + per_s * d)
    print(f'replay time = {fixed:.3f} s + {1000 * per_s:.2f} ms per trial second; the points '
          f'fall within {1000 * np.max(np.abs(off)):.0f} ms of that line')
    print('phases alone (s), as a fraction of the rosbags read:')
    for label, _, _, _, read, best, _ in rows:
        print(f'{label:>8} ' + '  '.join(f'{k} {v:.3f} ({v / read:.2f})' for k, v in best.items()))
    c_replay, c_read = min(c[0] for c in cold), min(c[1] for c in cold)
    print(f'cold, a new process each, ~10 s trial: `ergoskel replay` {c_replay:.2f} s, rosbags '
          f'read {c_read:.2f} s, ratio {c_replay / c_read:.2f}')


if __name__ == '__main__':
    main()
