"""Reading a C3D file once, safely: the header checked by hand, then ezc3d in a bounded child.

The 512-byte header is checked by hand first (:func:`check_header`), so that
garbage and formats ezc3d cannot read never reach it; after the read,
:func:`check_frames` compares the frames the file promises with the frames
its bytes hold, so a truncated file is refused in one line. ezc3d 1.7 spins
for minutes, or for ever, on some damaged parameter sections (c3d.org sample18
and sample22 among them): :func:`read` runs it in a forked child and gives up
once the child has spent :data:`READ_TIMEOUT_S` plus :data:`READ_S_PER_MB` per
megabyte of CPU (wall time where the system does not say what a process
spent; never more than :data:`WALL_FACTOR` times that in wall time), so a busy
machine slows a read without making it give up. The file is read once; the
force platforms are computed from that same read, and only when asked for.

What comes back is plain data (numpy arrays, lists, strings): see :func:`read`.
"""

from __future__ import annotations

import multiprocessing
import os
import struct
import time
from pathlib import Path

import numpy as np

# ezc3d reads ~7 MB/s here (a 4 MB trial in 0.6 s); a file gets 3 s plus 1 s per MB, so a
# damaged one is given up within seconds and a long trial of 100 MB still has 100 s.
READ_TIMEOUT_S = 3.0
READ_S_PER_MB = 1.0
WALL_FACTOR = 20.0   # a child that neither finishes nor spins (blocked) is given up too
# A lift trial is a few MB; an hour of 100 markers at 200 Hz is ~1 GB. Past this a file is
# refused before ezc3d sees it: a sparse file of a few bytes on disk could claim any size.
MAX_C3D_BYTES = 256 * 1024 * 1024
_PROCESSORS = {84: 'Intel', 85: 'DEC', 86: 'MIPS'}


class C3dReadError(Exception):
    """A file that is not a C3D ezc3d can read; the message starts with the file."""


def _dec_float(raw: bytes) -> float:
    """A DEC (VAX F) float as C3D stores it: IEEE with its 16-bit words swapped, times 4."""
    return struct.unpack('<f', raw[2:4] + raw[0:2])[0] / 4.0


def check_header(path: Path) -> dict:
    """What the 512-byte header promises; raises :class:`C3dReadError` for what is no C3D.

    Returns ``points``, ``analogs_per_frame`` (channels times samples per
    frame), ``frames`` (last - first + 1 of the header; None where its 16-bit
    words cannot hold the count), ``frames_in_file`` (whole frames the file's
    bytes after the data start hold; None with nothing per frame) and
    ``processor``.
    """
    size = path.stat().st_size
    if size > MAX_C3D_BYTES:
        raise C3dReadError(f'{path}: {size} bytes, over the limit of {MAX_C3D_BYTES} bytes for '
                           'a C3D trial; cut it to the lift')
    if size < 1024:
        raise C3dReadError(f'{path}: not a C3D file ({size} bytes; a C3D has at least a '
                           '512-byte header and a parameter block)')
    with open(path, 'rb') as f:
        head = f.read(512)
        param_block = head[0]
        if head[1] != 0x50 or param_block < 2 or (param_block - 1) * 512 + 4 > size:
            raise C3dReadError(f'{path}: not a C3D file (no C3D signature in its header)')
        f.seek((param_block - 1) * 512)
        processor = f.read(4)[3]
    if processor not in _PROCESSORS:
        raise C3dReadError(f'{path}: not a C3D file (unknown processor type {processor})')
    if processor == 86:
        raise C3dReadError(f'{path}: a big-endian (SGI/MIPS) C3D, which ezc3d cannot read; '
                           'save it as Intel (PC) C3D first')
    points, analogs, first, last = struct.unpack('<hhHH', head[2:10])
    scale = (_dec_float if processor == 85 else lambda b: struct.unpack('<f', b)[0])(head[12:16])
    data_block = struct.unpack('<H', head[16:18])[0]
    frames = last - first + 1 if last >= first else None
    if points < 0 or analogs < 0 or data_block < 2:
        raise C3dReadError(f'{path}: not a C3D file (negative counts in its header)')
    frame_bytes = (4 * points + analogs) * (4 if scale < 0 else 2)
    fits = max(size - (data_block - 1) * 512, 0) // frame_bytes if frame_bytes else None
    return {'points': points, 'analogs_per_frame': analogs, 'frames': frames,
            'frames_in_file': fits, 'processor': _PROCESSORS[processor]}


def _one_line(exc: BaseException) -> str:
    return ' '.join(str(exc).split()) or type(exc).__name__


def _platforms(c3d) -> list[dict] | str:
    """ezc3d's force platforms of an already read file, or why it cannot compute them."""
    from ezc3d import ezc3d as swig
    from ezc3d import c3d as reader

    try:
        out = []
        for pf in swig.ForcePlatforms(c3d.c3d_swig).forcePlatforms():
            p = reader.PlatForm(pf)
            out.append({k: p[k] for k in ('force', 'moment', 'center_of_pressure', 'corners',
                                          'origin', 'unit_force', 'unit_position')})
        return out
    except Exception as exc:  # ezc3d raises RuntimeError or ValueError on odd plate set-ups
        return _one_line(exc)


