"""Reading lift bags and writing output bags: rosbag2 MCAP in bulk, numbers via numpy.

A bag is a folder with ``metadata.yaml`` and its MCAP file(s) (rosbag2,
storage ``mcap``). Reading takes the topics asked for and decodes each in one
go (:mod:`.codec`), after :mod:`.mcapfile` has checked the file's CRCs and
structure; then the messages counted per topic must be the counts that
``metadata.yaml`` states. Any problem is one :class:`BagError` line naming
the file. A bag whose writer left out the CRCs is read with one notice, on the
``ergoskel`` logger, that its integrity cannot be checked.

Writing interleaves the topics sample by sample, so the file is in time order
as ``ros2 bag record`` would leave it, and writes ``metadata.yaml`` beside it as
rosbags does. Callers write it inside
:func:`ergoskel_common.outputs.atomic_dir`, so it lands whole or not at all.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np
import yaml
from rosbags.serde import SerdeError

from ergoskel_common.outputs import atomic_dir
from ergoskel_common.refusal import listing, quote

from .codec import FieldError, FixedLayout, LayoutMismatch, get_field
from .mcapfile import (BuiltChunk, ChannelOut, McapError, McapPlan, build_chunk, finish_mcap,
                       plan_mcap, read_mcap)
from .topics import STAMP_FIELDS, TYPESTORE, Topic

Progress = Callable[[str, float], None]
LOG = logging.getLogger('ergoskel')
LIBRARY = 'ergoskel'
SPARSE = 10  # a stream on under a tenth of the ticks is serialized whole (plan_bag)
# libyaml where PyYAML has it: the pure-Python parser and emitter take tens of ms per bag.
YAML_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)


class BagError(Exception):
    """A bag that cannot be used, with the file and the problem in one line of message."""

    def __init__(self, message: str) -> None:
        super().__init__(' '.join(str(message).split()))


def _bag_dir(path: Path) -> Path:
    path = Path(path)
    if path.is_file() and path.suffix == '.mcap' and (path.parent / 'metadata.yaml').is_file():
        return path.parent
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not (path / 'metadata.yaml').is_file():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    return path


def _field(d, key: str, kind, where: Path):
    """``d[key]`` if ``d`` is a mapping holding a ``kind`` there, else a BagError for ``where``."""
    value = d.get(key) if isinstance(d, dict) else None
    if not isinstance(value, kind) or isinstance(value, bool):
        raise BagError(f'{where}: not a rosbag2 metadata file ({key} is missing or not a '
                       f'{kind.__name__ if isinstance(kind, type) else kind[0].__name__})')
    return value


def _metadata(bag: Path) -> dict:
    """The bag's ``metadata.yaml``, checked for what reading relies on."""
    meta_path = bag / 'metadata.yaml'
    try:
        doc = yaml.load(meta_path.read_bytes(), Loader=YAML_LOADER)
    except yaml.YAMLError as exc:
        raise BagError(f'{meta_path}: not a rosbag2 metadata file ({exc})') from None
    except OSError as exc:
        raise BagError(f'{meta_path}: cannot read ({exc.strerror or exc})') from None
    info = _field(doc, 'rosbag2_bagfile_information', dict, meta_path)
    files = _field(info, 'relative_file_paths', list, meta_path)
    counts = {}
    for t in _field(info, 'topics_with_message_count', list, meta_path):
        name = _field(_field(t, 'topic_metadata', dict, meta_path), 'name', str, meta_path)
        counts[name] = counts.get(name, 0) + _field(t, 'message_count', int, meta_path)
    storage = _field(info, 'storage_identifier', str, meta_path)
    compression = info.get('compression_mode') or ''
    total = _field(info, 'message_count', int, meta_path)
    if storage != 'mcap':
        raise BagError(f'{meta_path}: storage {quote(storage)}; ergoskel reads MCAP bags (convert '
                       f'with: ros2 bag convert, or rosbags-convert)')
    if compression:
        raise BagError(f'{meta_path}: compression mode {quote(compression)}; ergoskel reads bags '
                       f'with chunk compression (ros2 bag record --storage mcap)')
    if not files or any(not isinstance(f, str) or Path(f).name != f or f in ('.', '..')
                        for f in files):
        raise BagError(f'{meta_path}: relative_file_paths {files} do not name files in the bag')
    return {'files': files, 'counts': counts, 'total': total}


