"""MCAP files in bulk: chunks built and parsed with numpy, every CRC written and checked.

A replay moves about a hundred thousand messages per ten seconds of trial, and
doing that one Python call per message (rosbags, mcap) is what used to take
its time. Here a topic's messages are serialized straight into a chunk's
bytes, or picked out of them as rows of one uint8 array, by numpy indexing.

What is written (MCAP spec, https://mcap.dev/spec, as ``ros2 bag`` reads it):
profile ``ros2``; schemas and channels at the head of the first chunk and again
in the summary; zstd chunks of about 1 MiB with their uncompressed CRC; one
message index per channel after each chunk; a data-section CRC in DataEnd;
chunk indexes, a metadata index, statistics and summary offsets; a summary CRC
in the footer.

What is checked on reading, before any message is used: the magic at both
ends; every record's length against its container; each chunk's CRC and size;
the data-section and summary CRCs; that each chunk's time range is that of
its messages; that the summary (statistics, chunk indexes, summary offsets)
agrees with what the data section holds. A file whose writer left the CRCs at
zero is read all the same and reported in :attr:`McapContents.unchecked`.
Every problem is a :class:`McapError` with one line of text.
"""

from __future__ import annotations

import dataclasses
import struct
import zlib
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import zstandard

from ergoskel_common.refusal import quote

from .codec import FixedLayout, every_byte

MAGIC = b'\x89MCAP0\r\n'
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX, CHUNK_INDEX = 1, 2, 3, 4, 5, 6, 7, 8
ATTACHMENT, ATTACHMENT_INDEX, STATISTICS, METADATA, METADATA_INDEX = 9, 10, 11, 12, 13
SUMMARY_OFFSET, DATA_END = 14, 15
CHUNK_BYTES = 1 << 20   # the chunk size rosbags and the ros2 mcap plugin default to
MESSAGE_HEAD = 31       # opcode, length, channel id, sequence, log time, publish time
FOOTER_BYTES = 1 + 8 + 20
ZSTD_LEVEL = 1          # a fifth larger than level 3, half the time
MAX_CHUNK_BYTES = 1 << 30  # a damaged size field must not make the reader allocate more


class McapError(Exception):
    """A file that is not a sound MCAP file; the message is the problem, in one line."""


# --- little-endian primitives ------------------------------------------------------------------

def _str(s: str) -> bytes:
    b = s.encode()
    return struct.pack('<I', len(b)) + b


def _map(d: dict) -> bytes:
    body = b''.join(_str(k) + _str(v) for k, v in d.items())
    return struct.pack('<I', len(body)) + body


def record(op: int, body: bytes) -> bytes:
    return struct.pack('<BQ', op, len(body)) + body


class _Fields:
    """Reads the fields of one record body; running off its end is a McapError."""

    def __init__(self, buf, start: int, end: int, what: str) -> None:
        self.buf, self.pos, self.end, self.what = buf, start, end, what

    def _take(self, n: int) -> int:
        p = self.pos
        if n < 0 or p + n > self.end:
            raise McapError(f'{self.what} is shorter than its fields')
        self.pos = p + n
        return p

    def u(self, fmt: str):
        return struct.unpack_from('<' + fmt, self.buf, self._take(struct.calcsize('<' + fmt)))[0]

    def raw(self, n: int) -> bytes:
        p = self._take(n)
        return bytes(self.buf[p:p + n])

    def string(self) -> str:
        try:
            return self.raw(self.u('I')).decode()
        except UnicodeDecodeError:
            raise McapError(f'{self.what} has a string that is not UTF-8') from None

    def strmap(self) -> dict:
        n = self.u('I')
        end = self.pos + n
        if end > self.end:
            raise McapError(f'{self.what} is shorter than its fields')
        out = {}
        while self.pos < end:
            k = self.string()
            out[k] = self.string()
        if self.pos != end:
            raise McapError(f'{self.what} has a map that overruns its length')
        return out


# --- writing -----------------------------------------------------------------------------------

@dataclasses.dataclass
class ChannelOut:
    """One channel to write: its messages as columns of one layout, or a list (any size).

    ``log_time_ns`` is also each message's publish time; ``order`` is a key
    per message giving its place in the file (smaller first, unique overall).
    ``layout`` (a :class:`.codec.FixedLayout`: ``size`` bytes a message, and
    ``put``) serializes ``columns`` where the messages go; or, given ``rows`` (the
    messages already serialized in that layout, one per row of a uint8 array), each
    chunk copies its messages' rows in one step: for a channel of few messages with
    many fields, which would otherwise cost a numpy step per field in every chunk.
    """

    topic: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str
    metadata: dict
    log_time_ns: np.ndarray
    order: np.ndarray
    layout: FixedLayout | None = None
    columns: dict[str, np.ndarray] | None = None
    raws: Sequence[bytes] | None = None
    rows: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.log_time_ns.size)

    def sizes(self) -> np.ndarray:
        if self.layout is not None:
            return np.full(len(self), self.layout.size, np.int64)
        return np.array([len(r) for r in self.raws], np.int64)


