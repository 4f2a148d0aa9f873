"""Replay cost against a plain rosbags read of the same bag, for a ~10 s and a ~100 s trial.

Run by hand:  .venv/bin/python bench/replay_bench.py
Prints, side by side and measured in this one run: the whole `ergoskel replay`
(read, every stage, output bag, summary and figures written), rosbags alone
reading and deserializing every message of the input bag one by one, and the
trial's own duration; then the ratios, and where the replay's time goes (each
phase timed alone, in this process: the replay itself overlaps the figures
with the bag writing). Best of --repeat runs each.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from rosbags.rosbag2 import Reader

from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import read_topics, write_bag
from ergoskel_runtime.graph import GraphParams, output_streams, run
from ergoskel_runtime.replay import PLOTTED, at_bag_rate, check_inputs, replay
from ergoskel_runtime.report import diagnostics, figures, pyplot
from ergoskel_trials.synth import LiftSpec, write_trial

TRIALS = {'~10 s': LiftSpec(lift_duration_s=1.9, repetitions=1),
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


def replay_s(bag: Path, work: Path) -> float:
    out = work / 'out'
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    replay(bag, out)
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
    shutil.rmtree(work / 'phase', ignore_errors=True)
    (work / 'phase').mkdir()
    t0 = time.perf_counter()
    write_bag(work / 'phase' / 'bag', sig['stamp_ns'], output_streams(sig, params),
              diagnostics(sig))
    out['write'] = time.perf_counter() - t0
    t0 = time.perf_counter()
    figures({k: sig[k] for k in PLOTTED}, work / 'phase')
    out['figures'] = time.perf_counter() - t0
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=3)
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for label, spec in TRIALS.items():
            bag = work / label.strip('~ ').replace(' ', '')
            trial = write_trial(bag, spec)
            duration = trial['t_s'].size / spec.rate_hz
            read, whole, phases = [], [], []
            for _ in range(args.repeat):  # interleaved, so a busy spell hits all alike
                read.append(plain_read_s(bag)[0])
                whole.append(replay_s(bag, work))
                phases.append(phases_s(bag, work))
            n_msgs = plain_read_s(bag)[1]
            best = {k: min(p[k] for p in phases) for k in phases[0]}
            rows.append((label, duration, n_msgs, min(whole), min(read), best))
    print(f'{"trial":>8} {"duration":>9} {"in msgs":>8} {"replay":>8} {"rosbags read":>13} '
          f'{"replay/read":>12} {"replay/duration":>16}')
    for label, duration, n, whole, read, _ in rows:
        print(f'{label:>8} {duration:8.1f}s {n:8d} {whole:7.2f}s {read:12.2f}s '
              f'{whole / read:12.2f} {whole / duration:16.3f}')
    (_, d10, _, w10, _, _), (_, d100, _, w100, _, _) = rows
    print(f'cost per trial second, 100 s vs 10 s trial: {(w100 / d100) / (w10 / d10):.2f} '
          '(1.00 = linear)')
    print('phases alone (s), as a fraction of the rosbags read:')
    for label, _, _, _, read, best in rows:
        print(f'{label:>8} ' + '  '.join(f'{k} {v:.3f} ({v / read:.2f})' for k, v in best.items()))


if __name__ == '__main__':
    main()