def stamps_ns(cols: dict, fields: tuple[str, str] = STAMP_FIELDS) -> np.ndarray:
    return cols[fields[0]].astype(np.int64) * 1_000_000_000 + cols[fields[1]].astype(np.int64)


def _decode_each(msgtype: str, raws: Sequence[bytes], paths: Sequence[str]) -> dict:
    """Message-by-message fallback for a topic whose layout varies (slow, rare)."""
    msgs = [TYPESTORE.deserialize_cdr(raw, msgtype) for raw in raws]
    return {p: np.array([get_field(m, p) for m in msgs], dtype=float) for p in paths}


def _decode(topic: Topic, rows: np.ndarray | None, raws: list | None) -> dict:
    paths = (*topic.stamps[0], *topic.fields.values())
    first = bytes(rows[0]) if rows is not None else raws[0]
    layout = FixedLayout.from_raw(TYPESTORE, topic.msgtype, first, paths)
    try:
        return layout.decode(rows if rows is not None else raws)
    except LayoutMismatch:
        return _decode_each(topic.msgtype, [bytes(r) for r in rows] if rows is not None
                            else raws, paths)


def read_topics(path: str | Path, topics: Sequence[Topic], progress: Progress | None = None,
                optional: Sequence[Topic] = ()) -> dict[str, dict[str, np.ndarray]]:
    """Signals of ``topics`` from a bag: ``{topic: {'stamp_ns': ..., signal: ...}}``.

    Messages come in log-time order, as rosbags yields them. Raises
    :class:`BagError` for a missing, damaged or incomplete bag, a missing
    topic, a topic of the wrong type, an empty topic, or messages that do not
    decode or do not carry the fields of this contract. A topic of ``optional``
    that the bag lacks, or has no message of, is left out of the result; one it
    has is checked as the others are.
    """
    bag = _bag_dir(Path(path))
    meta = _metadata(bag)
    want = {t.name: t for t in (*topics, *optional)}
    required = {t.name for t in topics}
    found: dict[str, list] = {}
    counted: dict[str, int] = {}
    notices = []  # said once the bag is read: a refused bag gets its one error line only
    for k, name in enumerate(meta['files']):
        file = bag / name
        if not file.is_file():
            raise BagError(f'{file}: no such file (metadata.yaml lists it)')

        def step(fraction, k=k):
            if progress is not None:
                progress('read', (k + fraction) / len(meta['files']))
        try:
            contents = read_mcap(file, lambda topic: topic in want, step)
        except McapError as exc:
            raise BagError(f'{file}: cannot read bag: {exc}') from None
        except OSError as exc:
            raise BagError(f'{file}: cannot read ({exc.strerror or exc})') from None
        if contents.unchecked:
            notices.append(f'notice: {file}: no CRC on its {", ".join(contents.unchecked)} '
                           f'(written by {contents.library or "an unnamed writer"}): its '
                           f'integrity cannot be checked')
        for ch in contents.channels.values():
            counted[ch.topic] = counted.get(ch.topic, 0) + ch.count
            if ch.topic in want:
                if ch.schema_name != want[ch.topic].msgtype:
                    raise BagError(f'{file}: topic {ch.topic} has type {ch.schema_name}, '
                                   f'expected {want[ch.topic].msgtype}')
                if ch.message_encoding != 'cdr':
                    raise BagError(f'{file}: topic {ch.topic} is encoded '
                                   f'{quote(ch.message_encoding)}, not cdr')
                if ch.count:
                    found.setdefault(ch.topic, []).append(ch)
    meta_path = bag / 'metadata.yaml'
    for name in sorted(set(counted) | set(meta['counts'])):
        if counted.get(name, 0) != meta['counts'].get(name, 0):
            raise BagError(f'{meta_path}: topic {name}: {meta["counts"].get(name, 0)} messages '
                           f'in metadata.yaml, {counted.get(name, 0)} in the bag')
    if sum(counted.values()) != meta['total']:
        raise BagError(f'{meta_path}: {meta["total"]} messages in metadata.yaml, '
                       f'{sum(counted.values())} in the bag')
    missing = sorted(required - set(counted))
    if missing:
        raise BagError(f'{bag}: missing topic(s) {listing(missing)} '
                       f'(it has {listing(sorted(counted)) if counted else "no topics"})')
    out = {}
    for name, topic in want.items():
        if name not in found:
            if name not in required:
                continue
            raise BagError(f'{bag}: topic {name} has no messages')
        parts = found[name]
        try:
            cols = [_decode(topic, ch.rows, ch.raws) for ch in parts]
        except (SerdeError, FieldError) as exc:
            raise BagError(f'{bag}: topic {name}: messages do not decode as the ergoskel '
                           f'contract has them ({exc})') from None
        cols = {p: np.concatenate([c[p] for c in cols]) for p in cols[0]}
        if len(parts) > 1:  # a split bag: in log-time order across its files, as within one
            order = np.argsort(np.concatenate([ch.log_time_ns for ch in parts]), kind='stable')
            cols = {p: v[order] for p, v in cols.items()}
        signals = {'stamp_ns': stamps_ns(cols, topic.stamps[0])}
        signals.update({sig: cols[p] for sig, p in topic.fields.items()})
        out[name] = signals
    for notice in notices:
        LOG.warning('%s', notice)
    return out


