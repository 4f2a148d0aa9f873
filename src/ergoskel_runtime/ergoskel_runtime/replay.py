"""``ergoskel replay``: a lift bag through the whole graph, outputs written whole or not at all."""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from ergoskel_common.params import ParamError

from . import topics as T
from .bagio import BagError, Progress, atomic_dir, read_topics, write_bag
from .graph import GraphParams, output_streams, run
from .report import FIGURES, diagnostics, png_bytes, pyplot, strict_numbers, summarize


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
        doc = yaml.safe_load((folder / 'metadata.yaml').read_text())
        return (doc['rosbag2_bagfile_information'].get('custom_data') or {}).get(PROVENANCE_KEY)
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return None


@contextlib.contextmanager
def _beside():
    """A pool forked from this one with a process per figure, matplotlib imported in each as
    it starts; threads where fork is not offered (matplotlib's Agg is fine off-thread)."""
    if 'fork' not in multiprocessing.get_all_start_methods():
        with ThreadPoolExecutor(max_workers=len(FIGURES)) as pool:
            yield pool
        return
    with ProcessPoolExecutor(max_workers=len(FIGURES), initializer=pyplot,
                             mp_context=multiprocessing.get_context('fork')) as pool:
        yield pool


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
        # Each figure renders in a process of its own while this one writes the bag, and comes
        # back as PNG bytes: only this process writes, so the output is whole or absent. They
        # import matplotlib while this one runs the graph. Started once the bag is known good,
        # so a refused bag is not kept waiting for that import.
        pool = stack.enter_context(_beside()) if with_figures else None
        if pool is not None:
            pool.submit(int)   # starts the workers (all at once, under fork) now
        sensed, schedule = inject(inputs, faults, params)
        sig = run(sensed, params, schedule, plant_joints=inputs[T.JOINT_STATES.name])
        if sig['stamp_ns'].size == 0:
            raise BagError(f'{bag}: no insole sample comes after the first joint state')
        summary = strict_numbers(summarize(sig, params), sig)
        summary['input_gaps'] = input_gaps(inputs, dt_s)
        summary['faults_injected'] = [f.text for f in faults]
        summary['input_provenance'] = input_provenance(bag)
        with atomic_dir(out) as tmp:
            drawn = [pool.submit(png_bytes, draw, {k: sig[k] for k in names})
                     for _, draw, names in FIGURES] if pool is not None else []
            summary['messages_written'] = write_bag(tmp / 'bag', sig['stamp_ns'],
                                                    output_streams(sig, params),
                                                    diagnostics(sig), progress)
            summary['figures'] = []
            for (name, _, _), png in zip(FIGURES, drawn):
                (tmp / name).write_bytes(png.result())
                summary['figures'].append(name)
            summary['input_bag'] = str(bag)
            # allow_nan=False: bare NaN is not JSON; strict_numbers() has made every such one null.
            (tmp / 'summary.json').write_text(json.dumps(summary, indent=2, allow_nan=False)
                                              + '\n')
    return summary, sig, inputs
