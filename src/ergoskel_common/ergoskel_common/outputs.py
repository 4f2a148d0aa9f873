"""The one output rule of every command, and the atomic writes that keep it.

An output (a bag folder, a report folder, a parameter file) is checked
before any work (:func:`check_new`): the path must not exist, not even as a
symlink (dangling or not); its parent must be an existing folder that this
process can create entries in (tried for real, so a read-only mount or a
root-owned folder is found, whoever runs it). Then the output is built in a
hidden sibling and renamed into place only once whole (:func:`atomic_dir`,
:func:`atomic_file`), so a failed run leaves nothing behind.

``ergoskel library`` writes into a folder of trials it regenerates in place:
:func:`check_into` is the rule for that folder (an existing real folder, or a
new one as :func:`check_new` allows).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .refusal import cut, quote


class OutputError(ValueError):
    """An output path that cannot be written; one line naming the path."""


def _writable_folder(path: Path, parent: Path) -> None:
    """Refuse unless ``parent`` is an existing folder that takes new entries."""
    if not parent.exists():
        above = next((p for p in parent.parents if p.exists()), None)
        if above is not None and not above.is_dir():
            raise OutputError(f'{path}: {above} is a file, not a folder')
        raise OutputError(f'{path}: its folder {parent} does not exist (create it first)')
    if not parent.is_dir():
        raise OutputError(f'{path}: {parent} is a file, not a folder')
    try:
        os.rmdir(tempfile.mkdtemp(prefix=f'.{path.name}.', suffix='.probe', dir=parent))
    except OSError as exc:
        raise OutputError(f'{path}: cannot write in {parent} '
                          f'({exc.strerror or type(exc).__name__})') from None


def check_new(path: str | os.PathLike, what: str = 'output', inputs=()) -> Path:
    """``path`` as a Path if it can be created whole, and lies outside each of ``inputs``
    (folders the command reads, which it must leave as they are); else :class:`OutputError`."""
    if str(path).strip() == '':
        raise OutputError(f'{what} path is empty; give a new path')
    if '\0' in str(path):
        raise OutputError(f'{quote(str(path))}: a path cannot hold a NUL character')
    try:
        return _check_new(Path(path), what, inputs)
    except OSError as exc:  # a name too long, a loop of links: what the system says
        raise OutputError(f'{_short(path)}: {exc.strerror or type(exc).__name__}') from None
    except RuntimeError:  # pathlib's resolve() on a loop of links
        raise OutputError(f'{_short(path)}: a loop of symbolic links') from None


def _short(path) -> str:
    """``path`` with each part of over :data:`QUOTE_CHARS` characters cut, for a refusal."""
    return os.sep.join(cut(part) for part in str(path).split(os.sep))


def _check_new(path: Path, what: str, inputs) -> Path:
    for given in inputs:
        inside = Path(given).resolve()
        if inside.is_dir() and inside in path.resolve().parents:
            raise OutputError(f'{path}: inside the input {given}, which is only read; give a '
                              'path outside it')
    if path.is_symlink():
        kind = 'a dangling symlink' if not path.exists() else 'a symlink'
        raise OutputError(f'{path}: is {kind}; {what} must be a new path, not a link')
    if path.exists():
        raise OutputError(f'{path}: exists; {what} must be a new path (nothing is overwritten)')
    if path.name in ('', '.', '..'):
        raise OutputError(f'{path}: names no new entry; give a new path')
    _writable_folder(path, path.parent)
    return path


def check_into(path: str | os.PathLike, what: str = 'output folder') -> Path:
    """``path`` as a Path if it is an existing real folder that takes new entries, or can be
    made as :func:`check_new` says; else :class:`OutputError`."""
    if str(path).strip() == '' or '\0' in str(path):
        raise OutputError(f'{what} path {quote(str(path))} names no folder; give one')
    try:
        return _check_into(Path(path), what)
    except OSError as exc:
        raise OutputError(f'{_short(path)}: {exc.strerror or type(exc).__name__}') from None


def _check_into(path: Path, what: str) -> Path:
    if path.is_symlink():
        raise OutputError(f'{path}: is a symlink; {what} must be a real folder')
    if not path.exists():
        return check_new(path, what)
    if not path.is_dir():
        raise OutputError(f'{path}: is a file, not a folder')
    _writable_folder(path / '.probe', path)
    return path


@contextlib.contextmanager
def atomic_dir(final: str | os.PathLike, what: str = 'output folder') -> Iterator[Path]:
    """A hidden folder beside ``final``, renamed to it once the block ends well, removed if
    not. ``final`` is checked by :func:`check_new` first."""
    final = check_new(final, what)
    tmp = Path(tempfile.mkdtemp(prefix=f'.{final.name}.', suffix='.partial', dir=final.parent))
    try:
        yield tmp
        check_new(final, what)  # nothing came to stand there while the work ran
        os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def atomic_file(final: str | os.PathLike, text: str, what: str = 'output file') -> Path:
    """Write ``text`` to the new file ``final`` whole, or leave nothing."""
    final = check_new(final, what)
    fd, tmp = tempfile.mkstemp(prefix=f'.{final.name}.', suffix='.partial', dir=final.parent)
    try:
        with os.fdopen(fd, 'w', encoding='utf-8') as f:
            f.write(text)
        check_new(final, what)
        os.rename(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return final