def _load(path: str, platforms: bool) -> dict:
    import ezc3d

    c = ezc3d.c3d(path)
    params = {g: {n: c['parameters'][g][n]['value'] for n in c['parameters'][g]
                  if n != '__METADATA__'} for g in c['parameters']}
    h = c['header']
    return {
        'point_rate_hz': float(h['points']['frame_rate']),
        'analog_rate_hz': float(h['analogs']['frame_rate']),
        'header_frames': int(h['points']['last_frame']) - int(h['points']['first_frame']) + 1,
        'first_frame': int(h['points']['first_frame']),
        'parameters': params,
        'points': np.asarray(c['data']['points']),
        'residuals': np.asarray(c['data']['meta_points']['residuals']),
        'analogs': np.asarray(c['data']['analogs']),
        'platforms': _platforms(c) if platforms else [],
    }


def _child(conn, path: str, platforms: bool) -> None:
    try:
        conn.send(('ok', _load(path, platforms)))
    except BaseException as exc:  # everything goes back to the parent as one line
        conn.send(('error', _one_line(exc)))
    finally:
        conn.close()


def read(path: Path, platforms: bool, timeout_s: float | None = None) -> dict:
    """The C3D at ``path`` through ezc3d, read once; raises :class:`C3dReadError`.

    Returns ``point_rate_hz``, ``analog_rate_hz``, ``header_frames``,
    ``first_frame``, ``parameters`` ({group: {name: value}}), ``points``
    (4, points, frames), ``residuals`` (1, points, frames), ``analogs``
    (1, channels, samples) and ``platforms`` (ezc3d's platform dicts, or the
    one-line reason ezc3d could not compute them), and ``header``, what
    :func:`check_header` found.
    """
    if not path.exists():
        raise C3dReadError(f'{path}: no such file')
    if not path.is_file():  # ezc3d blocks for ever on a folder
        raise C3dReadError(f'{path}: not a file')
    header = check_header(path)
    if timeout_s is None:
        timeout_s = READ_TIMEOUT_S + READ_S_PER_MB * path.stat().st_size / 1e6
    if 'fork' not in multiprocessing.get_all_start_methods():
        try:  # no fork (Windows, macOS spawn): read here, unbounded
            return {**_load(str(path), platforms), 'header': header}
        except Exception as exc:
            raise C3dReadError(f'{path}: ezc3d cannot read it ({_one_line(exc)})') from exc
    ctx = multiprocessing.get_context('fork')
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, str(path), platforms), daemon=True)
    proc.start()
    child.close()
    try:
        if not _answered(parent, proc.pid, timeout_s):
            raise C3dReadError(f'{path}: ezc3d did not finish reading it in {timeout_s:.3g} s '
                               'of its CPU (a damaged parameter section?); refused')
        status, value = parent.recv()
    except EOFError:
        raise C3dReadError(f'{path}: ezc3d crashed reading it (exit code '
                           f'{proc.exitcode}); refused') from None
    finally:
        parent.close()
        if proc.is_alive():
            proc.kill()
        proc.join()
    if status != 'ok':
        raise C3dReadError(f'{path}: ezc3d cannot read it ({value})')
    value['header'] = header
    check_frames(path, value)
    return value


def _cpu_s(pid: int) -> float | None:
    """User plus system CPU seconds the process ``pid`` has spent (Linux /proc), or None."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, ValueError, IndexError):
        return None


def _answered(conn, pid: int, budget_s: float) -> bool:
    """Whether ``conn`` has something to read before the child ``pid`` has spent
    ``budget_s`` of CPU (wall time where that is unknown), within ``WALL_FACTOR`` times it."""
    start = time.monotonic()
    while True:
        spent = _cpu_s(pid)
        waited = time.monotonic() - start
        if (spent if spent is not None else waited) >= budget_s or \
                waited >= WALL_FACTOR * budget_s:
            return False  # over budget, whatever may have come in since the last look
        if conn.poll(0.05):
            return True


def _word_pair(values) -> int | None:
    """A TRIAL field: a 32-bit frame number stored as two unsigned 16-bit words."""
    values = np.asarray(values).ravel()
    if values.size < 2:
        return None
    return (int(values[0]) & 0xFFFF) + 65536 * (int(values[1]) & 0xFFFF)


def check_frames(path: Path, data: dict) -> None:
    """Refuse a file that holds fewer frames than it promises (a truncated file).

    ezc3d shortens its own header and POINT:FRAMES to what it read, so the
    promise is taken from TRIAL:ACTUAL_START/END_FIELD (Vicon's, which it
    leaves alone) or else the file's header words; what the file holds is what
    its bytes hold and what ezc3d read.
    """
    trial = data['parameters'].get('TRIAL', {})
    start = _word_pair(trial.get('ACTUAL_START_FIELD', []))
    end = _word_pair(trial.get('ACTUAL_END_FIELD', []))
    promised, where = data['header']['frames'], 'header'
    if start and end and end >= start:
        promised, where = end - start + 1, 'TRIAL:ACTUAL_END_FIELD'
    fits = data['header']['frames_in_file']
    held = data['points'].shape[2] if data['points'].shape[1] else fits
    if promised is None or fits is None:
        return
    if min(fits, held) < promised:
        raise C3dReadError(f'{path}: truncated: its {where} promises {promised} frames, the '
                           f'file holds {min(fits, held)}; refused')