def _put_messages(buf: np.ndarray, at: np.ndarray, cid: int, ch: ChannelOut,
                  pick: np.ndarray) -> None:
    """Message records of channel ``cid`` at byte offsets ``at`` of ``buf``, field by field:
    its messages ``pick``.

    Each field goes in with one numpy assignment at its offset in every record.
    """
    buf[at] = MESSAGE
    every_byte(buf, '<u8')[at + 1] = 22 + ch.layout.size
    every_byte(buf, '<u2')[at + 9] = cid
    every_byte(buf, '<u4')[at + 11] = 0
    log_ns = ch.log_time_ns[pick]
    every_byte(buf, '<u8')[at + 15] = log_ns
    every_byte(buf, '<u8')[at + 23] = log_ns
    if ch.rows is not None:
        size = ch.layout.size
        every_byte(buf, f'V{size}')[at + MESSAGE_HEAD] = ch.rows.view(f'V{size}')[pick, 0]
    else:
        ch.layout.put(buf, at + MESSAGE_HEAD, ch.columns, pick)


@dataclasses.dataclass
class McapPlan:
    """A file laid out before any chunk is built: its head records, every message's place
    and the chunks' bounds. :func:`build_chunk` builds any chunk from it, in any process
    forked once it exists, and :func:`finish_mcap` writes the file from the chunks."""

    channels: Sequence[ChannelOut]
    metadata: dict[str, dict]
    library: str
    schema_recs: list[bytes]
    channel_recs: list[bytes]
    head_bytes: bytes
    cids: np.ndarray      # per message in file order: channel id,
    index: np.ndarray     # which of its channel's messages,
    times: np.ndarray     # log time,
    starts: np.ndarray    # and first and one-past-last byte in the uncompressed data
    ends: np.ndarray
    bounds: list[int]     # chunk j holds messages bounds[j]:bounds[j + 1]

    @property
    def chunk_count(self) -> int:
        return len(self.bounds) - 1

    def built_bound(self) -> int:
        """At most the bytes every :class:`BuiltChunk` takes, records and indexes: zstd's
        worst case (ZSTD_compressBound), a chunk record's head, and 16 bytes a message
        plus a head a channel in the indexes."""
        size = int(self.ends[-1]) if self.ends.size else len(self.head_bytes)
        per_chunk = 128 + (128 << 10 >> 11) + 32 * len(self.channels)
        return size + (size >> 8) + self.chunk_count * per_chunk + 16 * int(self.cids.size)


@dataclasses.dataclass
class BuiltChunk:
    """One chunk record, compressed, and its message index records (channel id, record);
    bytes, or memoryviews of them where another process left them in shared memory."""

    record: bytes | memoryview
    indexes: list[tuple[int, bytes | memoryview]]
    t0_ns: int
    t1_ns: int
    packed: int           # compressed bytes
    size: int             # uncompressed bytes


def plan_mcap(channels: Sequence[ChannelOut], metadata: dict[str, dict], library: str
              ) -> McapPlan:
    """Lay out ``channels`` (profile ros2) with ``metadata``, written by ``library``."""
    schemas: dict[tuple, int] = {}
    head = []
    for k, ch in enumerate(channels):
        key = (ch.schema_name, ch.schema_encoding, ch.schema_data)
        if key not in schemas:
            schemas[key] = len(schemas) + 1
            head.append(record(SCHEMA, struct.pack('<H', schemas[key]) + _str(ch.schema_name)
                               + _str(ch.schema_encoding) + struct.pack('<I', len(ch.schema_data))
                               + ch.schema_data))
        head.append(record(CHANNEL, struct.pack('<HH', k + 1, schemas[key])
                           + _str(ch.topic) + _str(ch.message_encoding) + _map(ch.metadata)))
    head_bytes = b''.join(head)

    # Every message in file order: which channel, which of its messages, where it starts.
    none = [np.zeros(0, np.int64)]
    cids = np.concatenate([np.full(len(ch), k + 1, np.int64)
                           for k, ch in enumerate(channels)] or none)
    index = np.concatenate([np.arange(len(ch)) for ch in channels] or none)
    keys = np.concatenate([np.asarray(ch.order, np.int64) for ch in channels] or none)
    times = np.concatenate([np.asarray(ch.log_time_ns, np.int64) for ch in channels] or none)
    lengths = np.concatenate([ch.sizes() for ch in channels] or none) + MESSAGE_HEAD
    order = np.argsort(keys, kind='stable')
    cids, index, times, lengths = cids[order], index[order], times[order], lengths[order]
    ends = len(head_bytes) + np.cumsum(lengths)
    # Chunks as rosbags and the ros2 plugin cut them: closed by the message that passes 1 MiB.
    bounds = [0]
    base = 0
    while bounds[-1] < ends.size:
        nxt = int(np.searchsorted(ends, base + CHUNK_BYTES, side='right')) + 1
        bounds.append(min(nxt, ends.size))
        base = int(ends[bounds[-1] - 1])
    return McapPlan(channels, metadata, library,
                    [r for r in head if r[0] == SCHEMA], [r for r in head if r[0] == CHANNEL],
                    head_bytes, cids, index, times, ends - lengths, ends, bounds)


