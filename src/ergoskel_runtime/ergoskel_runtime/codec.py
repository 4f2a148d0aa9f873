"""Whole-topic CDR encoding and decoding with numpy, for messages of a fixed layout.

At 1 kHz a replay handles tens of messages per sample, and serializing or
deserializing each one in Python (about 5-10 us with rosbags) is what a replay
spends its time on. But every message of one topic of a lift bag has the same
layout: the same frame_id, the same joint names, the same point fields; only
stamps and numbers change. So a topic is a 2-D byte array, one row per
message, and each numeric field a column of bytes at a fixed offset.

:class:`FixedLayout` finds those offsets once by serializing a prototype with
rosbags and with one field changed at a time, then reads or writes a field
for all messages in one numpy operation. Decoding checks that every message
has the prototype's length and the prototype's bytes everywhere outside the
numeric fields; a topic that does not (a frame_id that changes, say) raises
:class:`LayoutMismatch` and the caller falls back to rosbags message by
message. Serialization stays rosbags': this module only moves numbers. A
message without a field the caller asks for raises :class:`FieldError`.
Messages are rows of a 2-D uint8 array, as :mod:`.mcapfile` reads and writes them.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Mapping, Sequence

import numpy as np

_FORMATS = {'f8': ('<d', 8, 1234567.891011), 'i4': ('<i', 4, 0x5A3C1234),
            'u4': ('<I', 4, 0x5B3C1235), 'f4': ('<f', 4, 98765.4)}
_SEGMENT = re.compile(r'^(?P<name>[a-z_][a-z0-9_]*)(?:\[(?P<index>\d+)(?::(?P<fmt>f8|f4))?\])?$')
_FLOAT32 = ('float32', 'float')  # a float32 field as rosbags and as rosidl name it


class LayoutMismatch(Exception):
    """A message does not share the prototype's layout."""


class FieldError(Exception):
    """A message does not have a field asked for, or not of a supported kind."""


def _fields(obj) -> dict:
    """Field names of a message, with their types where known: a rosbags one (a dataclass,
    types from ``__msgtype__``'s definition) or an rclpy one (rosidl's public
    ``get_fields_and_field_types``); none for anything else."""
    if hasattr(obj, 'get_fields_and_field_types'):
        return obj.get_fields_and_field_types()
    names = getattr(obj, '__dataclass_fields__', None)
    return dict.fromkeys(names or ())


def _resolve(msg, path: str):
    """(object holding the leaf, leaf name, index or None, byte-array format or None).

    A path is fields joined by dots, each with an optional ``[index]`` into a
    sequence (``transforms[2].transform.translation.x``); the last may read a number
    out of a byte array, ``data[16:f8]``.
    """
    segments = [_SEGMENT.match(part) for part in path.split('.')]
    if not all(segments) or any(m['fmt'] for m in segments[:-1]):
        raise FieldError(f'bad field path {path!r}')
    obj = msg
    for k, m in enumerate(segments):
        name, index, fmt = m['name'], m['index'], m['fmt']
        if name not in _fields(obj):
            raise FieldError(f'{path}: {type(obj).__name__} has no field {name}')
        parent, obj = obj, getattr(obj, name)
        if index is not None:
            end = int(index) + (_FORMATS[fmt][1] if fmt else 1)
            if not hasattr(obj, '__len__') or len(obj) < end:
                raise FieldError(f'{path}: {name} has '
                                 f'{len(obj) if hasattr(obj, "__len__") else "no"}'
                                 f' entries, the field needs {end}')
            if k < len(segments) - 1:
                obj = obj[int(index)]
    return parent, name, index, fmt


def _declared(obj, leaf: str, typestore) -> str | None:
    """The declared type of field ``leaf`` of a message: rclpy's, or the typestore's."""
    types = _fields(obj)
    if types.get(leaf):
        return types[leaf]
    msgtype = getattr(obj, '__msgtype__', None)
    if msgtype is None or typestore is None:
        return None
    for name, (_, kind) in typestore.fielddefs[msgtype][1]:
        if name == leaf and isinstance(kind, tuple) and isinstance(kind[0], str):
            return kind[0]
    return None


