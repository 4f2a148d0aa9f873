"""Typed, range-checked stage parameters shared by the embedded replay and the ROS nodes.

Each stage declares a frozen dataclass whose fields are made with :func:`param`:
the default, its unit, where the number comes from, and its valid range. The
same declaration feeds three consumers:

* ``ergoskel replay --params FILE`` (:func:`build`, through
  :mod:`ergoskel_common.param_file`, which reads the file as ROS does),
* the rclpy nodes, which turn each field into a declared ROS parameter with a
  ``ParameterDescriptor`` (units in the description, a floating-point range),
* the parameter file ``ergoskel_bringup/config/ergoskel.yaml``.

A value out of range, of the wrong type, or inconsistent with its siblings
raises :class:`ParamError` naming the parameter; nothing is half-applied
because every stage config is immutable and rebuilt whole.
"""

from __future__ import annotations

import codecs
import dataclasses
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from .refusal import listing, quote

T = TypeVar('T')


class ParamError(ValueError):
    """A parameter value that the stack refuses, with the reason."""


def param(
    default: Any,
    *,
    unit: str,
    doc: str,
    low: float | None = None,
    high: float | None = None,
    choices: tuple[str, ...] | None = None,
    read_only: bool = False,
) -> Any:
    """Declare a stage parameter (a dataclass field with its metadata).

    ``low``/``high`` bound a float or every element of a float list (inclusive);
    ``choices`` are the values a string may take.
    ``read_only`` marks values whose change mid-run makes no sense (sample
    period, sensor count); the ROS nodes declare them read-only.
    """
    meta = {'unit': unit, 'doc': doc, 'low': low, 'high': high, 'choices': choices,
            'read_only': read_only}
    if isinstance(default, (list, tuple)):
        return dataclasses.field(default=tuple(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


@dataclasses.dataclass(frozen=True)
class ParamInfo:
    """What a node needs to declare one parameter."""

    name: str
    default: Any
    unit: str
    doc: str
    low: float | None
    high: float | None
    choices: tuple[str, ...] | None
    read_only: bool

    @property
    def description(self) -> str:
        return f'{self.doc} [{self.unit}]'


def infos(cls: type) -> list[ParamInfo]:
    """The declared parameters of a stage config class, in field order."""
    out = []
    for f in dataclasses.fields(cls):
        m = f.metadata
        out.append(ParamInfo(f.name, f.default, m['unit'], m['doc'], m['low'], m['high'],
                             m['choices'], m['read_only']))
    return out


def _coerce(info: ParamInfo, value: Any) -> Any:
    """Check one value against its declaration; return it in the declared type."""
    default = info.default
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParamError(f'{info.name}: expected true/false, got {quote(value)}')
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ParamError(f'{info.name}: expected a string, got {quote(value)}')
        if info.choices is not None and value not in info.choices:
            raise ParamError(f'{info.name} must be one of {listing(info.choices)}, '
                             f'got {quote(value)}')
        return value
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)) or isinstance(value, str):
            raise ParamError(f'{info.name}: expected a list of numbers, got {quote(value)}')
        if len(value) != len(default):
            raise ParamError(f'{info.name}: expected {len(default)} numbers, got {len(value)}')
        return tuple(_check_float(info, v) for v in value)
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamError(f'{info.name}: expected an integer, got {quote(value)}')
        _check_range(info, float(value))
        return value
    return _check_float(info, value)


