"""The bulk MCAP writer and reader against the references: rosbags and the mcap library.

Every message written in bulk is read back by mcap's CRC-validating reader and
by rosbags' Reader and compared with what rosbags itself writes for the same
messages; the bulk reader is compared with rosbags message by message; and
each integrity check fires on the damage it is for, with one line naming the
file, and both numbers where two disagree.
"""

import logging
import struct
import zlib

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import BagError, read_topics, write_bag
from ergoskel_runtime.codec import get_field

N = 4000  # ticks: three chunks of output


@pytest.fixture(scope='module')
def streams():
    """Streams as a replay writes them: every tick, ticks with gaps, and sparse extras."""
    rng = np.random.default_rng(7)
    stamps = 1_767_225_600_000_000_000 + np.arange(N, dtype=np.int64) * 1_000_000
    real = rng.random(N) > 0.05
    out = []
    for topic, mask in ((T.TORQUE_COMMAND, real), (T.MOTOR_JOINT, None), (T.INSOLE_FORCES, real),
                        (T.SAFETY_COMMAND, None)):
        out.append((topic, {s: rng.normal(size=N) for s in topic.fields}, mask))
    extras = [(T.DIAGNOSTICS_TOPIC, T.DIAGNOSTIC_ARRAY, int(stamps[k]) + 300_000,
               T.diagnostic(int(stamps[k]), 2, f'trip {k}', {'k': k})) for k in (3, 900, 3900)]
    extras.append((T.DIAGNOSTICS_TOPIC, T.DIAGNOSTIC_ARRAY, int(stamps[-1]) + 5_000_000,
                   T.diagnostic(int(stamps[-1]) + 5_000_000, 0, 'after the end', {})))
    return stamps, out, extras


