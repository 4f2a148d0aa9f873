"""``ergoskel replay``: a lift bag through the whole graph, outputs written whole or not at all."""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from ergoskel_common.params import ParamError

from . import topics as T
from .bagio import YAML_LOADER, BagError, Progress, atomic_dir, read_topics, write_bag
from .graph import GraphParams, output_streams, run
from .report import FIGURES, diagnostics, png_bytes, strict_numbers, summarize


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
           progress: Progress | None = None, faults=()) -> dict:
    """Run the graph over ``bag`` and write the output bag, summary and figures to ``out``.

    ``faults`` (:class:`ergoskel_runtime.faults.FaultSpec`) are injected into
    the decoded inputs, which the bag on disk never sees. Returns the summary as written
    (null, that is None, where a number is undefined).
    Raises :class:`BagError` (or ``ParamError``) with the file and the
    problem; ``out`` is then left as it was.
    """
    return replay_signals(bag, out, params, progress, faults)[0]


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


_TAKEN = _SIG = None   # in the figure process: which figures are taken, and the signals


def _figure_process(taken, sig: dict) -> None:
    global _TAKEN, _SIG
    _TAKEN, _SIG = taken, sig   # inherited through the fork: nothing is pickled


def _take(taken, k: int) -> bool:
    """Whether this process takes figure ``k``: none has before it."""
    with taken.get_lock():
        free = not taken[k]
        taken[k] = 1
    return free


def _draw_if_free(k: int) -> bytes | None:
    """In the figure process: figure ``k`` as PNG bytes; None if the replay's own process
    took it."""
    return png_bytes(FIGURES[k][1], _SIG) if _take(_TAKEN, k) else None


class _Figures:
    """The figures of :data:`FIGURES` of ``sig``: a process forked now draws them from the
    first while this process writes the bag, and this one then draws, from the last, any
    but the first that the other has not begun.

    A short trial's bag is written before a figure is drawn, so this process draws one:
    two processes share two cores, where a process a figure made three, each figure slower
    for it. A long trial's figures are both drawn while its bag is written. Forked once the
    signals exist, the other process has them without pickling, and the graph ran without
    copy-on-write faults. Figures come back as PNG bytes and only this process writes, so
    the output is whole or absent. Where fork is not offered every figure is drawn here.
    """

    def __init__(self, stack: contextlib.ExitStack, sig: dict) -> None:
        self._sig, self._futures = sig, []
        if 'fork' not in multiprocessing.get_all_start_methods():
            self._pool = None
            return
        ctx = multiprocessing.get_context('fork')
        self._taken = ctx.Array('b', len(FIGURES))
        self._pool = stack.enter_context(ProcessPoolExecutor(
            max_workers=1, mp_context=ctx, initializer=_figure_process,
            initargs=(self._taken, sig)))
        self._futures = [self._pool.submit(_draw_if_free, k) for k in range(len(FIGURES))]

    def pngs(self) -> dict[str, bytes]:
        """Every figure's PNG bytes, by file name."""
        out = {}
        for k in reversed(range(len(FIGURES))):
            name, draw = FIGURES[k]
            if self._pool is None or (k > 0 and _take(self._taken, k)):
                out[name] = png_bytes(draw, self._sig)
        for (name, _), future in zip(FIGURES, self._futures):
            png = future.result()
            if png is not None:
                out[name] = png
        return {name: out[name] for name, _ in FIGURES}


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
                   progress: Progress | None = None, faults=(), with_figures: bool = True
                   ) -> tuple[dict, dict, dict]:
    """:func:`replay`, returning the summary, every signal, and the bag's clean inputs."""
    from .faults import inject

    bag, out = Path(bag), Path(out)
    params = params or GraphParams()
    with contextlib.ExitStack() as stack:
        inputs = read_topics(bag, T.REQUIRED_INPUTS, progress)
        dt_s = check_inputs(bag, inputs)
        params = at_bag_rate(params, bag, dt_s)
        sensed, schedule = inject(inputs, faults, params)
        sig = run(sensed, params, schedule, plant_joints=inputs[T.JOINT_STATES.name])
        if sig['stamp_ns'].size == 0:
            raise BagError(f'{bag}: no insole sample comes after the first joint state')
        summary = strict_numbers(summarize(sig, params), sig)
        summary['input_gaps'] = input_gaps(inputs, dt_s)
        summary['faults_injected'] = [f.text for f in faults]
        summary['input_provenance'] = input_provenance(bag)
        with atomic_dir(out) as tmp:
            figures = _Figures(stack, sig) if with_figures else None
            summary['messages_written'] = write_bag(tmp / 'bag', sig['stamp_ns'],
                                                    output_streams(sig, params),
                                                    diagnostics(sig), progress)
            pngs = figures.pngs() if figures is not None else {}
            for name, png in pngs.items():
                (tmp / name).write_bytes(png)
            summary['figures'] = list(pngs)
            summary['input_bag'] = str(bag)
            # allow_nan=False: bare NaN is not JSON; strict_numbers() has made every such one null.
            (tmp / 'summary.json').write_text(json.dumps(summary, indent=2, allow_nan=False)
                                              + '\n')
    return summary, sig, inputs
