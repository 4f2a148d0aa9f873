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
import re

# Contract marker -> stand-ins, in the order they are tried; a tuple is the mean of its labels.
STAND_INS: dict[str, tuple] = {
    'RSHO': ('RSHO', 'LSHO', 'C7', 'CLAV', 'STRN'),
    'RASI': ('RASI', 'LASI'),
    'RPSI': ('RPSI', 'LPSI', 'SACR', 'VSAC'),
    'RKNE': ('RKNE', 'LKNE', ('RKNE1', 'RKNE2'), ('LKNE1', 'LKNE2'), 'RKNE1', 'LKNE1'),
    'RANK': ('RANK', 'LANK'),
    'RFIN': ('RFIN', 'LFIN', ('RWRA', 'RWRB'), ('LWRA', 'LWRB'), 'RWRA', 'RWRB', 'LWRA', 'LWRB'),
    'RTOE': ('RTOE', 'LTOE'),
    'RHEE': ('RHEE', 'LHEE'),
}
MAX_MESSAGE = 280  # characters of a refusal, file name included: the CLI's prefix fits 300


# Other systems' names for the same landmarks: spelled out (BTS "R ASIS", Motion Analysis
# "r heel", "r knee 1") and the CAST/ISB names of Qualisys and Visual3D ("R_IAS", "R_FCC").
_SPELLED = {'ASIS': 'ASI', 'PSIS': 'PSI', 'KNEE': 'KNE', 'ANKLE': 'ANK', 'HEEL': 'HEE',
            'SHOULDER': 'SHO', 'SHOULD': 'SHO', 'SACRUM': 'SACR',
            'IAS': 'ASI', 'IPS': 'PSI', 'FLE': 'KNE', 'FAL': 'ANK', 'FCC': 'HEE', 'FM1': 'TOE',
            'SAJ': 'SHO', 'SAE': 'SHO', 'CV7': 'C7', 'HM2': 'FIN'}
_SPELLED_RE = re.compile(r'(R|L|RIGHT|LEFT)?(' + '|'.join(_SPELLED) + r')(\d?)')


def bare(label: str) -> str:
    """``label`` as a Plug-in-Gait name: subject prefix, case, spaces and spelling dropped.

    ``'Jo:rasi '`` -> ``'RASI'``, ``'R ASIS'`` -> ``'RASI'``, ``'r heel'`` -> ``'RHEE'``.
    """
    name = re.sub(r'[\s_.\-]', '', label.rsplit(':', 1)[-1]).upper()
    m = _SPELLED_RE.fullmatch(name)
    if m:
        side = (m.group(1) or '')[:1]
        name = side + _SPELLED[m.group(2)] + m.group(3)
    return name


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
    originals = {}
    for lb in labels:
        if lb.strip():
            originals.setdefault(bare(lb), lb.strip())
    by_purpose: dict[str, list] = {}
    near: list[str] = []
    for m, purpose in missing.items():
        alts = [_name(o) for o in STAND_INS.get(m, (m,))[1:3]]
        by_purpose.setdefault(purpose, []).append(m + (f' (or {"/".join(alts)})' if alts else ''))
        near += [originals[n] for n in difflib.get_close_matches(m, list(originals), 3, 0.5)
                 if originals[n] not in near]
    lack = '; '.join(f'for {p}: {", ".join(ms)}' for p, ms in by_purpose.items())
    tail = (f'; nearest labels: {", ".join(near)}' if near else
            f'; the file has {len(originals)} labels' +
            (f', e.g. {", ".join(list(originals.values())[:4])}' if originals else ''))
    text = f'{where}: no tracked marker {lack}{tail}'
    if len(text) > MAX_MESSAGE:  # drop the stand-ins, then cut: the file and the lack stay
        lack = '; '.join(f'for {p}: {", ".join(m for m in missing if missing[m] == p)}'
                         for p in by_purpose)
        text = f'{where}: no tracked marker {lack}{tail}'
        if len(text) > MAX_MESSAGE:
            text = text[:MAX_MESSAGE - 3] + '...'
    return text
