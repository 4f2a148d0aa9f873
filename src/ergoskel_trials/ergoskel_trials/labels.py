"""Which C3D point labels stand for the contract's markers, without a map where possible.

A label matches a marker name with its subject prefix (``Name:RASI``) and
case ignored. Each contract marker has stand-ins, tried in order when it is
absent: the left-side marker (the kinematics is sagittal, so the side the
marker is on does not change an angle), C7, CLAV or STRN for the top of the
trunk (RSHO), and for the hand (RFIN) LFIN or the mean of a wrist's two
markers (RWRA/RWRB, LWRA/LWRB), or one of them alone. A marker map (``--marker-map``)
names a label outright and is tried first.
"""

from __future__ import annotations

import difflib

# Contract marker -> stand-ins, in the order they are tried; a tuple is the mean of its labels.
STAND_INS: dict[str, tuple] = {
    'RSHO': ('RSHO', 'LSHO', 'C7', 'CLAV', 'STRN'),
    'RASI': ('RASI', 'LASI'),
    'RPSI': ('RPSI', 'LPSI', 'SACR'),
    'RKNE': ('RKNE', 'LKNE'),
    'RANK': ('RANK', 'LANK'),
    'RFIN': ('RFIN', 'LFIN', ('RWRA', 'RWRB'), ('LWRA', 'LWRB'), 'RWRA', 'RWRB', 'LWRA', 'LWRB'),
    'RTOE': ('RTOE', 'LTOE'),
    'RHEE': ('RHEE', 'LHEE'),
}
MAX_MESSAGE = 300  # characters of a refusal, file name included


def bare(label: str) -> str:
    """``label`` without its subject prefix, upper case: ``'Jo:rasi '`` -> ``'RASI'``."""
    return label.rsplit(':', 1)[-1].strip().upper()


def _name(option) -> str:
    return '+'.join(option) if isinstance(option, tuple) else option


def resolve(labels: list[str], wanted, usable, marker_map: dict | None = None
            ) -> tuple[dict, dict]:
    """Point indices for each marker of ``wanted`` that the file has.

    ``usable(index)`` says whether a point has data enough to use. Returns
    ``({marker: [point index, ...]}, {marker: the label or stand-in used})``
    for the markers found; a marker with several indices is their mean.
    """
    marker_map = marker_map or {}
    exact = {}
    by_bare = {}
    for k, label in enumerate(labels):
        exact.setdefault(label.strip(), k)
        by_bare.setdefault(bare(label), k)
    found, used = {}, {}
    for m in wanted:
        options = ((marker_map[m],) if m in marker_map else ()) + STAND_INS.get(m, (m,))
        for opt in options:
            names = opt if isinstance(opt, tuple) else (opt,)
            idx = [exact.get(n, by_bare.get(bare(n))) for n in names]
            if all(i is not None and usable(i) for i in idx):
                found[m], used[m] = idx, _name(opt)
                break
    return found, used


def refusal(where: str, missing: dict, labels: list[str]) -> str:
    """One line of at most :data:`MAX_MESSAGE` characters: what is missing, what is near.

    ``missing`` maps a marker to what it was needed for.
    """
    have = sorted({bare(lb) for lb in labels if lb.strip()})
    parts = []
    near = []
    for m, purpose in missing.items():
        alts = [_name(o) for o in STAND_INS.get(m, (m,))[1:4]]
        parts.append(f'{m}' + (f' (or {"/".join(alts)})' if alts else '') + f' for {purpose}')
        near += [n for n in difflib.get_close_matches(m, have, n=3, cutoff=0.5) if n not in near]
    head = f'{where}: no usable marker: {"; ".join(parts)}'
    tail = (f'; nearest labels: {", ".join(near)}' if near else
            f'; the file has {len(have)} labels' + (f', e.g. {", ".join(have[:4])}' if have else ''))
    text = head + tail
    if len(text) > MAX_MESSAGE:  # drop stand-ins, then cut: the file and the first lack stay
        text = (f'{where}: no usable marker: '
                f'{"; ".join(f"{m} for {p}" for m, p in missing.items())}{tail}')
        if len(text) > MAX_MESSAGE:
            text = text[:MAX_MESSAGE - 3] + '...'
    return text