@contextlib.contextmanager
def new_bag(out: Path) -> Iterator[Path]:
    """Where a writer that makes its bag folder itself (rosbags names the MCAP file after it)
    writes the new bag ``out``: the bag lands at ``out`` whole, or nothing does."""
    out = Path(out)
    with atomic_dir(out, 'bag folder') as tmp:
        inner = tmp / out.name
        yield inner
        for f in inner.iterdir():
            f.rename(tmp / f.name)
        inner.rmdir()


def _rosbag2_metadata(file: Path, topics: Sequence[tuple[str, str, int]], t0: int, t1: int
                      ) -> dict:
    """``rosbag2_bagfile_information`` as rosbags 0.11 writes it (version 9, no QoS)."""
    count = sum(n for _, _, n in topics)
    return {'rosbag2_bagfile_information': {
        'version': 9, 'storage_identifier': 'mcap', 'relative_file_paths': [file.name],
        'duration': {'nanoseconds': t1 - t0}, 'starting_time': {'nanoseconds_since_epoch': t0},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {'name': name, 'type': msgtype, 'serialization_format': 'cdr',
                                'offered_qos_profiles': [],
                                'type_description_hash': TYPESTORE.hash_rihs01(msgtype)},
             'message_count': n} for name, msgtype, n in topics],
        'compression_format': '', 'compression_mode': '',
        'files': [{'path': file.name, 'starting_time': {'nanoseconds_since_epoch': t0},
                   'duration': {'nanoseconds': t1 - t0}, 'message_count': count}],
        'custom_data': None, 'ros_distro': 'rosbags'}}


def _yaml(data: dict) -> str:
    """Block-style YAML with sorted keys, the text rosbags writes (up to line folding)."""
    return yaml.dump(data, Dumper=_DUMPER, default_flow_style=False)


def _channel(topic: str, msgtype: str, times, order, layout=None, columns=None, raws=None
             ) -> ChannelOut:
    msgdef, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
    encoding = 'ros2idl' if msgdef.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
    return ChannelOut(topic, msgtype, encoding, msgdef.encode(), 'cdr',
                      {'offered_qos_profiles': '[]'}, np.asarray(times, np.int64),
                      np.asarray(order, np.int64), layout, columns, raws)


@dataclasses.dataclass
class BagPlan:
    """A bag laid out, not yet written: :func:`.mcapfile.build_chunk` builds each of
    ``mcap``'s chunks, in any process forked once the plan exists, and :func:`finish_bag`
    writes the folder from them."""

    path: Path
    mcap: McapPlan
    metadata: dict        # metadata.yaml
    count: int            # messages


