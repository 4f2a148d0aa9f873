"""``ergoskel replay``: a lift bag through the whole graph, outputs written whole or not at all."""

from __future__ import annotations

import contextlib
import json
import math
import mmap
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from ergoskel_common.outputs import atomic_dir, check_new
from ergoskel_common.params import ParamError

from . import topics as T
from .bagio import (YAML_LOADER, BagError, BagPlan, Progress, finish_bag, plan_bag,
                    read_topics)
from .graph import GraphParams, output_streams, run
from .mcapfile import BuiltChunk, build_chunk
from .report import FIGURES, diagnostics, lift_strip_figure, png_bytes, strict_numbers, \
    summarize
from .view import view_drawing, view_streams


def check_inputs(bag: Path, inputs: dict) -> float:
    """Refuse inputs the graph cannot honestly run on; return the sample period [s]."""
    for topic in T.REQUIRED_INPUTS:
        cols = inputs[topic.name]
        t = cols['stamp_ns']
        if t.size > 1 and np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0)) + 1
            raise BagError(f'{bag}: topic {topic.name}: header stamps do not increase at '
                           f'message {k}')
        for sig, values in cols.items():
            bad = ~np.isfinite(values)
            if np.any(bad):
                k = int(np.argmax(bad))
                raise BagError(f'{bag}: topic {topic.name}: {sig} is not finite at message {k} '
                               f'(t = {(t[k] - t[0]) * 1e-9:.3f} s)')
    t = inputs[T.INSOLE_VOLTAGE.name]['stamp_ns']
    if t.size < 2:
        raise BagError(f'{bag}: topic {T.INSOLE_VOLTAGE.name} has fewer than 2 samples')
    return float(np.median(np.diff(t))) * 1e-9


def replay(bag: str | Path, out: str | Path, params: GraphParams | None = None,
           progress: Progress | None = None, faults=(), with_view: bool = True,
           plant=None) -> dict:
    """Run the graph over ``bag`` and write the output bag, summary and figures to ``out``.

    ``faults`` (:class:`ergoskel_runtime.faults.FaultSpec`) are injected into
    the decoded inputs, which the bag on disk never sees. Returns the summary as written
    (null, that is None, where a number is undefined).
    Raises :class:`BagError` (or ``ParamError``) with the file and the
    problem; ``out`` is then left as it was. ``plant(motor_params)``, if given, makes the
    motor the loop drives (see :func:`graph.run`); it is closed after the run.
    """
    return replay_signals(bag, out, params, progress, faults, with_view=with_view,
                          plant=plant)[0]


def at_bag_rate(params: GraphParams, bag: Path, dt_s: float) -> GraphParams:
    """``params`` at the bag's sample period.

    A period the parameter file sets and the bag contradicts is refused rather
    than replaced: the same file would run the live nodes at the wrong period.
    A setting that the bag's period makes invalid names the bag.
    """
    for name in sorted(params.given):
        node, _, field = name.partition('.')
        set_s = getattr(getattr(params, node), field)
        if field == 'sample_period_s' and not math.isclose(set_s, dt_s, rel_tol=1e-6):
            raise ParamError(f'{params.source}: {name} is {set_s:g} s but {bag} is sampled every '
                             f'{dt_s:g} s ({1.0 / dt_s:g} Hz); the replay runs at the bag\'s '
                             f'period, as the live nodes must: set {dt_s:g} or leave it out')
    try:
        return params.with_sample_period(dt_s)
    except ParamError as exc:
        raise ParamError(f'{bag}: at its {1.0 / dt_s:g} Hz sample rate: {exc}') from None


PROVENANCE_KEY = 'ergoskel.provenance'  # ergoskel_trials.c3d writes it: where inputs came from


def input_provenance(bag: Path) -> str | None:
    """Where the bag's inputs came from, as its maker noted in metadata.yaml (custom_data)."""
    folder = bag.parent if bag.is_file() else bag
    try:
        doc = yaml.load((folder / 'metadata.yaml').read_bytes(), Loader=YAML_LOADER)
        return (doc['rosbag2_bagfile_information'].get('custom_data') or {}).get(PROVENANCE_KEY)
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return None