def build_chunk(plan: McapPlan, j: int) -> BuiltChunk:
    """Chunk ``j`` of ``plan``: its messages laid out, compressed, and indexed."""
    a, b = plan.bounds[j], plan.bounds[j + 1]
    cids, times = plan.cids[a:b], plan.times[a:b]
    lo = 0 if j == 0 else int(plan.starts[a])
    hi = int(plan.ends[b - 1]) if b > a else len(plan.head_bytes)
    buf = np.empty(hi - lo, np.uint8)
    if j == 0:
        buf[:len(plan.head_bytes)] = np.frombuffer(plan.head_bytes, np.uint8)
    offs = plan.starts[a:b] - lo
    indexes = []
    for k, ch in enumerate(plan.channels):
        mine = np.nonzero(cids == k + 1)[0]
        if not mine.size:
            continue
        at = offs[mine]
        pick = plan.index[a:b][mine]
        if ch.layout is not None:
            _put_messages(buf, at, k + 1, ch, pick)
        else:
            for o, m in zip(at.tolist(), pick.tolist()):
                t = int(ch.log_time_ns[m])
                r = record(MESSAGE, struct.pack('<HIQQ', k + 1, 0, t, t) + bytes(ch.raws[m]))
                buf[o:o + len(r)] = np.frombuffer(r, np.uint8)
        pairs = np.empty((mine.size, 2), '<u8')
        pairs[:, 0] = times[mine]
        pairs[:, 1] = at
        indexes.append((k + 1, record(MESSAGE_INDEX, struct.pack('<HI', k + 1, pairs.nbytes)
                                      + pairs.tobytes())))
    # zstd and zlib read the array in place.
    packed = zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(buf)
    t0, t1 = (int(times.min()), int(times.max())) if b > a else (0, 0)
    chunk = record(CHUNK, struct.pack('<QQQI', t0, t1, buf.size, zlib.crc32(buf))
                   + _str('zstd') + struct.pack('<Q', len(packed)) + packed)
    return BuiltChunk(chunk, indexes, t0, t1, len(packed), buf.size)


def finish_mcap(path: Path, plan: McapPlan, chunks: Sequence[BuiltChunk]) -> None:
    """Write the new MCAP file ``path`` of ``plan`` from its chunks, with every CRC."""
    out = [MAGIC, record(HEADER, _str('ros2') + _str(plan.library))]
    pos = sum(map(len, out))
    crc = zlib.crc32(b''.join(out))
    chunk_index = []
    for c in chunks:
        chunk_start = pos
        pieces = [c.record]
        pos += len(c.record)
        index_offsets = b''
        for cid, rec in c.indexes:
            index_offsets += struct.pack('<HQ', cid, pos)
            pieces.append(rec)
            pos += len(rec)
        chunk_index.append(record(CHUNK_INDEX, struct.pack('<QQQQ', c.t0_ns, c.t1_ns,
                                                           chunk_start, len(c.record))
                                  + struct.pack('<I', len(index_offsets)) + index_offsets
                                  + struct.pack('<Q', pos - chunk_start - len(c.record))
                                  + _str('zstd') + struct.pack('<QQ', c.packed, c.size)))
        for p in pieces:
            crc = zlib.crc32(p, crc)
        out.extend(pieces)

    meta_index = []
    for name, values in plan.metadata.items():
        rec = record(METADATA, _str(name) + _map(values))
        meta_index.append(record(METADATA_INDEX, struct.pack('<QQ', pos, len(rec)) + _str(name)))
        crc = zlib.crc32(rec, crc)
        out.append(rec)
        pos += len(rec)
    out.append(record(DATA_END, struct.pack('<I', crc)))
    pos += len(out[-1])

    summary_start = pos
    summary, groups = [], []
    for op, recs in ((SCHEMA, plan.schema_recs), (CHANNEL, plan.channel_recs),
                     (CHUNK_INDEX, chunk_index), (METADATA_INDEX, meta_index)):
        if recs:
            body = b''.join(recs)
            groups.append(record(SUMMARY_OFFSET, struct.pack('<BQQ', op, pos, len(body))))
            summary.append(body)
            pos += len(body)
    n_channels = len(plan.channels)
    counts = np.bincount(plan.cids, minlength=n_channels + 1)
    per_channel = b''.join(struct.pack('<HQ', k, int(counts[k]))
                           for k in range(1, n_channels + 1))
    times = plan.times
    span = (int(times.min()), int(times.max())) if times.size else (0, 0)
    stats = record(STATISTICS, struct.pack('<QHIIIIQQI', int(counts.sum()), len(plan.schema_recs),
                                           n_channels, 0, len(plan.metadata), plan.chunk_count,
                                           *span, len(per_channel)) + per_channel)
    groups.append(record(SUMMARY_OFFSET, struct.pack('<BQQ', STATISTICS, pos, len(stats))))
    summary.append(stats)
    pos += len(stats)
    summary.extend(groups)
    footer_head = struct.pack('<BQQQ', FOOTER, 20, summary_start, pos)
    summary_crc = zlib.crc32(footer_head, zlib.crc32(b''.join(summary)))
    out.extend(summary)
    out.append(footer_head + struct.pack('<I', summary_crc) + MAGIC)
    with open(path, 'xb') as f:
        f.writelines(out)


