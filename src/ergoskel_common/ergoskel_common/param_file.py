"""ROS 2 parameter files, read exactly as a Jazzy node reads them.

A node started with ``--params-file FILE`` gets its values in two steps, and
``ergoskel replay --params FILE`` repeats both:

1. rcl_yaml_param_parser types every scalar by its own rules, not by a YAML
   schema (:func:`scalar`; rcl 9.2.0, ``rcl_yaml_param_parser/src/parse.c``,
   ``get_value``), and nests the keys into node names and dotted parameter
   names (``parse_file_events``, ``parse_key``).
2. rclpy matches the node entries against the node's fully qualified name,
   wildcards included, later entries over earlier (rclpy 7.1.x,
   ``src/rclpy/node.cpp``, ``_populate_node_parameters_from_rcl_params``),
   and refuses a value whose type is not the declared one with
   ``InvalidParameterTypeException`` (``rclpy/exceptions.py``); the text of
   that refusal is reproduced word for word (:func:`type_error`).

Where ROS would silently ignore something (a node entry no node matches, a
parameter no node declares, a file with no parameters at all), this reader
refuses it instead: a misspelt gain that silently keeps its default is not
something an exoskeleton should start with. docs/parameters-files.md lists
every rule with examples.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from fractions import Fraction
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import BaseResolver
from yaml.scanner import Scanner

from .params import ParamError, build, infos, read_text
from .refusal import cut, listing, quote

PARAMS_KEY = 'ros__parameters'
_STR_TAG = 'tag:yaml.org,2002:str'
_UNTAGGED = 'tag:ergoskel:untagged'  # no tag in the file: rcl then types the text itself

# parse.c, get_value: the exact spellings it takes as booleans (unquoted, untagged).
_TRUE = frozenset('Y y yes Yes YES true True TRUE on On ON'.split())
_FALSE = frozenset('N n no No NO false False FALSE off Off OFF'.split())
# ... and the YAML infinities and NaN it maps to strtod's spellings before calling it.
_DOT_SPECIALS = frozenset('.nan .NaN .NAN .inf .Inf .INF +.inf +.Inf +.INF -.inf -.Inf -.INF'
                          .split())
_WS = r'[ \t\n\v\f\r]*'  # isspace() in the C locale: strtoll and strtod skip it first
# strtoll(value, &end, 0): base from the prefix (0x hex, 0 octal, else decimal).
_STRTOLL = re.compile(_WS + r'([+-]?)(?:0[xX]([0-9a-fA-F]+)|(0[0-7]*)|([1-9][0-9]*))')
# strtod (glibc, C locale): decimal or hexadecimal floats, inf/infinity, nan/nan(chars).
_STRTOD = re.compile(_WS + r'([+-]?)(?:'
                     r'(0[xX](?:[0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)(?:[pP][+-]?[0-9]+)?)'
                     r'|((?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)'
                     r'|((?i:inf(?:inity)?))|((?i:nan(?:\([0-9A-Za-z_]*\))?)))')
_INT64 = (-2 ** 63, 2 ** 63 - 1)
_SMALLEST_NORMAL = 2.2250738585072014e-308
_NAME_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')  # rmw node name / namespace token


def _strtoll(text: str) -> int | None:
    """strtoll's value if it takes the whole of ``text`` without overflow (errno 0), else None."""
    m = _STRTOLL.fullmatch(text)
    if m is None:
        return None
    sign, hexdigits, octal, decimal = m.groups()
    value = int(hexdigits, 16) if hexdigits else int(octal, 8) if octal else int(decimal)
    value = -value if sign == '-' else value
    return value if _INT64[0] <= value <= _INT64[1] else None  # ERANGE


