"""A stream's message to and from its CDR bytes in one ``struct`` call, for the 1 kHz path.

rclpy turns every message it takes into a Python object, field by field through
rosidl's checked setters: 12-30 us a message in a loop on these cores, as much as a
node's own work for the sample; ``ergoskel_common.ros_io`` takes streams as bytes and
reads them here instead. (:meth:`Wire.encode` gives the bytes to publish too; the
nodes do not publish them, for the reason docs/ros2.md gives, and the bench's
``--only message`` measures both ways.) But a stream keeps one shape from sample to sample: its frame,
its joint names, its cloud's fields and size stay; only the stamp and the numbers
change. So the bytes are a fixed template with the numbers at fixed offsets.

The template is found, not written: the real serializer (rclpy's in a node, rosbags'
in the tests here) serializes the message, then again with one number at a time set
to a sentinel, and where the bytes moved is that number's place (as
``ergoskel_runtime.codec.FixedLayout`` does for a whole topic with numpy). Between
the numbers lie constant chunks: the CDR header, the frame_id, the names, the
padding. A :class:`Layout` packs or unpacks a whole message as one ``struct.Struct``.

A shape is the message's constant values (strings, other integers, booleans, the
entries of a sequence of messages) and the length of each number sequence. The
numbers are the stamp's two integers (``builtin_interfaces/Time``), every float and
float sequence, and every byte sequence (a cloud's ``data``). A message of another
shape, or a field of another kind (a sequence of messages with numbers in it, a
TFMessage), is not for this module: :meth:`Wire.encode` and :meth:`Wire.decode`
answer None and the caller uses the real serializer, so nothing is ever published
or read wrong, only slower. At most ``Wire.SHAPES`` shapes are kept per type.

This module does not import rclpy: ``ergoskel_common.ros_io`` gives it rclpy's
serializer and rosidl messages; the tests give it rosbags' serializer and messages.
"""

from __future__ import annotations

import array
import copy
import functools
import operator
import struct
from collections.abc import Callable

import numpy as np

# Leaf kinds. A number leaf's struct code is given with it.
_CONST, _INT, _FLOAT, _FLOATS, _BYTES = range(5)
_SENTINEL_INT = 0x5A3C1234
_SENTINEL_FLOAT = 1234567.891011
_SENTINEL_FLOAT32 = 98765.4  # exactly a float32 once rounded to it, and unlike any data


class WireError(Exception):
    """A message type this module cannot lay out: the caller serializes it the slow way."""


def _field_names(obj) -> tuple[str, ...] | None:
    """Field names in declaration (CDR) order of a rosidl message or a rosbags one, or None
    when ``obj`` is not a message."""
    if hasattr(obj, 'get_fields_and_field_types'):
        return tuple(obj.get_fields_and_field_types())
    names = getattr(obj, '__dataclass_fields__', None)
    return tuple(names) if names is not None and hasattr(obj, '__msgtype__') else None


def _leaves(msg, prefix: str = '') -> list[tuple[str, int]]:
    """(dotted path, kind) of every leaf of ``msg`` in CDR order, nested messages flattened."""
    out = []
    for name in _field_names(msg):
        value, path = getattr(msg, name), prefix + name
        if _field_names(value) is not None:
            out += _leaves(value, path + '.')
        elif isinstance(value, bool) or isinstance(value, str):
            out.append((path, _CONST))
        elif isinstance(value, int):
            # The stamp's sec and nanosec are the only integers a stream changes each sample.
            stamp = type(msg).__name__.endswith('Time') and name in ('sec', 'nanosec')
            out.append((path, _INT if stamp else _CONST))
        elif isinstance(value, float):
            out.append((path, _FLOAT))
        elif isinstance(value, (bytes, bytearray)) or _typecode(value) in ('B', 'u1'):
            out.append((path, _BYTES))
        elif _typecode(value) in ('d', 'f', 'f8', 'f4'):
            out.append((path, _FLOATS))
        elif isinstance(value, (list, tuple)):
            if all(isinstance(v, str) for v in value):
                out.append((path, _CONST))
            elif all(_field_names(v) is not None for v in value) and all(
                    kind == _CONST for v in value for _, kind in _leaves(v)):
                out.append((path, _CONST))
            else:
                raise WireError(f'{path}: a sequence with numbers in it')
        else:
            raise WireError(f'{path}: a field of type {type(value).__name__}')
    return out


def _typecode(value) -> str | None:
    if isinstance(value, array.array):
        return value.typecode
    if isinstance(value, np.ndarray):
        return value.dtype.str[1:]
    return None


def _const_key(value):
    """A hashable value of a constant leaf: a sequence of messages by its entries' values."""
    if isinstance(value, (list, tuple)):
        return tuple(v if isinstance(v, str) else _entry_getter(v)(v) for v in value)
    return value


_ENTRY_GETTERS: dict = {}  # message class -> getter of its leaves


