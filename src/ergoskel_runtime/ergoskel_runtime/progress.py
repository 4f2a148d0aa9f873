"""Progress of a long run as tqdm bars on stderr, one per phase, on a terminal only.

The runtime reports progress as ``progress(phase, fraction)`` calls (see
:data:`ergoskel_runtime.bagio.Progress`); :class:`PhaseBars` turns them into one
bar per phase. tqdm's ``disable=None`` shows nothing when stderr is not a
terminal, so logs, pipes and CI output stay free of progress text.
"""

from __future__ import annotations

import sys

from tqdm import tqdm

# No monitor thread: the replay forks a helper process, and a fork beside a running
# thread can deadlock the child.
tqdm.monitor_interval = 0


class PhaseBars:
    """A :data:`~ergoskel_runtime.bagio.Progress` callback; use as a context manager."""

    def __init__(self) -> None:
        self._phase = None
        self._bar = None

    def __call__(self, phase: str, fraction: float) -> None:
        if phase != self._phase:
            self.close()
            self._phase = phase
            self._bar = tqdm(total=100, desc=phase, unit='%', leave=False, disable=None,
                             file=sys.stderr, bar_format='{desc:>6}: {percentage:3.0f}%|{bar}|')
        done = min(max(round(100 * fraction), 0), 100) if fraction == fraction else 0
        self._bar.update(done - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        self._bar = self._phase = None

    def __enter__(self) -> PhaseBars:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