def _strtod(text: str) -> float | None:
    """strtod's value if it takes the whole of ``text`` and sets no ERANGE, else None.

    glibc sets ERANGE on overflow to infinity and on an inexact result below
    the smallest normal double (an underflow); rcl then keeps the text as a
    string. Python's float() and float.fromhex() round as glibc does (to
    nearest, ties to even).
    """
    m = _STRTOD.fullmatch(text)
    if m is None:
        return None
    sign, hexfloat, decimal, inf, nan = m.groups()
    if inf or nan:
        value = math.inf if inf else math.nan
        return -value if sign == '-' else value
    if hexfloat:
        digits, _, exp = hexfloat[2:].lower().partition('p')
        try:
            value = float.fromhex(hexfloat)
        except OverflowError:
            return None
    else:
        digits, _, exp = decimal.lower().partition('e')
        value = float(decimal)
    if math.isinf(value):
        return None  # overflow: ERANGE
    if value < _SMALLEST_NORMAL and digits.strip('0.'):
        if value == 0.0:
            return None  # a non-zero number that underflows to zero: ERANGE
        whole, _, frac = digits.partition('.')
        if hexfloat:
            exact = Fraction(int(whole + frac or '0', 16)) * Fraction(2) ** (int(exp or 0)
                                                                          - 4 * len(frac))
        else:
            exact = Fraction(decimal)
        if Fraction(value) != exact:
            return None  # an inexact subnormal: ERANGE
    return -value if sign == '-' else value


def scalar(text: str, style: str | None = None,
           tag: str | None = None) -> bool | int | float | str:
    """One YAML scalar as rcl types it: bool, int (int64), float (double) or str.

    ``style`` is the scalar's quoting (``"'"``, ``'"'``, ``'|'``, ``'>'`` or
    None for plain), ``tag`` its explicit tag if any. Only ``!!str`` among tags
    counts; quoted scalars are strings; everything else is tried as a bool
    (the 22 spellings of parse.c), then as strtoll in base 0 (so ``010`` is 8
    and ``0x10`` 16), then as strtod (so ``5e-3``, ``1e308``, ``inf``,
    ``.inf`` and ``0x1p-3`` are doubles, ``1e309`` a string), else a string.
    """
    text = text.split('\0', 1)[0]  # rcl handles the value as a C string
    if tag == _STR_TAG or style in ("'", '"'):
        return text
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    if text:
        as_int = _strtoll(text)
        if as_int is not None:
            return as_int
        if text in _DOT_SPECIALS:
            value = math.nan if 'nan' in text.lower() else math.inf
            return -value if text[0] == '-' else value
        as_float = _strtod(text)
        if as_float is not None:
            return as_float
    return text


def ros_type(value: Any) -> str:
    """The rclpy ``Parameter.Type`` name of a value (``Parameter.Type.from_parameter_value``)."""
    if value is None:
        return 'NOT_SET'
    for kind, name in ((bool, 'BOOL'), (int, 'INTEGER'), (float, 'DOUBLE'), (str, 'STRING')):
        if isinstance(value, kind):
            return name
    if isinstance(value, (list, tuple)):
        for kind, name in ((bool, 'BOOL_ARRAY'), (int, 'INTEGER_ARRAY'), (float, 'DOUBLE_ARRAY'),
                           (str, 'STRING_ARRAY')):
            if all(isinstance(v, kind) for v in value):
                return name
    raise TypeError(f'not a ROS parameter value: {value!r}')


def type_error(name: str, value: Any, expected: str) -> str:
    """rclpy's ``InvalidParameterTypeException`` text, word for word, but for a value of over
    :data:`~ergoskel_common.refusal.QUOTE_CHARS` characters, which is cut."""
    return (f"Trying to set parameter '{name}' to '{cut(str(value))}' of type "
            f"'{ros_type(value)}', expecting type '{expected}': {name}")


def declared_type_error(info, value: Any) -> str | None:
    """rclpy's refusal, word for word, when ``value`` is not of the ROS type that ``info``
    (a :class:`~ergoskel_common.params.ParamInfo`) declares; None when it is."""
    default = list(info.default) if isinstance(info.default, tuple) else info.default
    expected = ros_type(default)
    got = list(value) if isinstance(value, tuple) else value
    return None if ros_type(got) == expected else type_error(info.name, got, expected)


class _Loader(Reader, Scanner, Parser, Composer, BaseResolver):
    """PyYAML's event parser and composer with no schema: every scalar keeps its text, style
    and explicit tag, for :func:`scalar` to type as rcl does."""

    def __init__(self, text: str) -> None:
        Reader.__init__(self, text)
        Scanner.__init__(self)
        Parser.__init__(self)
        Composer.__init__(self)
        BaseResolver.__init__(self)

    def resolve(self, kind, value, implicit):
        return _UNTAGGED

    def compose_node(self, parent, index):
        if self.check_event(AliasEvent):  # parse.c: "Will not support aliasing"
            raise yaml.composer.ComposerError(None, None, 'aliases are not supported in ROS '
                                              'parameter files', self.peek_event().start_mark)
        return super().compose_node(parent, index)


