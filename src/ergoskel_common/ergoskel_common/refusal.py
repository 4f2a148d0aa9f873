"""How every refusal reads: one line, at most :data:`MAX_CHARS`, naming the input at fault.

A refusal names its input first (a file, a folder or an option), quotes at
most :data:`QUOTE_CHARS` characters of a bad value (:func:`quote`) and lists
at most :data:`LIST_ITEMS` alternatives, saying how many more there are
(:func:`listing`). :func:`one_line` is the last word before a refusal is
printed: whitespace folded to single spaces, and a line still too long (a
very long path, say) cut to :data:`MAX_CHARS` with ``[...]`` at its end.
"""

from __future__ import annotations

from collections.abc import Iterable

MAX_CHARS = 300
QUOTE_CHARS = 60
LIST_ITEMS = 5
CUT = ' [...]'


def cut(text: str) -> str:
    """``text`` if it has at most :data:`QUOTE_CHARS` characters, else its start and ``...``."""
    return text if len(text) <= QUOTE_CHARS else text[:QUOTE_CHARS - 3] + '...'


def quote(value: object) -> str:
    """``repr(value)``, of at most :data:`QUOTE_CHARS` characters of it (``...`` marks a cut)."""
    if isinstance(value, str):
        return repr(value[:QUOTE_CHARS - 3]) + '...' if len(value) > QUOTE_CHARS else repr(value)
    return cut(repr(value))


def listing(items: Iterable[object], limit: int = LIST_ITEMS) -> str:
    """``'a, b, c, d, e and 7 more'``: the first ``limit`` items, each at most
    :data:`QUOTE_CHARS` characters, and how many are left out."""
    items = [str(i) for i in items]
    shown = [cut(i) for i in items[:limit]]
    more = len(items) - len(shown)
    return ', '.join(shown) + (f' and {more} more' if more else '') if shown else 'none'


def one_line(text: str) -> str:
    """``text`` on one line of at most :data:`MAX_CHARS` characters."""
    text = ' '.join(str(text).split())
    if len(text) > MAX_CHARS:
        text = text[:MAX_CHARS - len(CUT)].rstrip() + CUT
    return text