def _field_format(msg, path: str, typestore=None) -> str:
    obj, leaf, index, fmt = _resolve(msg, path)
    if fmt:  # a number inside a byte array (PointCloud2.data)
        return fmt
    value = getattr(obj, leaf)
    if index is not None:
        value = value[int(index)]
    if isinstance(value, (float, np.floating)):
        return 'f4' if index is None and _declared(obj, leaf, typestore) in _FLOAT32 else 'f8'
    if leaf == 'nanosec':
        return 'u4'
    if leaf == 'sec':
        return 'i4'
    raise FieldError(f'{path}: only float fields, stamps and byte-array numbers are supported')


def get_field(msg, path: str) -> float:
    """The number at ``path`` of a deserialized message (the slow, general way)."""
    obj, leaf, index, fmt = _resolve(msg, path)
    value = getattr(obj, leaf)
    if fmt:
        start = int(index)
        raw = bytes(value[start:start + _FORMATS[fmt][1]])
        return struct.unpack(_FORMATS[fmt][0], raw)[0]
    return value[int(index)] if index is not None else value


def _set(msg, path: str, value) -> None:
    obj, leaf, index, fmt = _resolve(msg, path)
    if fmt:
        data = getattr(obj, leaf)
        start = int(index)
        size = _FORMATS[fmt][1]
        data[start:start + size] = np.frombuffer(struct.pack(_FORMATS[fmt][0], value), np.uint8)
    elif index is not None:
        getattr(obj, leaf)[int(index)] = value
    else:
        setattr(obj, leaf, value)