def _entry_getter(msg) -> Callable:
    """What gives the values of a message of constant leaves (a PointField) as one tuple."""
    get = _ENTRY_GETTERS.get(type(msg))
    if get is None:
        get = _ENTRY_GETTERS[type(msg)] = operator.attrgetter(
            *(path for path, _ in _leaves(msg)), '__class__')
    return get


class Layout:
    """One shape of one message type: its bytes as constant chunks and numbers.

    ``getter(msg)`` gives every leaf's value in the order of ``leaves``."""

    def __init__(self, msg, leaves, getter: Callable, serialize: Callable) -> None:
        self.prototype = msg
        self.template = bytes(serialize(msg))
        values = getter(msg)
        placed = sorted(self._locate(msg, path, kind, values[k], k, serialize)
                        for k, (path, kind) in enumerate(leaves) if kind != _CONST)
        fmt, pos = '<', 0
        self.ops = []      # (kind, constant bytes or leaf index), in byte order
        self.chunks = []   # (offset, constant bytes): what a message of this shape must have
        self.slots = []    # (kind, first unpacked item, items, setter) of each number
        at = 0
        for off, size, k, code in placed:
            if off < pos:
                raise WireError(f'{leaves[k][0]}: overlaps the field before it')
            if off > pos:
                fmt += f'{off - pos}s'
                self.ops.append((_CONST, self.template[pos:off]))
                self.chunks.append((pos, self.template[pos:off]))
                at += 1
            fmt += code
            kind = leaves[k][1]
            self.ops.append((kind, k))
            n = len(values[k]) if kind == _FLOATS else 1
            self.slots.append((kind, at, n, _setter(leaves[k][0], values[k])))
            at += n
            pos = off + size
        if pos < len(self.template):
            fmt += f'{len(self.template) - pos}s'
            self.ops.append((_CONST, self.template[pos:]))
            self.chunks.append((pos, self.template[pos:]))
        self.struct = struct.Struct(fmt)
        self.size = self.struct.size
        if self.encode(values) != self.template:
            raise WireError(f'{type(msg).__name__}: the layout does not give its bytes back')

    def _locate(self, msg, path: str, kind: int, value, k: int, serialize
                ) -> tuple[int, int, int, str]:
        """(offset, size, k, struct code) of one number leaf, by serializing with it changed."""
        if kind in (_FLOATS, _BYTES) and len(value) == 0:
            return self._empty_offset(msg, path, kind, value, k, serialize)
        if kind == _INT:
            code = 'i' if path.endswith('.sec') or path == 'sec' else 'I'
            items = [_SENTINEL_INT + k]
        elif kind == _FLOAT:
            code = _declared_code(msg, path)
            items = [(_SENTINEL_FLOAT32 if code == 'f' else _SENTINEL_FLOAT) + k]
        elif kind == _FLOATS:
            code = 'd' if _typecode(value) in ('d', 'f8') else 'f'
            base = _SENTINEL_FLOAT32 if code == 'f' else _SENTINEL_FLOAT
            items = [base + 3 * i for i in range(len(value))]
            code = f'{len(value)}{code}'
        else:
            items = [bytes((k * 29 + i * 7 + 101) % 253 + 1 for i in range(len(value)))]
            code = f'{len(value)}s'
        new = _container(value)(items if kind == _FLOATS else items[0]) \
            if kind in (_FLOATS, _BYTES) else items[0]
        moved = _serialized_with(msg, path, new, serialize)
        if len(moved) != len(self.template):
            raise WireError(f'{path}: the message changed length with its value')
        pattern = struct.pack('<' + code, *items)
        diff = [i for i, (a, b) in enumerate(zip(moved, self.template)) if a != b]
        start = moved.find(pattern)
        while start >= 0:
            if not diff or (start <= diff[0] and diff[-1] < start + len(pattern)):
                return start, len(pattern), k, code
            start = moved.find(pattern, start + 1)
        raise WireError(f'{path}: could not find where its value goes')

    def _empty_offset(self, msg, path, kind, value, k, serialize):
        """An empty sequence takes no bytes but its length word, which the bytes of one
        entry put in it change first: its place is the end of that word (rounded to it)."""
        one = _container(value)(b'\x01' if kind == _BYTES else [1.0])
        moved = _serialized_with(msg, path, one, serialize)
        diff = next((i for i, (a, b) in enumerate(zip(moved, self.template)) if a != b), None)
        if diff is None:
            raise WireError(f'{path}: could not find its length')
        code = '0s' if kind == _BYTES else ('0d' if _typecode(value) in ('d', 'f8') else '0f')
        return diff - diff % 4 + 4, 0, k, code

    def encode(self, values) -> bytes:
        """The message's bytes from its leaf values (``getter(msg)``)."""
        args = []
        for kind, x in self.ops:
            if kind == _CONST:
                args.append(x)
            elif kind == _FLOATS:
                args.extend(values[x])
            elif kind == _BYTES:
                args.append(bytes(values[x]))
            else:
                args.append(values[x])
        return self.struct.pack(*args)

    def matches(self, raw) -> bool:
        """``raw`` has this shape: its length (with up to 7 bytes of the middleware's zero
        padding after it) and every constant chunk."""
        if not self.size <= len(raw) < self.size + 8:
            return False
        return all(raw[off:off + len(chunk)] == chunk for off, chunk in self.chunks) and \
            not any(raw[self.size:])

    def decode(self, raw, copier: Callable):
        """A new message from ``raw``, which :meth:`matches`: a copy of the prototype with
        its numbers set."""
        values = self.struct.unpack_from(raw)
        msg = copier(self.prototype)
        for kind, at, n, set_value in self.slots:
            set_value(msg, values[at:at + n] if kind == _FLOATS else values[at])
        return msg