def _reference(path, stamps, streams, extras):
    """The same messages, in the same order, written one by one by rosbags (no CRCs)."""
    from ergoskel_runtime.codec import FixedLayout

    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    msgs = []
    for k, (topic, signals, mask) in enumerate(streams):
        layout = FixedLayout(T.TYPESTORE, topic.prototype(),
                             (*T.STAMP_FIELDS, *topic.fields.values()))
        cols = {'header.stamp.sec': stamps // 10**9, 'header.stamp.nanosec': stamps % 10**9}
        cols.update({topic.fields[s]: v for s, v in signals.items()})
        rows = layout.encode(cols)
        for i in range(len(stamps)):
            if mask is None or mask[i]:
                msgs.append((i, k, topic.name, topic.msgtype, int(stamps[i]), bytes(rows[i])))
    for j, (name, msgtype, t, msg) in enumerate(sorted(extras, key=lambda e: e[2])):
        at = int(np.searchsorted(stamps, t))
        log = int(stamps[at]) if at < len(stamps) else t
        msgs.append((at, len(streams) + j, name, msgtype, log,
                     T.TYPESTORE.serialize_cdr(msg, msgtype).tobytes()))
    msgs.sort(key=lambda m: (m[0], m[1]))
    with writer:
        conns = {}
        for *_, name, msgtype, log, raw in msgs:
            if name not in conns:
                conns[name] = writer.add_connection(name, msgtype, typestore=T.TYPESTORE)
            writer.write(conns[name], log, raw)


def _rosbags_messages(bag):
    with Reader(bag) as r:
        return [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in r.messages()]


@pytest.fixture(scope='module')
def written(tmp_path_factory, streams):
    stamps, out, extras = streams
    d = tmp_path_factory.mktemp('bulk')
    count = write_bag(d / 'bulk', stamps, out, extras)
    _reference(d / 'ref', stamps, out, extras)
    return d / 'bulk', d / 'ref', count


def test_bulk_bag_reads_as_rosbags_writes_it(written):
    bulk, ref, count = written
    got, want = _rosbags_messages(bulk), _rosbags_messages(ref)
    assert len(got) == count == len(want) == 2 * N + 2 * int(
        np.count_nonzero(np.random.default_rng(7).random(N) > 0.05)) + 4
    assert got == want
    meta = yaml.safe_load((bulk / 'metadata.yaml').read_text().replace('bulk.mcap', 'x.mcap'))
    assert meta == yaml.safe_load((ref / 'metadata.yaml').read_text().replace('ref.mcap', 'x.mcap'))


def test_mcap_validating_reader_finds_every_crc_and_no_error(written):
    bulk, ref, _ = written
    (f,) = bulk.glob('*.mcap')
    data = f.read_bytes()
    records = list(StreamReader(open(f, 'rb'), validate_crcs=True, emit_chunks=True).records)
    chunks = [r for r in records if type(r).__name__ == 'Chunk']
    assert len(chunks) == 3 and all(c.uncompressed_crc for c in chunks)
    assert next(r for r in records if type(r).__name__ == 'DataEnd').data_section_crc
    footer = records[-1]
    # The summary CRC as the spec defines it: summary through the footer's offsets.
    assert footer.summary_crc == zlib.crc32(data[footer.summary_start:len(data) - 8 - 4])
    with open(f, 'rb') as fh:
        reader = make_reader(fh, validate_crcs=True)
        mine = [(ch.topic, sc.name, m.log_time, bytes(m.data))
                for sc, ch, m in reader.iter_messages(log_time_order=False)]
        summary = reader.get_summary()
    assert mine == [(t, ty, s, raw) for t, ty, s, raw in _rosbags_messages(ref)]
    assert summary.statistics.message_count == len(mine)
    assert {sc.encoding for sc in summary.schemas.values()} == {'ros2msg'}
    assert {ch.message_encoding for ch in summary.channels.values()} == {'cdr'}
    with open(f, 'rb') as fh:
        header = next(iter(StreamReader(fh).records))
    assert header.profile == 'ros2'
    meta = next(r for r in records if type(r).__name__ == 'Metadata')
    assert meta.name == 'rosbag2'
    with open(next(ref.glob('*.mcap')), 'rb') as fh:
        ref_meta = next(iter(make_reader(fh).iter_metadata()))
    assert yaml.safe_load(meta.metadata['serialized_metadata'].replace('bulk.mcap', 'x')) == \
        yaml.safe_load(ref_meta.metadata['serialized_metadata'].replace('ref.mcap', 'x'))


def test_bulk_reader_gives_what_rosbags_decodes(stoop_bag):
    topics = (T.JOINT_STATES, T.INSOLE_VOLTAGE, T.FORCEPLATE_WRENCH)
    got = read_topics(stoop_bag, topics)
    with Reader(stoop_bag) as r:
        conns = [c for c in r.connections if c.topic in {t.name for t in topics}]
        want = {t.name: {s: [] for s in ('stamp_ns', *t.fields)} for t in topics}
        by_name = {t.name: t for t in topics}
        for c, stamp, raw in r.messages(connections=conns):
            msg = T.TYPESTORE.deserialize_cdr(raw, c.msgtype)
            cols = want[c.topic]
            cols['stamp_ns'].append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
            for s, p in by_name[c.topic].fields.items():
                cols[s].append(get_field(msg, p))
    for name, cols in want.items():
        assert len(cols['stamp_ns']) == 7800
        for s, values in cols.items():
            np.testing.assert_array_equal(got[name][s], values, err_msg=f'{name} {s}')


def _patch(bag, offset, new: bytes):
    (f,) = bag.glob('*.mcap')
    data = bytearray(f.read_bytes())
    data[offset:offset + len(new)] = new
    f.write_bytes(bytes(data))
    return f


def _records(bag, kind):
    (f,) = bag.glob('*.mcap')
    data = f.read_bytes()
    out, p = [], 8
    while p < len(data) - 8:
        op, n = struct.unpack_from('<BQ', data, p)
        if op == kind:
            out.append(p)
        p += 9 + n
    return out


def test_a_damaged_chunk_is_named_with_its_time_range(written, tmp_path):
    import shutil
    bag = tmp_path / 'bag'
    shutil.copytree(written[0], bag)
    second = _records(bag, 0x06)[1]
    (f,) = bag.glob('*.mcap')
    crc_at = second + 9 + 24  # start, end, size, then the CRC
    old = struct.unpack_from('<I', f.read_bytes(), crc_at)[0]
    _patch(bag, crc_at, struct.pack('<I', old ^ 1))
    with pytest.raises(BagError) as err:
        read_topics(bag, [T.MOTOR_JOINT])
    text = str(err.value)
    assert text.startswith(str(f)) and '\n' not in text
    assert 'chunk 2 of 3' in text and 'CRC mismatch' in text
    # Its time range as the mcap library reads the chunk, from the first chunk's start.
    with open(written[0] / 'bulk.mcap', 'rb') as fh:
        chunks = [r for r in StreamReader(fh, emit_chunks=True).records
                  if type(r).__name__ == 'Chunk']
    t0 = chunks[0].message_start_time
    assert (f', {(chunks[1].message_start_time - t0) * 1e-9:.3f} s to '
            f'{(chunks[1].message_end_time - t0) * 1e-9:.3f} s)') in text


def test_of_two_damaged_chunks_the_first_is_named(written, tmp_path):
    # The next chunk is unpacked and checked on a thread while this one is parsed: its
    # error must not overtake the one the chunk before it gives.
    import shutil
    bag = tmp_path / 'bag'
    shutil.copytree(written[0], bag)
    first, second = _records(bag, 0x06)[:2]
    (f,) = bag.glob('*.mcap')
    start = struct.unpack_from('<Q', f.read_bytes(), first + 9)[0]
    _patch(bag, first + 9, struct.pack('<Q', start + 17_000_000))  # found when parsed
    crc_at = second + 9 + 24
    old = struct.unpack_from('<I', f.read_bytes(), crc_at)[0]
    _patch(bag, crc_at, struct.pack('<I', old ^ 1))                # found when unpacked
    with pytest.raises(BagError) as err:
        read_topics(bag, [T.MOTOR_JOINT])
    assert 'chunk 1 of 3' in str(err.value) and f'header says {start + 17_000_000} to ' \
        in str(err.value)


def test_no_crc_is_read_with_one_notice(written):
    ref = written[1]
    # A handler of its own on the logger: under colcon test on Jazzy, caplog's root
    # handler did not see the record.
    records = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = records.append
    log = logging.getLogger('ergoskel')
    log.addHandler(handler)
    try:
        got = read_topics(ref, [T.MOTOR_JOINT])
    finally:
        log.removeHandler(handler)
    assert got[T.MOTOR_JOINT.name]['stamp_ns'].size == N
    (rec,) = records
    assert 'integrity cannot be checked' in rec.getMessage() and str(ref) in rec.getMessage()


def test_a_chunk_time_range_that_hides_messages_is_refused(written, tmp_path):
    # rosbags' own reader drops the messages outside an edited range without a word.
    import shutil
    bag = tmp_path / 'ref'
    shutil.copytree(written[1], bag)  # no CRCs: the range check is what catches it
    first = _records(bag, 0x06)[0]
    (f,) = bag.glob('*.mcap')
    start = struct.unpack_from('<Q', f.read_bytes(), first + 9)[0]
    _patch(bag, first + 9, struct.pack('<Q', start + 17_000_000))
    with pytest.raises(BagError) as err:
        read_topics(bag, [T.MOTOR_JOINT])
    assert f'from {start} to ' in str(err.value)
    assert f'header says {start + 17_000_000} to ' in str(err.value)


def test_statistics_that_disagree_name_both_counts(written, tmp_path):
    import shutil
    bag = tmp_path / 'ref'
    shutil.copytree(written[1], bag)
    (stats,) = _records(bag, 0x0B)
    (f,) = bag.glob('*.mcap')
    data = f.read_bytes()
    # message_count u64, schemas u16, channels u32, attachments, metadata, chunks u32,
    # start, end u64, then the per-channel map: u32 length, (u16 id, u64 count) ...
    first_count_at = stats + 9 + 8 + 2 + 4 * 4 + 16 + 4 + 2
    cid = struct.unpack_from('<H', data, first_count_at - 2)[0]
    n = struct.unpack_from('<Q', data, first_count_at)[0]
    _patch(bag, first_count_at, struct.pack('<Q', n - 1))
    with pytest.raises(BagError) as err:
        read_topics(bag, [T.MOTOR_JOINT])
    with Reader(written[1]) as r:
        topic = next(c.topic for c in r.connections if c.id == cid)
    assert f'topic {topic}: {n - 1} messages in the statistics, {n} in the data' in str(err.value)


def test_metadata_yaml_counts_must_match(written, tmp_path):
    import shutil
    bag = tmp_path / 'bulk'
    shutil.copytree(written[0], bag)
    meta = (bag / 'metadata.yaml').read_text()
    n = N
    assert f'message_count: {n}\n' in meta
    (bag / 'metadata.yaml').write_text(meta.replace(f'message_count: {n}\n',
                                                    f'message_count: {n + 1}\n', 1))
    with pytest.raises(BagError) as err:
        read_topics(bag, [T.MOTOR_JOINT])
    assert f': {n + 1} messages in metadata.yaml, {n} in the bag' in str(err.value)
    assert str(bag / 'metadata.yaml') in str(err.value)


def test_messages_that_do_not_decode_are_one_bag_error(tmp_path):
    # A CDR header and then a string length that runs past the message: rosbags' SerdeError.
    bag = tmp_path / 'bad'
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        c = writer.add_connection(T.JOINT_STATES.name, T.JOINT_STATES.msgtype,
                                  typestore=T.TYPESTORE)
        for k in range(3):
            writer.write(c, k + 1, b'\x00\x01\x00\x00' + b'\x00' * 8 + b'\xff\xff\xff\x7f')
    with pytest.raises(BagError) as err:
        read_topics(bag, [T.JOINT_STATES])
    assert 'do not decode' in str(err.value) and str(bag) in str(err.value)


def test_a_split_bag_reads_in_time_order_whatever_its_file_order(stoop_bag, tmp_path):
    import shutil
    cols = read_topics(stoop_bag, [T.JOINT_STATES])[T.JOINT_STATES.name]
    stamps = cols['stamp_ns']
    sig = {k: v for k, v in cols.items() if k != 'stamp_ns'}
    for name, part in (('a', slice(0, 4000)), ('b', slice(4000, None))):
        write_bag(tmp_path / name, stamps[part],
                  [(T.JOINT_STATES, {k: v[part] for k, v in sig.items()}, None)])
    bag = tmp_path / 'bag'
    bag.mkdir()
    for name in 'ab':
        shutil.copy(tmp_path / name / f'{name}.mcap', bag)
    meta = yaml.safe_load((tmp_path / 'a' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    info['relative_file_paths'] = ['b.mcap', 'a.mcap']
    info['message_count'] = info['topics_with_message_count'][0]['message_count'] = 7800
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    got = read_topics(bag, [T.JOINT_STATES])[T.JOINT_STATES.name]
    np.testing.assert_array_equal(got['stamp_ns'], stamps)
    np.testing.assert_array_equal(got['hip_flexion_rad'], sig['hip_flexion_rad'])
