"""A sweep on one process against the same sweep on two (or --jobs) processes, side by side.

Run by hand:  .venv/bin/python bench/sweep_bench.py [--repeat 3] [--jobs 2]
Times, in this one run and alternating so both see the same machine load:

* ``tune runs``: the runs of eight ``ergoskel tune`` evaluations (8 gain sets x the
  three bundled lifts x 25/50/75/100 % assist = 96 closed loops in memory),
  the bags read first in this process as tune does;
* ``experiments runs``: the 12 runs of ``ergoskel experiments``, the bags read
  first as it does (each run returns its signals for the figures, so more
  crosses between processes);
* ``experiments``: the whole command, figures and report written (the figures
  are drawn in the main process after the runs, so this ratio is lower);
* ``ceiling``: eight chunks of pure-Python arithmetic through the same runner,
  nothing read or sent back: the ratio the machine itself allows at the time.

Each with ``--jobs 1`` and ``--jobs N``, cold: the per-process trial cache is
emptied first, so both read the bags. Prints the best of --repeat for each, the
ratio, whether the results are equal, and the load average (other work on the
machine slows the parallel runs most). The CPU seconds (this process and its
pool's workers) say what the parallel run costs in work: with both about
equal, the wall-time ratio on an idle machine approaches N, and where it does
not, the other load took the second core.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import tempfile
import time
from pathlib import Path

from ergoskel_lab.experiments import ASSISTS, experiments, run_one
from ergoskel_lab.tune import score_run
from ergoskel_runtime import sweep
from ergoskel_runtime.graph import GraphParams
from ergoskel_trials.synth import LIFT_TRIALS

BAGS = [(Path(__file__).resolve().parents[1] / 'bags' / n) for n in LIFT_TRIALS]
GAINS = [(0.1, 80.0), (0.12, 100.0), (0.14, 141.0), (0.08, 60.0),
         (0.11, 90.0), (0.13, 120.0), (0.135, 130.0), (0.09, 70.0)]


def spin(n: int) -> int:
    """Pure-Python work that needs nothing but a core: the machine's own ceiling."""
    return sum(i * i for i in range(n))


def tune_runs(jobs):
    # As tune's Search does: the bags are read here first, so a forked pool inherits them.
    for b in BAGS:
        sweep.trial_inputs(b)
    tasks = [(b, a, GraphParams().updated('pid', {'kp': kp, 'ki': ki}))
             for kp, ki in GAINS for b in BAGS for a in ASSISTS]
    return sweep.run_all(score_run, tasks, jobs)


def _cpu_s() -> float:
    """CPU time of this process and of its finished children (the pool's workers)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def timed(fn):
    sweep._cached.cache_clear()
    c0, t0 = _cpu_s(), time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, _cpu_s() - c0, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--jobs', type=int, default=2)
    args = ap.parse_args()
    exp_tasks = [(b, 'dynamic', a, GraphParams()) for b in BAGS for a in ASSISTS]
    work = Path(tempfile.mkdtemp())

    def experiment_runs(jobs):
        for b in BAGS:
            sweep.trial_inputs(b)   # as experiments() does before its runs
        return [row for row, _, _ in sweep.run_all(run_one, exp_tasks, jobs)]

    def whole(jobs):
        out = work / f'exp{jobs}'
        shutil.rmtree(out, ignore_errors=True)
        return experiments(BAGS, out, jobs=jobs)

    cases = {
        'ceiling: 8 x spin (no I/O)': lambda jobs: sweep.run_all(spin, [3_000_000] * 8, jobs),
        'tune runs (96)': tune_runs,
        'experiments runs (12)': experiment_runs,
        'experiments (whole command)': whole,
    }
    print(f'{os.cpu_count()} cores; load average before: '
          f'{", ".join(f"{x:.1f}" for x in os.getloadavg())}')
    n = args.jobs
    print(f'{"sweep":<30} {"jobs 1 s":>9} {f"jobs {n} s":>9} {"ratio":>6}   '
          f'{"CPU s, 1":>9} {f"CPU s, {n}":>9}  equal')
    try:
        for name, case in cases.items():
            best = {1: float('inf'), n: float('inf')}
            cpu = {1: float('inf'), n: float('inf')}
            results = {}
            for _ in range(args.repeat):
                for jobs in (1, n):
                    dt, c, results[jobs] = timed(lambda: case(jobs))
                    best[jobs] = min(best[jobs], dt)
                    cpu[jobs] = min(cpu[jobs], c)
            equal = results[1] == results[n]
            print(f'{name:<30} {best[1]:9.2f} {best[n]:9.2f} {best[1] / best[n]:6.2f}   '
                  f'{cpu[1]:9.2f} {cpu[n]:9.2f}  {equal}', flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f'load average after: {", ".join(f"{x:.1f}" for x in os.getloadavg())}')


if __name__ == '__main__':
    main()