def plan_bag(path: Path, stamps: np.ndarray,
             streams: Sequence[tuple[Topic, dict, np.ndarray | None]],
             extras: Sequence[tuple[str, str, int, object]] = ()) -> BagPlan:
    """The bag :func:`write_bag` writes at ``path``, laid out. A stream on a mask may give
    its columns over every tick or over the ticks its mask keeps."""
    path = Path(path)
    stamps = np.asarray(stamps, np.int64)
    n = stamps.size
    sec = stamps // 1_000_000_000
    nsec = stamps % 1_000_000_000
    extras = sorted(extras, key=lambda e: e[2])
    slots = len(streams) + len(extras) + 1  # the file order is tick-major, slot within tick
    tick = np.arange(n, dtype=np.int64)
    channels = []
    for k, (topic, signals, mask) in enumerate(streams):
        stamp_paths = [path for pair in topic.stamps for path in pair]
        layout = FixedLayout(TYPESTORE, topic.prototype(), (*stamp_paths,
                                                            *topic.fields.values()))
        keep = slice(None) if mask is None else np.asarray(mask, bool)
        cols = {}
        for sec_path, nsec_path in topic.stamps:
            cols.update({sec_path: sec[keep], nsec_path: nsec[keep]})
        picked = n if mask is None else int(np.count_nonzero(keep))
        cols.update({topic.fields[s]: np.asarray(v, dtype=float)[keep] if len(v) != picked
                     else np.asarray(v, dtype=float) for s, v in signals.items()})
        channel = _channel(topic.name, topic.msgtype, stamps[keep], tick[keep] * slots + k,
                           layout, cols)
        if picked * SPARSE < n:  # few messages: serialized whole here, copied into chunks
            channel.rows, channel.columns = layout.encode(cols), None
        channels.append(channel)
    # The tick an extra is written at: the first whose stamp, or an earlier one's, reaches it.
    reached = np.maximum.accumulate(stamps) if n else stamps
    by_topic: dict[str, list] = {}
    for j, (name, msgtype, t, msg) in enumerate(extras):
        at = int(np.searchsorted(reached, t, side='left'))
        log = int(stamps[at]) if at < n else int(t)
        by_topic.setdefault((name, msgtype), []).append(
            (log, at * slots + len(streams) + j, TYPESTORE.serialize_cdr(msg, msgtype).tobytes()))
    for (name, msgtype), msgs in by_topic.items():
        logs, order, raws = zip(*msgs)
        channels.append(_channel(name, msgtype, logs, order, raws=list(raws)))
    times = np.concatenate([ch.log_time_ns for ch in channels]) if channels else stamps
    t0, t1 = (int(times.min()), int(times.max())) if times.size else (0, 0)
    meta = _rosbag2_metadata(path / f'{path.name}.mcap',
                             [(ch.topic, ch.schema_name, len(ch)) for ch in channels], t0, t1)
    mcap = plan_mcap(channels, {'rosbag2': {'serialized_metadata': _yaml(
        meta['rosbag2_bagfile_information']).strip()}}, LIBRARY)
    return BagPlan(path, mcap, meta, int(sum(len(ch) for ch in channels)))


def finish_bag(plan: BagPlan, chunks: Sequence[BuiltChunk]) -> int:
    """Write the bag folder of ``plan`` from its built chunks; returns the message count."""
    plan.path.mkdir(parents=True)
    finish_mcap(plan.path / f'{plan.path.name}.mcap', plan.mcap, chunks)
    (plan.path / 'metadata.yaml').write_text(_yaml(plan.metadata))
    return plan.count


def write_bag(path: Path, stamps: np.ndarray,
              streams: Sequence[tuple[Topic, dict, np.ndarray | None]],
              extras: Sequence[tuple[str, str, int, object]] = (),
              progress: Progress | None = None) -> int:
    """Write the streams, a message per tick each, and the extra messages; returns the count.

    ``streams`` are (topic, signal columns of ``len(stamps)``, tick mask or
    None for every tick); every message is stamped with its tick's time,
    which is also its log time. ``extras`` are (topic, type, log time, message)
    for sparse topics such as /diagnostics: each goes after the streams of the
    first tick at or after its time, logged at that tick's time (after the
    last tick, at its own time).
    """
    plan = plan_bag(path, stamps, streams, extras)
    chunks = []
    for j in range(plan.mcap.chunk_count):
        chunks.append(build_chunk(plan.mcap, j))
        if progress is not None:
            progress('write', (j + 1) / plan.mcap.chunk_count)
    return finish_bag(plan, chunks)
