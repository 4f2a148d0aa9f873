"""Many independent runs at once: serially, on a process pool, or on a Dask cluster.

Every sweep (``experiments``, ``fault-sweep``, ``tune``) hands its runs to
:class:`Runner` as one function and a list of tasks, and gets the results
back in the order of the tasks, whatever ran where:

* ``jobs=1``: one after another in this process (no pickling; a debugger works);
* ``jobs=N`` (default: every core): a pool of N processes on this machine,
  forked where that is safe, so the workers start with the modules already
  imported;
* ``scheduler='tcp://HOST:PORT'``: the tasks go to that dask.distributed
  scheduler and its workers. Tasks name trial bags by path, so every worker
  must see them at the same absolute path (a shared filesystem; see
  docs/sweeps.md).

A run is a pure function of its task, so the results are the same, bit for
bit, whichever way they ran. One progress bar (tqdm) counts the runs as they
finish, on stderr, and only when stderr is a terminal.

A worker keeps the trials it has read (:func:`trial_inputs`), so a sweep that
runs one bag many times reads it once per worker; a forked worker starts with
those its parent had read, so a sweep that reads its bags before its first
map reads them once in all.
"""

from __future__ import annotations

import functools
import gc
import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from . import topics as T
from .bagio import read_topics
from .replay import check_inputs

# CPython 3.12 starts with some of its own objects frozen (375 on 3.12.1; none on 3.11 or
# 3.13): those are nobody's to keep, so a count up to this one is taken as nothing frozen.
_FROZEN_BY_PYTHON = gc.get_freeze_count()


def _lock_arrays(inputs: dict) -> dict:
    """Make the cached columns read-only: a run that wrote into them would change the next."""
    for cols in inputs.values():
        for values in cols.values():
            values.flags.writeable = False
    return inputs


@functools.lru_cache(maxsize=16)
def _cached(path: str, _version: tuple) -> tuple[dict, float]:
    inputs = read_topics(Path(path), T.REQUIRED_INPUTS)
    return _lock_arrays(inputs), check_inputs(Path(path), inputs)


def trial_inputs(bag: str | Path) -> tuple[dict, float]:
    """The graph's input topics of ``bag`` (read-only arrays) and its sample period [s].

    Read once per process and kept; read again if the bag's files change.
    Raises :class:`~ergoskel_runtime.bagio.BagError` as ``read_topics`` does.
    """
    path = Path(bag).absolute()
    files = sorted(path.iterdir()) if path.is_dir() else [path]
    version = tuple((f.name, f.stat().st_mtime_ns, f.stat().st_size) for f in files
                    if f.is_file())
    return _cached(str(path), version)


def _start_method():
    """Fork where that is safe: the workers start with the stack imported. Forking a process
    that runs other threads (a Dask client's, say) can deadlock the child on a lock one of
    them held, so then the workers start fresh from a fork server (or spawn)."""
    methods = multiprocessing.get_all_start_methods()
    if 'fork' in methods and threading.active_count() == 1:
        return multiprocessing.get_context('fork')
    return multiprocessing.get_context('forkserver' if 'forkserver' in methods else 'spawn')