def _line(node) -> int:
    return node.start_mark.line + 1


def _valid_node_name(name: str) -> str | None:
    """Why rcl refuses ``name`` as a node name (``_validate_name`` in parse.c), or None."""
    if name in ('/**', '/*'):
        return None
    parts = (name if name.startswith('/') else '/' + name).split('/')[1:]
    *namespace, node = parts
    for token in namespace:
        if token == '':
            return 'it contains a repeated forward slash'
        if token not in ('*', '**') and not _NAME_TOKEN.fullmatch(token):
            return (f'namespace token {quote(token)} is not alphanumerics or _ (not '
                    f'starting with a digit)')
    if node not in ('*', '**') and not (_NAME_TOKEN.fullmatch(node) and len(node) <= 255):
        return (f'node name {quote(node)} is not alphanumerics or _ (not starting with '
                f'a digit)')
    return None


class _Reader:
    """Walks one composed document as parse.c walks its events; collects the node entries."""

    def __init__(self, path: Path, entries: dict) -> None:
        self.path = path
        self.entries = entries  # node name -> {parameter: (value, line)}

    def fail(self, node, why: str):
        raise ParamError(f'{self.path}: line {_line(node)}: {why}')

    def key(self, node) -> str:
        if not isinstance(node, ScalarNode):
            self.fail(node, 'a key must be a plain name, not a list or a mapping')
        if node.value == '':
            self.fail(node, 'empty key')
        return node.value

    def nodes(self, mapping, namespace: list[str]) -> None:
        for k, v in mapping.value:
            name = self.key(k)
            if name.startswith(PARAMS_KEY):  # parse.c compares only the first 15 characters
                if not namespace:
                    self.fail(k, f'no node name before {PARAMS_KEY}')
                node_name = '/'.join(namespace)
                why = _valid_node_name(node_name)
                if why:
                    self.fail(k, f'invalid node name {quote(node_name)}: {why}')
                # Keyed as written: rcl keeps 'pid' and '/pid' apart, in first-seen order.
                params = self.entries.setdefault(node_name, {})
                if isinstance(v, MappingNode):
                    self.params(v, '', params)
                elif not (isinstance(v, SequenceNode) and not v.value):
                    self.fail(v, f'{PARAMS_KEY} must hold a mapping of parameter names')
            elif isinstance(v, MappingNode):
                self.nodes(v, namespace + [name])
            else:
                self.fail(v, f'a value before {PARAMS_KEY} (under {quote(name)}): expected node '
                             f'names, then {PARAMS_KEY}')

    def params(self, mapping, prefix: str, out: dict) -> None:
        for k, v in mapping.value:
            name = prefix + self.key(k)
            if isinstance(v, MappingNode):
                if not v.value:
                    self.fail(v, f'parameter {quote(name)} has no value (an empty mapping)')
                self.params(v, name + '.', out)
            elif isinstance(v, SequenceNode):
                out[name] = (self.sequence(v, name), _line(v))
            else:
                out[name] = (self.value(v), _line(v))

    def value(self, node):
        if node.style not in ("'", '"') and node.value == '':
            self.fail(node, 'no value')  # parse.c: "No value at line"
        return scalar(node.value, node.style, None if node.tag == _UNTAGGED else node.tag)

    def sequence(self, node, name: str) -> list:
        if not node.value:
            self.fail(node, f'parameter {quote(name)} is an empty list, which has no type in '
                            f'ROS')
        items = []
        for item in node.value:
            if not isinstance(item, ScalarNode):
                self.fail(item, f'parameter {quote(name)}: a list may hold only plain values')
            items.append(self.value(item))
            if ros_type(items[0]) != ros_type(items[-1]):
                self.fail(item, f'parameter {quote(name)}: a list must hold values of one type '
                                f'({quote(items[-1])} is {ros_type(items[-1])}, the first is '
                                f'{ros_type(items[0])})')
        return items


