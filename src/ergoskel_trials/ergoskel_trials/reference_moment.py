"""The lab's L5/S1 moment from a file, as labs ship it: the truth a lift bag carries.

Two forms:

* a CSV with a header row naming ``time_s`` (from the trial's start) and
  ``l5s1_moment_nm`` (net moment, both sides, extension positive, N.m); other
  columns are ignored;
* any table, headerless or not, with its columns named by ``--reference-columns``:
  ``time=T,moment=M[,sign=-1][,unit=N.mm]``, each column a header name or a 0-based
  number. Its time is the lab's clock, taken from the file's first row, which is
  the C3D's first frame (an export cut from a longer recording keeps its clock, as
  with a plate CSV); ``sign=-1`` turns a flexion-positive moment into extension
  positive; ``unit`` is N.m (the default) or N.mm.

The Millard et al. (2017) lifts ship ``stoopK_l5s1Bu.csv``: headerless, time then the
moment about the lab's X, Y, Z, the sagittal one (Y) extension positive in N.m, so
``--reference-columns time=0,moment=2`` reads it.

Comma, semicolon, tab or space separated (:func:`.plate_csv.rows`). Linear
interpolation onto the bag's samples; NaN outside the file's time span.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ergoskel_common.refusal import listing, quote

from . import plate_csv

HEADER_COLUMNS = ('time_s', 'l5s1_moment_nm')
ROLES = ('time', 'moment', 'sign', 'unit')
UNITS_NM = {'n.m': 1.0, 'nm': 1.0, 'n.mm': 1e-3, 'nmm': 1e-3}
EXAMPLE = '"time=0,moment=2" or "time=Time,moment=My,sign=-1,unit=N.mm"'


class ReferenceMomentError(ValueError):
    """A reference moment file or column spec that cannot be used; says which and why."""


def parse_columns(text: str | None) -> dict | None:
    """``'time=0,moment=2,sign=-1'`` -> ``{'time': 0, 'moment': 2, 'sign': -1.0,
    'scale': 1.0}``; None for None (the CSV form)."""
    if text is None:
        return None
    given = {}
    for part in text.split(','):
        role, sep, value = (s.strip() for s in part.partition('='))
        role = role.lower()
        if not sep or role not in ROLES or not value:
            raise ReferenceMomentError(f'--reference-columns {quote(text)}: give role=value '
                                       f'pairs, roles {", ".join(ROLES)}, e.g. {EXAMPLE}')
        if role in given:
            raise ReferenceMomentError(f'--reference-columns {quote(text)}: {role} is named twice')
        given[role] = value
    missing = [r for r in ('time', 'moment') if r not in given]
    if missing:
        raise ReferenceMomentError(f'--reference-columns {quote(text)}: name the '
                                   f'{" and ".join(missing)} column, e.g. {EXAMPLE}')
    if given.get('sign', '+1') not in ('1', '+1', '-1'):
        raise ReferenceMomentError(f'--reference-columns {quote(text)}: sign is +1 or -1 '
                                   '(-1: the file has flexion positive)')
    unit = given.get('unit', 'N.m').lower()
    if unit not in UNITS_NM:
        raise ReferenceMomentError(f'--reference-columns {quote(text)}: unit '
                                   f'{quote(given["unit"])}; give N.m or N.mm')
    col = {r: int(given[r]) if given[r].isdigit() and len(given[r]) < 7 else given[r]
           for r in ('time', 'moment')}
    return {**col, 'sign': -1.0 if given.get('sign') == '-1' else 1.0,
            'scale': UNITS_NM[unit]}


def read(path, t_s: np.ndarray, columns: dict | None = None) -> np.ndarray:
    """The reference moment [N.m, extension positive] at the bag's times ``t_s`` [s from
    the trial's start]: from the CSV form, or from ``columns`` (:func:`parse_columns`)."""
    path = Path(path)
    try:
        header, data = plate_csv.rows(path, 'reference moment file')
    except plate_csv.PlateCsvError as exc:
        raise ReferenceMomentError(str(exc)) from None
    names = [h.strip().lower() for h in header] if header is not None else None
    if columns is None:
        if names is None or any(c not in names for c in HEADER_COLUMNS):
            has = f'has: {listing(header)}' if header is not None else 'no header row'
            raise ReferenceMomentError(
                f'{path}: reference moment CSV lacks the column(s) '
                f'{", ".join(c for c in HEADER_COLUMNS if names is None or c not in names)} '
                f'({has}); or name its columns with --reference-columns, e.g. {EXAMPLE}')
        t = data[:, names.index('time_s')]
        m = data[:, names.index('l5s1_moment_nm')]
    else:
        index = {}
        for role in ('time', 'moment'):
            col = columns[role]
            if isinstance(col, str):
                if names is None:
                    raise ReferenceMomentError(f'{path}: no header row, so columns are numbers, '
                                               f'not names ({role}={quote(col)})')
                if col.lower() not in names:
                    raise ReferenceMomentError(f'{path}: no column {quote(col)} (it has '
                                               f'{listing(header)})')
                col = names.index(col.lower())
            if not 0 <= col < data.shape[1]:
                raise ReferenceMomentError(f'{path}: {role}={col} is past its {data.shape[1]} '
                                           'columns (numbers count from 0)')
            index[role] = col
        if index['time'] == index['moment']:
            raise ReferenceMomentError(f'{path}: time and moment are both column {index["time"]}')
        t = data[:, index['time']] - data[0, index['time']]
        m = columns['sign'] * columns['scale'] * data[:, index['moment']]
    ok = np.isfinite(t) & np.isfinite(m)
    if np.count_nonzero(ok) < 2 or np.any(np.diff(t[ok]) <= 0):
        raise ReferenceMomentError(f'{path}: reference moment needs at least 2 rows with its time '
                                   'rising')
    return np.interp(t_s, t[ok], m[ok], left=np.nan, right=np.nan)