def _one_blas_thread() -> None:
    """Each pool worker runs one thread. OpenBLAS would otherwise start a thread per core
    in every worker, whose busy-waiting after each call takes the cores the other workers
    need (Dask's workers get the same from OPENBLAS_NUM_THREADS=1 and the like)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)


def _show_bar() -> bool:
    return sys.stderr.isatty()


class Runner:
    """Where a sweep's runs go; a context manager that keeps its pool or client open.

    ``jobs``: worker processes on this machine (default every core, 1 = serial
    in this process). ``scheduler``: address of a dask.distributed scheduler
    (``tcp://host:8786``); the cluster then decides the parallelism and
    ``jobs`` must be left unset. One progress bar, labelled ``desc``, counts
    the runs of every :meth:`map` made in the with-block.
    """

    def __init__(self, jobs: int | None = None, scheduler: str | None = None,
                 desc: str = 'runs') -> None:
        if jobs is not None and scheduler is not None:
            raise ValueError('give --jobs or --scheduler, not both: on a cluster the workers '
                             'decide the parallelism')
        if jobs is not None and jobs < 1:
            raise ValueError(f'--jobs {jobs}: must be at least 1')
        self.jobs = jobs or os.cpu_count() or 1
        self.scheduler = scheduler
        self.desc = desc
        self._open = False
        self._pool = None
        self._client = None
        self._bar = None
        self._froze = False

    def __enter__(self) -> Runner:
        if self.scheduler is not None:
            self._client = _connect(self.scheduler)
        elif self.jobs > 1:
            # The workers fork from this process. With what it holds frozen, their garbage
            # collector leaves the inherited objects alone rather than write to, so copy,
            # every page that holds one (CPython's gc.freeze advice): a parallel sweep then
            # costs the serial one's CPU (measured: tune's 96 runs 7.4 CPU s, not 7.9).
            # Not if something else froze objects: unfreezing would release theirs too.
            self._froze = gc.get_freeze_count() <= _FROZEN_BY_PYTHON
            if self._froze:
                gc.freeze()
            self._pool = ProcessPoolExecutor(max_workers=self.jobs, mp_context=_start_method(),
                                             initializer=_one_blas_thread)
        self._open = True
        return self

    def __exit__(self, *exc) -> None:
        self._open = False
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            if self._froze:
                gc.unfreeze()
                self._froze = False
        if self._client is not None:
            self._client.close()
            self._client = None

    @property
    def where(self) -> str:
        """Where the runs go, for a report line."""
        if self.scheduler is not None:
            return f'Dask scheduler {self.scheduler}'
        return 'serial, 1 process' if self.jobs == 1 else f'{self.jobs} processes'

    def _more(self, n: int):
        """The bar, grown by ``n`` runs. Made on first use: after the pool has forked, so
        no tqdm thread exists in the parent when it does."""
        if self._bar is None:
            from tqdm import tqdm

            class Bar(tqdm):
                monitor_interval = 0   # no monitor thread left behind to stop the next fork

            self._bar = Bar(total=0, desc=self.desc, disable=not _show_bar())
        self._bar.total += n
        self._bar.refresh()
        return self._bar

    def map(self, fn: Callable, tasks: Sequence) -> list:
        """``[fn(t) for t in tasks]``, run where this runner sends runs; the first error raised.

        ``fn`` must be a module-level function and the tasks picklable.
        """
        if not self._open:
            raise RuntimeError('Runner.map outside its with-block')
        tasks = list(tasks)
        if self._client is not None:
            return self._map_dask(fn, tasks)
        if self._pool is None:
            from threadpoolctl import threadpool_limits

            bar = self._more(len(tasks))
            out = []
            with threadpool_limits(1):   # as the workers run: the same numbers, one core
                for t in tasks:
                    out.append(fn(t))
                    bar.update()
            return out
        futures = [self._pool.submit(fn, t) for t in tasks]   # the first submit forks
        try:
            bar = self._more(len(tasks))
            for f in as_completed(futures):
                f.result()  # the first failure stops the sweep
                bar.update()
            return [f.result() for f in futures]
        except BaseException:
            for f in futures:
                f.cancel()
            raise

    def _map_dask(self, fn, tasks):
        from distributed import as_completed as dask_completed

        futures = self._client.map(fn, tasks, pure=False)
        try:
            bar = self._more(len(tasks))
            for f in dask_completed(futures):
                if f.status == 'error':
                    f.result()  # raises the task's own exception here
                bar.update()
            return self._client.gather(futures)
        finally:
            self._client.cancel(futures)


def _connect(address: str):
    from distributed import Client

    try:
        return Client(address, timeout='10s')
    except (OSError, TimeoutError) as exc:
        raise ValueError(f'--scheduler {address}: no Dask scheduler answered '
                         f'({type(exc).__name__}: {exc})') from None


def run_all(fn: Callable, tasks: Sequence, jobs: int | None = None,
            scheduler: str | None = None, desc: str = 'runs') -> list:
    """One sweep: :meth:`Runner.map` in a runner of its own."""
    with Runner(jobs, scheduler, desc) as runner:
        return runner.map(fn, tasks)
