"""Replay cost against a plain rosbags read of the same bag, for a ~10 s and a ~100 s trial.

Run by hand:  .venv/bin/python bench/replay_bench.py
Prints, side by side and measured in this one run: the whole `ergoskel replay`
(read, every stage, output bag, summary and figures written), rosbags alone
reading and deserializing every message of the input bag one by one, and the
trial's own duration; then the ratios. Best of --repeat runs each.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from rosbags.rosbag2 import Reader

from ergoskel_runtime.replay import replay
from ergoskel_trials.synth import LiftSpec, write_trial
from ergoskel_runtime.topics import TYPESTORE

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


def replay_s(bag: Path, work: Path) -> float:
    out = work / 'out'
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    replay(bag, out)
    return time.perf_counter() - t0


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
            read = min(plain_read_s(bag)[0] for _ in range(args.repeat))
            n_msgs = plain_read_s(bag)[1]
            whole = min(replay_s(bag, work) for _ in range(args.repeat))
            rows.append((label, duration, n_msgs, whole, read))
    print(f'{"trial":>8} {"duration":>9} {"in msgs":>8} {"replay":>8} {"rosbags read":>13} '
          f'{"replay/read":>12} {"replay/duration":>16}')
    for label, duration, n, whole, read in rows:
        print(f'{label:>8} {duration:8.1f}s {n:8d} {whole:7.2f}s {read:12.2f}s '
              f'{whole / read:12.2f} {whole / duration:16.3f}')
    (_, d10, _, w10, _), (_, d100, _, w100, _) = rows
    print(f'cost per trial second, 100 s vs 10 s trial: {(w100 / d100) / (w10 / d10):.2f} '
          '(1.00 = linear)')


if __name__ == '__main__':
    main()