def _entries(path: Path) -> dict[str, dict[str, tuple[Any, int]]]:
    text = read_text(path, 'parameter file', ParamError)
    entries: dict = {}
    loader = _Loader(text)
    try:
        while loader.check_node():  # every document of the stream, as parse.c reads them
            doc = loader.get_node()
            if doc is None:
                continue
            if not isinstance(doc, MappingNode):
                raise ParamError(f'{path}: line {_line(doc)}: expected a mapping of node names')
            _Reader(path, entries).nodes(doc, [])
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        raise ParamError(f'{path}: parameter file is not valid YAML{where}: '
                         f'{exc.problem or exc.context}') from None
    except yaml.YAMLError as exc:
        raise ParamError(f'{path}: parameter file is not valid YAML: '
                         f'{str(exc).splitlines()[0]}') from None
    except RecursionError:
        raise ParamError(f'{path}: parameter file nests lists or mappings too deeply') from None
    finally:
        loader.dispose()
    return entries


def load_yaml(path: str | Path) -> dict[str, dict[str, Any]]:
    """A ROS 2 parameter file as rcl reads it: ``{'/node': {'name': value}}``, in file order.

    Node names carry rclpy's leading slash and may be wildcards (``/**``);
    nested parameter mappings become dotted names. A file rcl refuses raises
    :class:`ParamError` naming the file and the line.
    """
    out: dict[str, dict[str, Any]] = {}
    for node, params in _entries(Path(path)).items():
        out.setdefault(_absolute(node), {}).update({name: v for name, (v, _) in params.items()})
    return out


def _absolute(node: str) -> str:
    return node if node.startswith('/') else '/' + node  # as rclpy makes it


def matches(entry: str, fqn: str) -> bool:
    """Whether a file's node entry applies to the node ``fqn`` (rclpy's regular expression:
    ``/*`` is one namespace level, ``/**`` any number)."""
    # Entries are valid node names (parse.c checks them), so only '/*' is special here.
    return re.fullmatch(entry.replace('/*', r'(/\w+)'), fqn) is not None


def load_nodes(path: str | Path, classes: Mapping[str, type]) -> tuple[dict[str, Any], frozenset]:
    """Each node's validated config from a parameter file, and the ``node.name``s it sets.

    ``classes`` maps node names (the graph's nodes, at the root namespace) to
    their stage config classes. Values go through rclpy's type check, then
    :func:`ergoskel_common.params.build` (ranges, cross-checks). A node entry
    that matches no node, or a parameter that no matching node declares,
    is refused.
    """
    path = Path(path)
    entries = _entries(path)
    if not any(entries.values()):
        raise ParamError(f'{path}: sets no parameters (expected node: {{{PARAMS_KEY}: '
                         f'{{name: value}}}} blocks)')
    declared = {node: {i.name: i for i in infos(cls)} for node, cls in classes.items()}
    merged: dict[str, dict[str, tuple[Any, int]]] = {node: {} for node in classes}
    for written, params in entries.items():
        entry = _absolute(written)
        targets = [node for node in classes if matches(entry, '/' + node)]
        if not targets:
            raise ParamError(f'{path}: no node is called {entry}; the nodes are '
                             f'{listing("/" + n for n in classes)}')
        for name, (value, line) in params.items():
            takers = [n for n in targets if name in declared[n]]
            if not takers:
                known = listing(declared[targets[0]]) if len(targets) == 1 else ''
                raise ParamError(f'{path}: line {line}: {entry} has no parameter {quote(name)}'
                                 + (f'; its parameters: {known}' if known else ''))
            for n in takers:
                merged[n][name] = (value, line)
    configs, given = {}, set()
    for node, cls in classes.items():
        values = {}
        for name, (value, line) in merged[node].items():
            refused = declared_type_error(declared[node][name], value)
            if refused:
                raise ParamError(f'{path}: line {line}: /{node}: {refused}')
            values[name] = tuple(value) if isinstance(value, list) else value
            given.add(f'{node}.{name}')
        try:
            configs[node] = build(cls, values)
        except ParamError as exc:
            raise ParamError(f'{path}: /{node}: {exc}') from None
    return configs, frozenset(given)
