"""``ergoskel replay``: a lift bag through the whole graph, outputs written whole or not at all."""

from __future__ import annotations

import contextlib
import io
import json
import math
import multiprocessing
import threading
from pathlib import Path

import numpy as np
import yaml

from ergoskel_common.params import ParamError

from . import topics as T
from .bagio import BagError, Progress, atomic_dir, read_topics, write_bag
from .graph import GraphParams, output_streams, run
from .report import FIGURES, diagnostics, strict_numbers, summarize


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


def _draw_when_sent(figure, data, result) -> None:
    """In a forked process: build and prime ``figure`` now, draw the signals that come on
    ``data``, send (True, its PNG bytes) or (False, the exception) on ``result``."""
    try:
        drawing = figure()
        drawing.prime()
        sig = data.recv()
        answer = True, drawing.save(sig, io.BytesIO()).getvalue()
    except EOFError:
        return   # the replay stopped before its graph ran through: nothing to draw
    except Exception as e:  # noqa: BLE001 - raised again in the replay's own process
        answer = False, e
    with contextlib.suppress(OSError):   # the replay may have stopped meanwhile
        result.send(answer)


class _Forked:
    """One figure in a forked process of its own, built and primed (most of its cost) while
    this process runs the graph; :meth:`draw` sends it the signals it draws. Only the
    replay's own process writes files, so its output is whole or absent."""

    def __init__(self, figure) -> None:
        ctx = multiprocessing.get_context('fork')
        self.figure = figure
        self._answered = False
        data, self._data = ctx.Pipe(duplex=False)
        self._result, result = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_draw_when_sent, args=(figure, data, result),
                                 daemon=True)
        self._proc.start()
        data.close()
        result.close()

    def draw(self, sig: dict) -> None:
        """Sent from a thread: a pipe holds 64 KiB, and this process writes the bag while
        the figure finishes priming, rather than wait for it to read."""
        threading.Thread(target=self._send, args=({k: sig[k] for k in self.figure.signals},),
                         daemon=True).start()

    def _send(self, sig: dict) -> None:
        with contextlib.suppress(OSError):   # it ended before the data came: png() says how
            self._data.send(sig)

    def png(self) -> bytes:
        try:
            ok, value = self._result.recv()
            self._answered = True
        except EOFError:
            self._proc.join()
            raise RuntimeError(f'the process drawing {self.figure.name} ended '
                               f'(exit code {self._proc.exitcode}) without drawing it') from None
        if not ok:
            raise value
        return value

    def close(self) -> None:
        """Stopped whatever it is doing if it has not answered: its figure is not wanted then,
        and it may never see its pipe end (a sibling forked later holds a copy)."""
        if not self._answered:
            self._proc.terminate()
        self._proc.join()
        self._data.close()
        self._result.close()


class _Here:
    """One figure drawn in this process, when its result is asked for: where fork is not
    offered (spawning a process would cost more than the figure)."""

    def __init__(self, figure) -> None:
        self.figure = figure

    def draw(self, sig: dict) -> None:
        self._sig = sig

    def png(self) -> bytes:
        return self.figure().save(self._sig, io.BytesIO()).getvalue()

    def close(self) -> None:
        pass


@contextlib.contextmanager
def _drawers(with_figures: bool):
    """A drawer per figure of :data:`FIGURES`: each in a forked process of its own."""
    if not with_figures:
        yield []
        return
    forked = 'fork' in multiprocessing.get_all_start_methods()
    drawers = [(_Forked if forked else _Here)(figure) for figure in FIGURES]
    try:
        yield drawers
    finally:
        for d in drawers:
            d.close()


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
        # Each figure builds itself in a process of its own while this one runs the graph,
        # then draws while this one writes the bag. Started once the bag is known good, so a
        # refused bag is not kept waiting for them.
        drawers = stack.enter_context(_drawers(with_figures))
        sensed, schedule = inject(inputs, faults, params)
        sig = run(sensed, params, schedule, plant_joints=inputs[T.JOINT_STATES.name])
        if sig['stamp_ns'].size == 0:
            raise BagError(f'{bag}: no insole sample comes after the first joint state')
        summary = strict_numbers(summarize(sig, params), sig)
        summary['input_gaps'] = input_gaps(inputs, dt_s)
        summary['faults_injected'] = [f.text for f in faults]
        summary['input_provenance'] = input_provenance(bag)
        with atomic_dir(out) as tmp:
            for d in drawers:
                d.draw(sig)
            summary['messages_written'] = write_bag(tmp / 'bag', sig['stamp_ns'],
                                                    output_streams(sig, params),
                                                    diagnostics(sig), progress)
            for d in drawers:
                (tmp / d.figure.name).write_bytes(d.png())
            summary['figures'] = [d.figure.name for d in drawers]
            summary['input_bag'] = str(bag)
            # allow_nan=False: bare NaN is not JSON; strict_numbers() has made every such one null.
            (tmp / 'summary.json').write_text(json.dumps(summary, indent=2, allow_nan=False)
                                              + '\n')
    return summary, sig, inputs