class _ChunkSpace:
    """Memory shared with the forked process, which leaves there the chunks it builds: only
    where they lie goes through the pipe (a 100 s trial's chunks are 40 MB, and pickling
    them there and back cost more than the other process saved)."""

    MAX_BYTES = 1 << 30  # address space, not memory: only what is written takes pages

    def __init__(self, size: int) -> None:
        try:
            self.mem = mmap.mmap(-1, min(max(size, 1), self.MAX_BYTES))  # anonymous, shared
        except OSError:  # no room to map it (strict overcommit): every chunk is pickled
            self.mem = b''
        self.used = 0                           # in the forked process: bytes filled so far

    def put(self, chunk: BuiltChunk) -> tuple | BuiltChunk:
        """In the forked process: ``chunk``'s records stored here, and where they lie; the
        chunk itself, to be pickled, once the space is full."""
        pieces = (chunk.record, *(rec for _, rec in chunk.indexes))
        if self.used + sum(map(len, pieces)) > len(self.mem):
            self.used = len(self.mem)  # full: the rest go through the pipe, in order
            return chunk
        places = []
        for piece in pieces:
            self.mem[self.used:self.used + len(piece)] = piece
            places.append((self.used, self.used + len(piece)))
            self.used += len(piece)
        return (places, [cid for cid, _ in chunk.indexes], chunk.t0_ns, chunk.t1_ns,
                chunk.packed, chunk.size)

    def get(self, placed: tuple | BuiltChunk) -> BuiltChunk:
        """The chunk :meth:`put` left, its records read in place."""
        if isinstance(placed, BuiltChunk):
            return placed
        places, cids, *rest = placed
        view = memoryview(self.mem)
        record, *indexes = (view[a:b] for a, b in places)
        return BuiltChunk(record, list(zip(cids, indexes)), *rest)


_SHARED = None   # in the helper process: the claims, tasks, signals, bag, chunk space, figures


def _helper_process(taken, tasks, sig: dict, bag: BagPlan, space: _ChunkSpace, figures
                    ) -> None:
    global _SHARED
    # inherited through the fork: nothing is pickled
    _SHARED = taken, tasks, sig, bag, space, figures


def _take(taken, k: int) -> bool:
    """Whether this process takes task ``k``: none has before it."""
    with taken.get_lock():
        free = not taken[k]
        taken[k] = 1
    return free


def _output(task: tuple[str, int], sig: dict, bag: BagPlan, figures) -> bytes | BuiltChunk:
    """One output: a figure as PNG bytes, or one of the bag's chunks built."""
    kind, i = task
    return build_chunk(bag.mcap, i) if kind == 'chunk' else png_bytes(figures[i][1], sig)


def _output_if_free(k: int) -> bytes | tuple | BuiltChunk | None:
    """In the helper process: task ``k``'s output (a chunk left in the chunk space); None if
    the replay's own process took it."""
    taken, tasks, sig, bag, space, figures = _SHARED
    if not _take(taken, k):
        return None
    out = _output(tasks[k], sig, bag, figures)
    return out if tasks[k][0] == 'figure' else space.put(out)


class _Outputs:
    """The figures and the bag's chunks of a run, made by two processes that meet in the
    middle: a process forked now takes the tasks from the first (the first, third, ...
    figure, then the chunks in order), this one from the last (the second, fourth, ...
    figure, then the chunks from the end), each taking the next not yet taken. Figures
    alternate so that neither side starts with all of the indivisible work.

    A short trial's figures cost more than its bag, a long one's less; either way the
    two processes finish together, on two cores, without guessing what each costs.
    Forked once the signals and the bag's plan exist, the other process has them without
    pickling. Outputs come back as bytes and only this process writes, so the output is
    whole or absent. Where fork is not offered, or with no figures, all are made here.
    """

    def __init__(self, stack: contextlib.ExitStack, sig: dict, bag: BagPlan,
                 figures: tuple) -> None:
        self._sig, self._bag, self._figures = sig, bag, figures
        chunks = [('chunk', j) for j in range(bag.mcap.chunk_count)]
        tasks = [('figure', k) for k in range(len(figures))]
        self._tasks = tasks[0::2] + chunks + tasks[1::2][::-1]
        self._futures, self._pool = [], None
        if not tasks or 'fork' not in multiprocessing.get_all_start_methods():
            return
        ctx = multiprocessing.get_context('fork')
        self._taken = ctx.Array('b', len(self._tasks))
        self._space = _ChunkSpace(bag.mcap.built_bound())
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=ctx,
                                         initializer=_helper_process,
                                         initargs=(self._taken, self._tasks, sig, bag,
                                                   self._space, figures))
        self._made = False
        stack.callback(self._shut)
        self._futures = [self._pool.submit(_output_if_free, k) for k in range(len(self._tasks))]

    def _shut(self) -> None:
        """Once every output is made the other process exits unwaited for (7.5 ms). After a
        failure it is waited for: tasks already queued to it still claim in the shared
        array, whose memory the next replay's may reuse."""
        self._pool.shutdown(wait=not self._made, cancel_futures=True)

    def make(self, progress: Progress | None = None) -> tuple[list[BuiltChunk], dict[str, bytes]]:
        """(the bag's chunks in order, every figure's PNG bytes by file name)."""
        done, built = {}, 0
        try:
            for k in reversed(range(len(self._tasks))):
                # The other process takes its tasks in order: once one is its, so are those before.
                if self._pool is not None and (k == 0 or not _take(self._taken, k)):
                    break
                done[k] = _output(self._tasks[k], self._sig, self._bag, self._figures)
                if progress is not None and self._tasks[k][0] == 'chunk':
                    built += 1
                    progress('write', built / self._bag.mcap.chunk_count)
            for k, future in enumerate(self._futures):
                out = future.result()
                if out is not None:
                    done[k] = out if self._tasks[k][0] == 'figure' else self._space.get(out)
        except BaseException:
            if self._pool is not None:  # the other process need not make the rest
                with self._taken.get_lock():
                    self._taken[:] = [1] * len(self._tasks)
            raise
        self._made = True
        if progress is not None:
            progress('write', 1.0)
        chunks = [done[k] for k, (kind, _) in enumerate(self._tasks) if kind == 'chunk']
        made = {i: done[k] for k, (kind, i) in enumerate(self._tasks) if kind == 'figure'}
        pngs = {self._figures[i][0]: made[i] for i in sorted(made)}  # in the figures' order
        return chunks, pngs