# --- reading -----------------------------------------------------------------------------------

@dataclasses.dataclass
class ChannelIn:
    """One channel read: its messages in log-time order (stable, as rosbags yields them)."""

    topic: str
    schema_name: str
    message_encoding: str
    count: int = 0
    log_time_ns: np.ndarray | None = None
    rows: np.ndarray | None = None          # (n, size) uint8 where every message has one size
    raws: list | None = None                # otherwise, one bytes per message


@dataclasses.dataclass
class McapContents:
    library: str
    channels: dict[int, ChannelIn]
    unchecked: list[str]                    # what carries no CRC (empty: everything checked)


def _decompress(compression: str, data: bytes, size: int, what: str) -> bytes:
    """The chunk's records; never more than its ``size`` bytes are made, whatever the data say."""
    if size > MAX_CHUNK_BYTES:
        raise McapError(f'{what} claims {size} bytes uncompressed, more than the '
                        f'{MAX_CHUNK_BYTES} a chunk may have here')
    try:
        if compression == '':
            out = data
        elif compression == 'zstd':
            with zstandard.ZstdDecompressor().stream_reader(data) as stream:
                out = stream.read(size + 1)
        elif compression == 'lz4':
            import lz4.frame
            with lz4.frame.LZ4FrameDecompressor() as lz4d:
                out = lz4d.decompress(data, max_length=size + 1)
        else:
            raise McapError(f'{what} has unsupported compression {quote(compression)}')
    except (zstandard.ZstdError, RuntimeError) as exc:  # lz4.frame raises RuntimeError
        raise McapError(f'{what} does not decompress ({exc})') from None
    if len(out) != size:
        raise McapError(f'{what} decompresses to {"more than " if len(out) > size else ""}'
                        f'{min(len(out), size)} bytes, its header says {size}')
    return out


class _Chunk:
    __slots__ = ('start', 'length', 't0', 't1', 'size', 'crc', 'compression', 'packed', 'hint')


def _unpacked(data: bytes, c: _Chunk, what: str) -> bytes:
    """Chunk ``c``'s records, decompressed and checked against its CRC (where it has one)."""
    p, n_packed = c.packed
    raw = _decompress(c.compression, data[p:p + n_packed], c.size, what)
    if c.crc:
        got = zlib.crc32(raw)
        if got != c.crc:
            raise McapError(f'{what}: CRC mismatch (stored 0x{c.crc:08x}, its data gives '
                            f'0x{got:08x}): the chunk is damaged')
    return raw


def _walk(buf, start: int, end: int, what: str):
    """(opcode, body start, body end) of each record in buf[start:end], in order."""
    unpack = struct.unpack_from
    p = start
    while p < end:
        if p + 9 > end:
            raise McapError(f'{what}: a record header at byte {p} runs past the end')
        op, n = unpack('<BQ', buf, p)
        if n > end - p - 9:
            raise McapError(f'{what}: the record at byte {p} (opcode 0x{op:02x}) is {n} bytes '
                            f'long, past the end at byte {end}')
        yield op, p + 9, p + 9 + n
        p += 9 + n


