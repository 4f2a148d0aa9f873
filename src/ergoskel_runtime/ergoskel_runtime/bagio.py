"""Reading lift bags and writing output bags: rosbag2 MCAP via rosbags, numbers via numpy.

Reading takes only the topics asked for, as raw CDR, and decodes each topic
in one go (:mod:`.codec`). Writing goes the other way and interleaves the
topics sample by sample, so the file is in time order as ``ros2 bag record``
would leave it. An output bag is written into a temporary sibling folder and
renamed into place only once it is complete.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

from .codec import FixedLayout, LayoutMismatch, get_field
from .topics import STAMP_FIELDS, TYPESTORE, Topic

Progress = Callable[[str, float], None]


class BagError(Exception):
    """A bag that cannot be used, with the file and the problem in the message."""


def _bag_dir(path: Path) -> Path:
    path = Path(path)
    if path.is_file() and path.suffix == '.mcap' and (path.parent / 'metadata.yaml').is_file():
        return path.parent
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not (path / 'metadata.yaml').is_file():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    return path


def stamps_ns(cols: dict) -> np.ndarray:
    return cols['header.stamp.sec'].astype(np.int64) * 1_000_000_000 + cols[
        'header.stamp.nanosec'].astype(np.int64)


def _decode_each(msgtype: str, raws: list, paths: Sequence[str]) -> dict:
    """Message-by-message fallback for a topic whose layout varies (slow, rare)."""
    msgs = [TYPESTORE.deserialize_cdr(raw, msgtype) for raw in raws]
    return {p: np.array([get_field(m, p) for m in msgs], dtype=float) for p in paths}


def read_topics(path: str | Path, topics: Sequence[Topic], progress: Progress | None = None
                ) -> dict[str, dict[str, np.ndarray]]:
    """Signals of ``topics`` from a bag: ``{topic: {'stamp_ns': ..., signal: ...}}``.

    Raises :class:`BagError` for a missing or unreadable bag, a missing topic,
    a topic of the wrong type, an empty topic, or messages whose fields this
    contract does not find.
    """
    bag = _bag_dir(Path(path))
    want = {t.name: t for t in topics}
    raws: dict[str, list] = {name: [] for name in want}
    try:
        with Reader(bag) as reader:
            conns = {}
            for c in reader.connections:
                if c.topic in want:
                    if c.msgtype != want[c.topic].msgtype:
                        raise BagError(f'{bag}: topic {c.topic} has type {c.msgtype}, '
                                       f'expected {want[c.topic].msgtype}')
                    conns[c.topic] = c
            missing = sorted(set(want) - set(conns))
            if missing:
                has = sorted({c.topic for c in reader.connections}) or ['no topics']
                raise BagError(f'{bag}: missing topic(s) {", ".join(missing)} '
                               f'(it has {", ".join(has)})')
            total = sum(c.msgcount for c in conns.values()) or 1
            step = max(total // 20, 1)
            for k, (c, _, data) in enumerate(reader.messages(connections=list(conns.values()))):
                raws[c.topic].append(data)
                if progress is not None and k % step == 0:
                    progress('read', k / total)
    except BagError:
        raise
    except Exception as exc:  # rosbags raises several types for damaged files
        raise BagError(f'{bag}: cannot read bag ({type(exc).__name__}: {exc})') from exc
    out = {}
    for name, topic in want.items():
        if not raws[name]:
            raise BagError(f'{bag}: topic {name} has no messages')
        paths = (*STAMP_FIELDS, *topic.fields.values())
        try:
            layout = FixedLayout.from_raw(TYPESTORE, topic.msgtype, raws[name][0], paths)
            try:
                cols = layout.decode(raws[name])
            except LayoutMismatch:
                cols = _decode_each(topic.msgtype, raws[name], paths)
        except (ValueError, IndexError, AttributeError, KeyError) as exc:
            raise BagError(f'{bag}: topic {name}: messages do not carry the fields of the '
                           f'ergoskel contract ({exc})') from exc
        signals = {'stamp_ns': stamps_ns(cols)}
        signals.update({sig: cols[p] for sig, p in topic.fields.items()})
        out[name] = signals
    return out


@contextlib.contextmanager
def atomic_dir(final: Path) -> Iterator[Path]:
    """A temporary folder beside ``final``, renamed to it on success, removed on failure.

    ``final`` must not exist, or be an empty folder.
    """
    final = Path(final)
    if final.exists() and (not final.is_dir() or any(final.iterdir())):
        raise BagError(f'{final}: output folder exists and is not empty')
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f'.{final.name}.', suffix='.partial', dir=final.parent))
    try:
        yield tmp
        if final.exists():
            final.rmdir()
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_bag(path: Path, stamps: np.ndarray,
              streams: Sequence[tuple[Topic, dict, np.ndarray | None]],
              extras: Sequence[tuple[str, str, int, object]] = (),
              progress: Progress | None = None) -> int:
    """Write the streams, a message per tick each, and the extra messages; returns the count.

    ``streams`` are (topic, signal columns of ``len(stamps)``, tick mask or
    None for every tick); every message is stamped with its tick's time,
    which is also its log time. ``extras`` are (topic, type, log time, message)
    for sparse topics such as /diagnostics, written in time order among them.
    """
    n = len(stamps)
    sec = stamps // 1_000_000_000
    nsec = stamps % 1_000_000_000
    encoded = []
    for topic, signals, mask in streams:
        layout = FixedLayout(TYPESTORE, topic.prototype(), (*STAMP_FIELDS,
                                                            *topic.fields.values()))
        cols = {'header.stamp.sec': sec, 'header.stamp.nanosec': nsec}
        cols.update({topic.fields[s]: np.asarray(v, dtype=float) for s, v in signals.items()})
        encoded.append((topic, layout.encode(cols), mask))
    extras = sorted(extras, key=lambda e: e[2])
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    count = 0
    with writer:
        always = [(writer.add_connection(t.name, t.msgtype, typestore=TYPESTORE), rows)
                  for t, rows, mask in encoded if mask is None]
        masked = [(writer.add_connection(t.name, t.msgtype, typestore=TYPESTORE), rows, mask)
                  for t, rows, mask in encoded if mask is not None]
        sparse = {}
        for name, msgtype, _, _ in extras:
            if name not in sparse:
                sparse[name] = writer.add_connection(name, msgtype, typestore=TYPESTORE)
        pending = [(t, sparse[name], TYPESTORE.serialize_cdr(msg, msgtype))
                   for name, msgtype, t, msg in extras]
        write = writer.write
        step = max(n // 20, 1)
        for k, t in enumerate(stamps.tolist()):
            for conn, rows in always:
                write(conn, t, rows[k])
            for conn, rows, mask in masked:
                if mask[k]:
                    write(conn, t, rows[k])
                    count += 1
            while pending and pending[0][0] <= t:
                _, conn, raw = pending.pop(0)
                write(conn, t, raw)
                count += 1
            if progress is not None and k % step == 0:
                progress('write', k / n)
        for t, conn, raw in pending:
            write(conn, t, raw)
            count += 1
    return count + n * len(always)


def print_progress(stage: str, fraction: float) -> None:
    """Progress on stderr, for long bags."""
    if not math.isfinite(fraction):
        return
    print(f'\r{stage:>6}: {100 * fraction:5.1f} %', end='', file=sys.stderr, flush=True)