def bag_contents(sig: dict, params: GraphParams, with_view: bool = True) -> tuple[list, list]:
    """(streams, extras) of the output bag (:func:`.bagio.plan_bag`): the graph's outputs,
    /diagnostics, and (``with_view``) what a viewer draws."""
    streams, extras = output_streams(sig, params), diagnostics(sig)
    if with_view:
        view, once = view_streams(sig, sig['view'])
        streams, extras = streams + view, extras + once
    return streams, extras


def input_gaps(inputs: dict, dt_s: float) -> list[dict]:
    """Where an input topic misses samples: stamps more than 1.5 sample periods apart.

    Times are seconds from the first insole sample; the supervisor's watchdog
    handles the gaps (see :mod:`.graph`), this only says where they are.
    """
    t0 = int(inputs[T.INSOLE_VOLTAGE.name]['stamp_ns'][0])
    gaps = []
    for topic in T.REQUIRED_INPUTS:
        t = inputs[topic.name]['stamp_ns']
        step = np.diff(t) * 1e-9
        for k in np.nonzero(step > 1.5 * dt_s)[0].tolist():
            gaps.append({'topic': topic.name, 'from_s': (int(t[k]) - t0) * 1e-9,
                         'to_s': (int(t[k + 1]) - t0) * 1e-9,
                         'missing_samples': int(round(step[k] / dt_s)) - 1})
    return sorted(gaps, key=lambda g: g['from_s'])


def replay_signals(bag: str | Path, out: str | Path, params: GraphParams | None = None,
                   progress: Progress | None = None, faults=(), with_figures: bool = True,
                   with_view: bool = True, plant=None) -> tuple[dict, dict, dict]:
    """:func:`replay`, returning the summary, every signal, and the bag's clean inputs;
    ``with_view=False`` leaves out what a viewer draws (the URDF, /tf, the markers, the
    lift strip): the replay as it was before them."""
    from .faults import FaultError, inject

    bag, out = Path(bag), check_new(out, 'output folder')  # before any work
    params = params or GraphParams()
    with contextlib.ExitStack() as stack:
        inputs = read_topics(bag, T.REQUIRED_INPUTS, progress)
        dt_s = check_inputs(bag, inputs)
        params = at_bag_rate(params, bag, dt_s)
        sensed, schedule = inject(inputs, faults, params)
        if plant is None and any(f.kind == 'drive' for f in faults):
            raise FaultError('drive faults need the drive: --drive canopen')
        motor = None
        if plant is not None:
            motor = stack.enter_context(contextlib.closing(plant(params.motor)))
            motor.configure()
            motor.activate()
        sig = run(sensed, params, schedule, plant_joints=inputs[T.JOINT_STATES.name],
                  motor=motor)
        if motor is not None:
            motor.deactivate()
        if sig['stamp_ns'].size == 0:
            raise BagError(f'{bag}: no insole sample comes after the first joint state')
        figures = FIGURES if with_figures else ()
        if with_view:  # for the bag and the report's lift strip
            sig['view'] = view_drawing(sig, params)
        else:
            figures = tuple(f for f in figures if f[1] is not lift_strip_figure)
        summary = strict_numbers(summarize(sig, params), sig)
        summary['input_gaps'] = input_gaps(inputs, dt_s)
        summary['faults_injected'] = [f.text for f in faults]
        summary['input_provenance'] = input_provenance(bag)
        if motor is not None:  # a drive: what it reported, so a faulted run is not silent
            summary['drive_faults'] = [f'{f.kind}: {f}' for f in motor.faults]
        with atomic_dir(out) as tmp:
            bag_plan = plan_bag(tmp / 'bag', sig['stamp_ns'], *bag_contents(sig, params,
                                                                            with_view))
            chunks, pngs = _Outputs(stack, sig, bag_plan, figures).make(progress)
            summary['messages_written'] = finish_bag(bag_plan, chunks)
            for name, png in pngs.items():
                (tmp / name).write_bytes(png)
            summary['figures'] = list(pngs)
            summary['input_bag'] = str(bag)
            # allow_nan=False: bare NaN is not JSON; strict_numbers() has made every such one null.
            (tmp / 'summary.json').write_text(json.dumps(summary, indent=2, allow_nan=False)
                                              + '\n')
    return summary, sig, inputs