class FixedLayout:
    """Byte offsets of numeric fields in one message type with fixed variable parts."""

    def __init__(self, typestore, prototype, paths: Sequence[str]) -> None:
        self.msgtype = prototype.__msgtype__
        self._typestore = typestore
        self.proto = np.frombuffer(bytes(typestore.serialize_cdr(prototype, self.msgtype)),
                                   np.uint8)
        if bytes(self.proto[:2]) != b'\x00\x01':
            raise FieldError('expected little-endian CDR')
        self.fields: dict[str, tuple[int, str]] = {}
        paths = list(dict.fromkeys(paths))
        formats = [_field_format(prototype, path, typestore) for path in paths]
        try:
            self._locate_all(paths, formats)
        except FieldError:  # a sentinel's bytes found twice: look for each field alone
            self.fields = {}
            for path, fmt in zip(paths, formats):
                self._locate_all([path], [fmt])
        mask = np.ones(self.proto.size, dtype=bool)
        for off, fmt in self.fields.values():
            mask[off:off + _FORMATS[fmt][1]] = False
        self._fixed = mask

    def _locate_all(self, paths: Sequence[str], formats: Sequence[str]) -> None:
        """Find ``paths``' offsets from one serialization of the prototype with each field
        set to a sentinel of its own (one serialization, not one per field: a TFMessage has
        a hundred fields); raises FieldError where one cannot be told apart."""
        probe = self._typestore.deserialize_cdr(self.proto.copy(), self.msgtype)
        patterns = []
        for k, (path, fmt) in enumerate(zip(paths, formats)):
            pack, _, sentinel = _FORMATS[fmt]
            value = sentinel + k * (1.5 if fmt == 'f8' else 1)
            _set(probe, path, value)
            patterns.append(struct.pack(pack, value))
        raw = bytes(self._typestore.serialize_cdr(probe, self.msgtype))
        if len(raw) != self.proto.size:
            raise FieldError(f'{paths[0]}: could not locate the field in {self.msgtype}')
        inside = np.zeros(len(raw), dtype=bool)
        for path, fmt, pattern in zip(paths, formats, patterns):
            off = raw.find(pattern)
            if off < 0 or raw.find(pattern, off + 1) >= 0:
                raise FieldError(f'{path}: could not locate the field in {self.msgtype}')
            self.fields[path] = (off, fmt)
            inside[off:off + len(pattern)] = True
        changed = np.frombuffer(raw, np.uint8) != self.proto
        if np.any(changed & ~inside):
            raise FieldError(f'{paths[0]}: could not locate the field in {self.msgtype}')

    @classmethod
    def from_raw(cls, typestore, msgtype: str, raw: bytes, paths: Sequence[str]) -> FixedLayout:
        """Layout taken from one recorded message (its frame_id, names and sizes)."""
        return cls(typestore, typestore.deserialize_cdr(raw, msgtype), paths)

    @property
    def size(self) -> int:
        return int(self.proto.size)

    def decode(self, rows: np.ndarray | Sequence[bytes]) -> dict[str, np.ndarray]:
        """Columns of every field for the messages ``rows`` (n, length); raises LayoutMismatch.

        Messages may carry up to 7 bytes of zero padding after the prototype's
        length: middlewares pad CDR to a word boundary, rosbags does not. A
        sequence of messages must share one length, or it raises LayoutMismatch.
        """
        if not isinstance(rows, np.ndarray):
            length = len(rows[0]) if len(rows) else self.size
            if any(len(r) != length for r in rows):
                raise LayoutMismatch(f'{self.msgtype}: messages differ in length')
            rows = np.frombuffer(b''.join(rows), np.uint8).reshape(len(rows), length)
        n, length = rows.shape
        if not self.size <= length < self.size + 8:
            raise LayoutMismatch(f'{self.msgtype}: messages differ in length')
        if length > self.size and rows[:, self.size:].any():
            raise LayoutMismatch(f'{self.msgtype}: messages run past the prototype')
        rows = rows[:, :self.size]
        if n and not np.array_equal(rows[:, self._fixed],
                                    np.broadcast_to(self.proto[self._fixed],
                                                    (n, int(self._fixed.sum())))):
            raise LayoutMismatch(f'{self.msgtype}: messages differ outside their numbers')
        out = {}
        for path, (off, fmt) in self.fields.items():
            size = _FORMATS[fmt][1]
            out[path] = np.ascontiguousarray(rows[:, off:off + size]).view(
                _FORMATS[fmt][0]).ravel()
        return out

    def encode(self, columns: Mapping[str, np.ndarray]) -> np.ndarray:
        """Serialized messages, one per row of the (n, size) uint8 result.

        Fields not given keep the prototype's value.
        """
        n = len(next(iter(columns.values()))) if columns else 0
        rows = np.empty((n, self.size), np.uint8)
        self.put(rows.reshape(-1), np.arange(n) * self.size, columns)
        return rows

    def put(self, buf: np.ndarray, at: np.ndarray, columns: Mapping[str, np.ndarray],
            pick: np.ndarray | None = None) -> None:
        """Serialize messages straight into the 1-D uint8 ``buf``, one at each byte offset
        of ``at``: message ``pick[i]`` of ``columns`` (default: message ``i``) at ``at[i]``.

        A writer puts them where they go in its file, with no array of the messages between.
        Fields not given keep the prototype's value.
        """
        every_byte(buf, f'V{self.size}')[at] = self.proto.view(f'V{self.size}')[0]
        for path, values in columns.items():
            off, fmt = self.fields[path]
            col = np.asarray(values)
            every_byte(buf, _FORMATS[fmt][0])[at + off] = col if pick is None else col[pick]


def every_byte(buf: np.ndarray, dtype) -> np.ndarray:
    """A view of the 1-D uint8 ``buf`` with one item of ``dtype`` starting at every byte
    (items overlap). Indexing it with byte offsets reads or writes the items there in one
    numpy step.
    """
    dtype = np.dtype(dtype)
    n = len(buf) - dtype.itemsize + 1
    return np.ndarray((max(n, 0),), dtype, buffer=buf, offset=0, strides=(1,))