def _parent(msg, path: str):
    parent_path, _, name = path.rpartition('.')
    return (operator.attrgetter(parent_path)(msg) if parent_path else msg), name


def _serialized_with(msg, path: str, value, serialize) -> bytes:
    """``msg`` serialized with the leaf at ``path`` set to ``value`` (on a copy)."""
    probe = copy.deepcopy(msg)
    parent, name = _parent(probe, path)
    setattr(parent, name, value)
    return bytes(serialize(probe))


def _setter(path: str, like) -> Callable:
    """set(msg, value): the leaf at ``path`` given a value of ``like``'s container."""
    parent_path, _, name = path.rpartition('.')
    get_parent = operator.attrgetter(parent_path) if parent_path else (lambda m: m)
    make = _container(like)
    if make is None:
        return lambda msg, v: setattr(get_parent(msg), name, v)
    return lambda msg, v: setattr(get_parent(msg), name, make(v))


def _declared_code(msg, path: str) -> str:
    """'f' for a float field rosidl declares float32, else 'd'. (A rosbags message does not
    say; the stream types of this project have no float32 fields.)"""
    parent, name = _parent(msg, path)
    if hasattr(parent, 'get_fields_and_field_types'):
        return 'f' if parent.get_fields_and_field_types()[name] == 'float' else 'd'
    return 'd'


def _container(value) -> Callable | None:
    """What makes a value of ``value``'s container from numbers or bytes (None: a scalar)."""
    if isinstance(value, array.array):
        return functools.partial(array.array, value.typecode)
    if isinstance(value, np.ndarray):
        dtype = value.dtype
        return lambda v: (np.frombuffer(v, dtype) if isinstance(v, (bytes, bytearray))
                          else np.array(v, dtype)).copy()
    if isinstance(value, (bytes, bytearray)):
        return type(value)
    if isinstance(value, (list, tuple)):
        return list
    return None


class Wire:
    """The layouts of one message type, one per shape seen (at most SHAPES).

    ``serialize(msg) -> bytes``: the real serializer; ``copier(msg)``: a new message whose
    nested messages are its own (a decoded message is one, with its numbers set)."""

    SHAPES = 4

    def __init__(self, serialize: Callable, copier: Callable = copy.deepcopy) -> None:
        self.serialize, self.copier = serialize, copier
        self.leaves = None
        self.getter = None
        self.layouts: dict = {}  # shape key -> Layout, or None for a shape not laid out
        self.unsupported = None  # why this type cannot be laid out, once found

    def _key(self, values) -> tuple:
        return tuple(_const_key(v) if kind == _CONST else len(v) if kind in (_FLOATS, _BYTES)
                     else None for (_, kind), v in zip(self.leaves, values))

    def layout_of(self, msg) -> Layout | None:
        """The layout of ``msg``'s shape, made the first time; None where there is none."""
        if self.unsupported:
            return None
        if self.leaves is None:
            try:
                self.leaves = _leaves(msg)
            except WireError as e:
                self.unsupported = str(e)
                return None
            get = operator.attrgetter(*(path for path, _ in self.leaves))
            self.getter = get if len(self.leaves) > 1 else (lambda m: (get(m),))
        key = self._key(self.getter(msg))
        if key in self.layouts or len(self.layouts) >= self.SHAPES:
            return self.layouts.get(key)
        try:
            layout = Layout(copy.deepcopy(msg), self.leaves, self.getter, self.serialize)
        except WireError:
            layout = None  # this shape goes the serializer's way
        self.layouts[key] = layout
        return layout

    def encode(self, msg) -> bytes | None:
        """``msg``'s CDR bytes, as the serializer gives them; None: use the serializer."""
        layout = self.layout_of(msg)
        if layout is None:
            return None
        try:
            return layout.encode(self.getter(msg))
        except struct.error:  # a value of the wrong type or range: the serializer says why
            return None

    def decode(self, raw):
        """A new message from CDR ``raw`` of a shape seen before; None: use the deserializer,
        then :meth:`learn` what it gave."""
        for layout in self.layouts.values():
            if layout is not None and layout.matches(raw):
                return layout.decode(raw, self.copier)
        return None

    def learn(self, msg, raw) -> None:
        """Keep ``msg``'s shape, deserialized from ``raw``, if its layout gives ``raw`` back
        (a middleware's CDR that the serializer here would write otherwise is not kept)."""
        layout = self.layout_of(msg)
        if layout is not None and not layout.matches(raw):
            self.layouts[self._key(self.getter(msg))] = None