def _message_starts(buf: bytes, what: str, on_record, hint: np.ndarray) -> np.ndarray:
    """Start offsets of the message records in a chunk's records; others go to ``on_record``.

    This is the record-by-record walk of the chunk, made fast by ``hint``: the
    offsets its message indexes claim. Wherever the walk stands on a claimed
    offset, the run of claimed records that follow one another exactly (each a
    message record, whose end is the next one's start) is taken in one numpy
    step, which is what the walk would have done record by record; anywhere
    else it steps one record. So a wrong or missing index costs speed only.
    """
    arr = np.frombuffer(buf, np.uint8)
    end = len(buf)
    h = np.sort(hint[(hint >= 0) & (hint <= end - MESSAGE_HEAD)])
    h = h[np.append(True, h[1:] != h[:-1])] if h.size else h
    if h.size:
        n = _numbers(arr, h + 1, '<u8')
        ok = (arr[h] == MESSAGE) & (n >= 22) & (n <= end - h - 9)
        h, n = h[ok], n[ok]
    nxt = h + 9 + n if h.size else h
    breaks = np.nonzero(nxt[:-1] != h[1:])[0] if h.size else h
    run_end = np.repeat(np.append(breaks, h.size - 1), np.diff(np.concatenate(
        [[0], breaks + 1, [h.size]]))) if h.size else h
    found = []
    unpack = struct.unpack_from
    p = 0
    while p < end:
        k = int(np.searchsorted(h, p)) if h.size else 0
        if k < h.size and h[k] == p:
            j = int(run_end[k])
            found.append(h[k:j + 1])
            p = int(nxt[j])
            continue
        if p + 9 > end:
            raise McapError(f'{what}: a record header at byte {p} runs past the chunk end')
        op, n_rec = unpack('<BQ', buf, p)
        if n_rec > end - p - 9:
            raise McapError(f'{what}: the record at byte {p} (opcode 0x{op:02x}) is {n_rec} '
                            f'bytes long, past the chunk end at byte {end}')
        if op == MESSAGE:
            if n_rec < 22:
                raise McapError(f'{what}: the message record at byte {p} is {n_rec} bytes long, '
                                f'shorter than its header')
            found.append(np.array([p], np.int64))
        else:
            on_record(op, p + 9, p + 9 + n_rec)
        p += 9 + n_rec
    return np.concatenate(found) if found else np.zeros(0, np.int64)


def _numbers(buf, at: np.ndarray, fmt: str) -> np.ndarray:
    """The little-endian numbers of format ``fmt`` at byte offsets ``at`` of ``buf``, as int64."""
    return every_byte(buf, fmt)[at].astype(np.int64)


def _rows(buf, at: np.ndarray, width: int) -> np.ndarray:
    """A copy of the ``width`` bytes at each offset ``at`` of ``buf``, one row each."""
    return every_byte(buf, f'V{width}')[at].view(np.uint8).reshape(at.size, width)


def _kept(arr, starts: np.ndarray, cid: np.ndarray, log: np.ndarray, keep) -> tuple:
    """(channel ids, log times, {channel id: (data sizes, data)}, {channel id: message
    count}) of the messages starting at ``starts`` of ``arr``, the data copied out for the
    channels that ``keep``: one row each where they share a size, else bytes each. The
    records themselves can then go."""
    ids, n_each = np.unique(cid, return_counts=True)
    counts = dict(zip(ids.tolist(), n_each.tolist()))
    kept = {}
    for i in counts:
        if not keep(i):
            continue
        mine = starts[cid == i]
        n = _numbers(arr, mine + 1, '<u8') - 22
        at = mine + MESSAGE_HEAD
        kept[i] = (n, _rows(arr, at, int(n[0])) if np.all(n == n[0]) else
                   [bytes(arr[a:a + k]) for a, k in zip(at.tolist(), n.tolist())])
    return cid, log, kept, counts


def _seconds(t_ns: int, t0_ns: int) -> str:
    return f'{(t_ns - t0_ns) * 1e-9:.3f} s'