def _check_float(info: ParamInfo, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParamError(f'{info.name}: expected a number, got {quote(value)}')
    value = float(value)
    if not math.isfinite(value):
        raise ParamError(f'{info.name}: must be finite, got {value}')
    _check_range(info, value)
    return value


def _check_range(info: ParamInfo, value: float) -> None:
    if info.low is not None and value < info.low:
        raise ParamError(f'{info.name}: {value} is below its minimum {info.low} {info.unit}')
    if info.high is not None and value > info.high:
        raise ParamError(f'{info.name}: {value} is above its maximum {info.high} {info.unit}')


def build(cls: type[T], values: Mapping[str, Any] | None = None, base: T | None = None) -> T:
    """A validated config of ``cls``: ``base`` (or the defaults) updated with ``values``.

    Unknown names, wrong types, out-of-range values and cross-field
    inconsistencies (the class's ``check`` method) raise :class:`ParamError`.
    """
    values = dict(values or {})
    known = {i.name: i for i in infos(cls)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ParamError(f'unknown parameter(s) {listing(unknown)} for {cls.__name__}; '
                         f'known: {listing(known)}')
    start = base if base is not None else cls()
    merged = {name: getattr(start, name) for name in known}
    for name, value in values.items():
        merged[name] = _coerce(known[name], value)
    cfg = cls(**merged)
    check = getattr(cfg, 'check', None)
    if check is not None:
        reason = check()
        if reason:
            raise ParamError(f'{cls.__name__}: {reason}')
    return cfg


# What libyaml, and so rcl, refuses in a text stream (PyYAML's Reader.NON_PRINTABLE).
_NOT_TEXT = re.compile('[^\x09\x0A\x0D\x20-\x7E\x85\xA0-\uD7FF\uE000-\uFFFD'
                       '\U00010000-\U0010FFFF]')


# The largest text file read whole (a parameter file, a label map): the bundled parameter
# file is 13 kB, and the YAML reader, pure Python to see what rcl sees, takes ~0.4 s here at
# this size, so no file under it takes long and every file over it is refused at once.
MAX_TEXT_BYTES = 128 * 1024


def read_bytes(path: Path, what: str, error: type[Exception], max_bytes: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them; else ``error``
    in one line naming the file and the limit. Only a regular file is read (a FIFO or a
    device could block or never end)."""
    try:
        if not path.is_file():
            raise error(f'{path}: no such {what}' if not path.exists() else
                        f'{path}: {what} is not a regular file')
        with open(path, 'rb') as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise error(f'{path}: cannot read {what} ({exc.strerror or exc})') from None
    if len(data) > max_bytes:
        raise error(f'{path}: {what} is over the limit of {max_bytes} bytes')
    return data


def read_text(path: Path, what: str, error: type[Exception],
              max_bytes: int = MAX_TEXT_BYTES) -> str:
    """The text of ``path`` (:func:`read_bytes`); a binary file raises ``error`` with one
    line naming the file, ``what`` it is, and the first byte that is not text.

    Encodings as libyaml takes them: UTF-16 after its byte-order mark, else
    UTF-8 (an optional BOM skipped).
    """
    data = read_bytes(Path(path), what, error, max_bytes)
    utf16 = data[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)
    encoding = 'utf-16' if utf16 else 'utf-8-sig'
    try:
        text = data.decode(encoding)
    except UnicodeDecodeError as exc:
        raise error(f'{path}: {what} is not a text file (byte 0x{data[exc.start]:02x} at offset '
                    f'{exc.start}: not {"UTF-16" if utf16 else "UTF-8"})') from None
    bad = _NOT_TEXT.search(text)
    if bad:
        bom = 2 if utf16 else 3 if data.startswith(codecs.BOM_UTF8) else 0
        start = bom + len(text[:bad.start()].encode('utf-16-le' if utf16 else 'utf-8'))
        char = bad.group()
        what_char = (f'byte 0x{ord(char):02x}' if ord(char) < 0x80
                     else f'character U+{ord(char):04X}')
        raise error(f'{path}: {what} is not a text file ({what_char} at offset {start})')
    return text


class _UniqueKeys(yaml.SafeLoader):
    """PyYAML's safe schema, refusing a key given twice in one mapping (YAML says keys are
    unique; PyYAML would keep the last). Pure Python: its recursion is bounded."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                continue  # a list or mapping as a key: the base refuses it as unhashable
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'key {quote(key)} given twice', key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


def read_yaml(path: Path, what: str, error: type[Exception]):
    """The YAML document in ``path`` (PyYAML's safe schema, each key once); an unreadable,
    binary, over-long, too deeply nested or malformed file raises ``error`` with one line
    naming the file, ``what`` it is, and where it breaks."""
    text = read_text(path, what, error)
    try:
        return yaml.load(text, Loader=_UniqueKeys)
    except RecursionError:
        raise error(f'{path}: {what} nests lists or mappings too deeply') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        why = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise error(f'{path}: {what} is not valid YAML{where}: {why}') from None