def read_mcap(path: Path, wanted: Callable[[str], bool],
              progress: Callable[[float], None] | None = None) -> McapContents:
    """Every channel of the MCAP file at ``path``, the messages of ``wanted`` topics decoded.

    Raises :class:`McapError` for anything the module docstring lists.
    """
    data = Path(path).read_bytes()
    size = len(data)
    if size < 2 * len(MAGIC) + FOOTER_BYTES or data[:8] != MAGIC:
        raise McapError('not an MCAP file (no MCAP magic at its start)')
    if data[-8:] != MAGIC:
        raise McapError('no MCAP magic at its end: the file is truncated or was never closed')
    footer_at = size - 8 - FOOTER_BYTES
    op, n, summary_start, summary_offset_start, summary_crc = struct.unpack_from(
        '<BQQQI', data, footer_at)
    if op != FOOTER or n != 20:
        raise McapError(f'no footer record at byte {footer_at}')

    schemas: dict[int, tuple] = {}
    channels: dict[int, ChannelIn] = {}
    library = ''
    unchecked: list[str] = []

    def define(buf, op, a, b, where):
        f = _Fields(buf, a, b, where)
        if op == SCHEMA:
            sid = f.u('H')
            value = (f.string(), f.string(), f.raw(f.u('I')))
            if schemas.setdefault(sid, value) != value:
                raise McapError(f'{where}: schema {sid} is defined twice, differently')
        elif op == CHANNEL:
            cid, sid = f.u('H'), f.u('H')
            topic, encoding, _ = f.string(), f.string(), f.strmap()
            if sid not in schemas:
                raise McapError(f'{where}: channel {cid} ({topic}) names schema {sid}, '
                                f'which is not defined before it')
            ch = channels.setdefault(cid, ChannelIn(topic, schemas[sid][0], encoding))
            if (ch.topic, ch.schema_name, ch.message_encoding) != (topic, schemas[sid][0],
                                                                  encoding):
                raise McapError(f'{where}: channel {cid} is defined twice, differently')

    chunks: list[_Chunk] = []
    top_messages: list[int] = []
    msg_index_at: dict[int, int] = {}   # file offset of each message index record -> channel
    data_end_at = None
    data_crc = 0
    for op, a, b in _walk(data, 8, footer_at, 'file'):
        where = f'record at byte {a - 9}'
        if a == 17:
            if op != HEADER:
                raise McapError(f'the first record (opcode 0x{op:02x}) is not a header')
            f = _Fields(data, a, b, 'the header')
            profile, library = f.string(), f.string()
            if profile != 'ros2':
                raise McapError(f'profile {quote(profile)}, not a ROS 2 bag (profile ros2)')
        elif op in (SCHEMA, CHANNEL):
            define(data, op, a, b, where)
        elif op == MESSAGE:
            top_messages.append(a - 9)
        elif op == CHUNK:
            f = _Fields(data, a, b, f'the chunk at byte {a - 9}')
            c = _Chunk()
            c.start, c.length = a - 9, b - a + 9
            c.t0, c.t1, c.size, c.crc = f.u('Q'), f.u('Q'), f.u('Q'), f.u('I')
            c.compression = f.string()
            n_packed = f.u('Q')
            p = f._take(n_packed)
            if f.pos != b:
                raise McapError(f'the chunk at byte {c.start}: its data ends at byte {f.pos}, '
                                f'its record at byte {b}')
            c.packed = (p, n_packed)
            c.hint = []
            chunks.append(c)
        elif op == MESSAGE_INDEX:
            msg_index_at[a - 9] = struct.unpack_from('<H', data, a)[0] if b - a >= 2 else -1
            if chunks and b - a >= 6 and struct.unpack_from('<I', data, a + 2)[0] == b - a - 6 \
                    and (b - a - 6) % 16 == 0:  # a hint to the walk only, so no error
                pairs = np.frombuffer(data, '<u8', count=(b - a - 6) // 8, offset=a + 6)
                chunks[-1].hint.append(pairs[1::2].astype(np.int64))
        elif op == DATA_END:
            if b - a != 4:
                raise McapError(f'the data-end record at byte {a - 9} is {b - a} bytes, not 4')
            data_end_at = a - 9
            data_crc = struct.unpack_from('<I', data, a)[0]
            break
        elif op in (FOOTER, CHUNK_INDEX, STATISTICS, SUMMARY_OFFSET):
            raise McapError(f'a summary record (opcode 0x{op:02x}) at byte {a - 9}, before the '
                            f'data-end record')
    if data_end_at is None:
        raise McapError('no data-end record: the file is truncated or damaged')
    summary_at = data_end_at + 13

    def keep(cid):  # a channel not yet defined may be defined later, and be wanted
        return cid not in channels or wanted(channels[cid].topic)

    # Chunks: CRC, size, records, time range. A thread unpacks the next chunk (zstd and
    # zlib let go of the GIL) while this one is parsed, and computes the data-section CRC.
    views = []
    t_first = min((c.t0 for c in chunks), default=0)
    whats = [f'chunk {j + 1} of {len(chunks)} (byte {c.start}, '
             f'{_seconds(c.t0, t_first)} to {_seconds(c.t1, t_first)})'
             for j, c in enumerate(chunks)]
    with ThreadPoolExecutor(max_workers=1) as pool:
        ahead = pool.submit(_unpacked, data, chunks[0], whats[0]) if chunks else None
        data_crc_got = (pool.submit(zlib.crc32, memoryview(data)[:data_end_at]) if data_crc
                        else None)
        for j, c in enumerate(chunks):
            what = whats[j]
            raw = ahead.result()
            if j + 1 < len(chunks):  # one chunk ahead only: the chunks are not all kept
                ahead = pool.submit(_unpacked, data, chunks[j + 1], whats[j + 1])
            if not c.crc and 'chunks' not in unchecked:
                unchecked.append('chunks')

            def inner(op, a, b, what=what, raw=raw):
                if op in (SCHEMA, CHANNEL):
                    define(raw, op, a, b, f'{what}, record at byte {a - 9}')
                elif op not in (METADATA, ATTACHMENT) and op < 0x80:
                    raise McapError(f'{what}: a record of opcode 0x{op:02x} inside the chunk')

            starts = _message_starts(raw, what, inner, np.concatenate(c.hint) if c.hint
                                     else np.zeros(0, np.int64))
            arr = np.frombuffer(raw, np.uint8)
            cid = _numbers(arr, starts + 9, '<u2')
            log = _numbers(arr, starts + 15, '<u8')
            if starts.size and (log.min() != c.t0 or log.max() != c.t1):
                raise McapError(f'{what}: its messages are logged from {log.min()} to '
                                f'{log.max()} ns, its header says {c.t0} to {c.t1} ns')
            views.append(_kept(arr, starts, cid, log, keep))  # the chunk's records go now
            if progress is not None:
                progress((j + 1) / max(len(chunks), 1))
        data_crc_got = data_crc_got.result() if data_crc_got is not None else None
    if top_messages:
        arr = np.frombuffer(data, np.uint8)
        starts = np.array(top_messages, np.int64)
        views.append(_kept(arr, starts, _numbers(arr, starts + 9, '<u2'),
                           _numbers(arr, starts + 15, '<u8'), keep))

    # After the chunks, which name where the damage is; this catches it anywhere else.
    if data_crc:
        if data_crc_got != data_crc:
            raise McapError(f'data-section CRC mismatch (stored 0x{data_crc:08x}, bytes give '
                            f'0x{data_crc_got:08x}): the file is damaged outside its chunks\' '
                            f'data')
    else:
        unchecked.append('data section')
    _check_summary(data, summary_at, footer_at, summary_start, summary_offset_start,
                   summary_crc, unchecked)

    # The summary, checked against what the data section holds.
    stats = None
    chunk_index = []
    offsets = {}
    first_of = {}
    for op, a, b in _walk(data, summary_at, footer_at, 'summary'):
        where = f'summary record at byte {a - 9}'
        first_of.setdefault(op, a - 9)
        if op in (SCHEMA, CHANNEL):
            known = set(channels) if op == CHANNEL else set(schemas)
            define(data, op, a, b, where)
            if op == CHANNEL and (set(channels) - known):
                raise McapError(f'{where}: channel {max(set(channels) - known)} is in the '
                                f'summary but not in the data')
        elif op == CHUNK_INDEX:
            f = _Fields(data, a, b, where)
            entry = [f.u('Q'), f.u('Q'), f.u('Q'), f.u('Q')]
            n_off = f.u('I')
            ends = f.pos + n_off
            idx = {}
            while f.pos < ends:
                cid = f.u('H')
                idx[cid] = f.u('Q')
            entry += [idx, f.u('Q'), f.string(), f.u('Q'), f.u('Q')]
            chunk_index.append(entry)
        elif op == STATISTICS:
            f = _Fields(data, a, b, where)
            stats = [f.u('Q'), f.u('H'), f.u('I'), f.u('I'), f.u('I'), f.u('I'), f.u('Q'),
                     f.u('Q')]
            n_per = f.u('I')
            ends = f.pos + n_per
            per = {}
            while f.pos < ends:
                cid = f.u('H')
                per[cid] = f.u('Q')
            stats.append(per)
        elif op == SUMMARY_OFFSET:
            f = _Fields(data, a, b, where)
            group = f.u('B')
            offsets[group] = (f.u('Q'), f.u('Q'))
    for op, (start, length) in offsets.items():
        group = [(o, a - 9, b) for o, a, b in _walk(data, summary_at, footer_at, 'summary')
                 if o == op]
        if not group or (group[0][1], group[-1][2] - group[0][1]) != (start, length):
            raise McapError(f'the summary offset of opcode 0x{op:02x} says bytes {start}+{length}, '
                            f'the summary holds them at '
                            + (f'{group[0][1]}+{group[-1][2] - group[0][1]}' if group else
                               'no byte'))

    counts = {cid: 0 for cid in channels}
    for *_, per in views:
        for i, k in per.items():
            if i not in channels:
                raise McapError(f'{k} message(s) on channel {i}, which is never defined')
            counts[i] += k
    for i, k in counts.items():
        channels[i].count = k

    _check_index(chunks, chunk_index, msg_index_at, stats, channels, schemas, views,
                 bool(summary_start))

    for i, ch in channels.items():
        if not wanted(ch.topic) or not ch.count:
            continue
        logs, sizes, pieces = [], [], []
        for cid, log, kept, _ in views:
            if i in kept:
                logs.append(log[cid == i])
                sizes.append(kept[i][0])
                pieces.append(kept[i][1])
        log = np.concatenate(logs)
        n = np.concatenate(sizes)
        in_order = bool(np.all(log[1:] >= log[:-1]))
        order = None if in_order else np.argsort(log, kind='stable')
        ch.log_time_ns = log if in_order else log[order]
        if np.all(n == n[0]) and all(isinstance(p, np.ndarray) for p in pieces):
            rows = np.concatenate(pieces) if len(pieces) > 1 else pieces[0]
            ch.rows = rows if in_order else rows[order]
        else:
            raws = [bytes(r) for p in pieces for r in p]
            ch.raws = raws if in_order else [raws[k] for k in order.tolist()]
    return McapContents(library, channels, unchecked)


def _check_summary(data, summary_at, footer_at, summary_start, summary_offset_start,
                   summary_crc, unchecked) -> None:
    if summary_start not in (0, summary_at) or (summary_start == 0 and summary_at != footer_at):
        raise McapError(f'the footer puts the summary at byte {summary_start}, the data ends '
                        f'at byte {summary_at}')
    if summary_offset_start and not summary_at <= summary_offset_start <= footer_at:
        raise McapError(f'the footer puts the summary offsets at byte {summary_offset_start}, '
                        f'outside the summary (bytes {summary_at} to {footer_at})')
    if summary_crc:
        got = zlib.crc32(memoryview(data)[summary_at:footer_at + 1 + 8 + 16])
        if got != summary_crc:
            raise McapError(f'summary CRC mismatch (stored 0x{summary_crc:08x}, bytes give '
                            f'0x{got:08x}): the file is damaged')
    elif summary_start:
        unchecked.append('summary')


def _check_index(chunks, chunk_index, msg_index_at, stats, channels, schemas, views,
                 has_summary) -> None:
    """The chunk indexes and statistics agree with the chunks and messages found."""
    if has_summary and stats is None:
        raise McapError('the summary has no statistics record')
    if chunk_index or (has_summary and chunks):
        if len(chunk_index) != len(chunks):
            raise McapError(f'the summary indexes {len(chunk_index)} chunk(s), the data holds '
                            f'{len(chunks)}')
        for j, (c, e) in enumerate(zip(chunks, chunk_index)):
            t0, t1, start, length, idx, idx_len, compression, packed, size = e
            mine = (c.t0, c.t1, c.start, c.length, c.compression, c.packed[1], c.size)
            theirs = (t0, t1, start, length, compression, packed, size)
            if mine != theirs:
                raise McapError(f'chunk {j + 1}: its index says (start ns, end ns, byte, length, '
                                f'compression, packed, size) {theirs}, the chunk {mine}')
            for cid, at in idx.items():
                if msg_index_at.get(at) != cid:
                    raise McapError(f'chunk {j + 1}: its index puts the message index of '
                                    f'channel {cid} at byte {at}, where there is none')
    if stats is None:
        return
    total, n_schemas, n_channels, _, _, n_chunks, t0, t1, per = stats
    counted = {cid: ch.count for cid, ch in channels.items()}
    for cid in sorted(set(per) | set(counted)):
        if per.get(cid, 0) != counted.get(cid, 0):
            name = f'topic {channels[cid].topic}' if cid in channels else f'channel {cid}'
            raise McapError(f'{name}: {per.get(cid, 0)} messages in the statistics, '
                            f'{counted.get(cid, 0)} in the data')
    logs = [log for _, log, *_ in views if log.size]
    span = (min(int(x.min()) for x in logs), max(int(x.max()) for x in logs)) if logs else (0, 0)
    checks = [('messages', total, sum(counted.values())), ('chunks', n_chunks, len(chunks)),
              ('channels', n_channels, len(channels)), ('schemas', n_schemas, len(schemas))]
    if logs:  # writers differ in what an empty file's time range is
        checks += [('first log time ns', t0, span[0]), ('last log time ns', t1, span[1])]
    for name, said, found in checks:
        if said != found:
            raise McapError(f'{name}: {said} in the statistics, {found} in the data')
