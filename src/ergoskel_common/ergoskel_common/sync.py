"""Putting a sample back together from the topics it arrives on, in the replay's order.

Over topics, one sample's pieces come in separate messages, in no fixed order
between topics (each topic alone is in stamp order). These two gates let a
node compute exactly what ``ergoskel replay`` computes for the same sample:

* :class:`Joiner` pairs messages that carry the same header stamp ("exact"
  inputs) with the latest message stamped at or before it on each "hold"
  input (the device angles, sampled by zero-order hold). A sample is released
  only once a hold input has been seen at or after its stamp, so a late
  message can never change the value it was given.
* :class:`LoopGate` orders the closed loop: the controller's command for
  sample k waits for the measurement that answered its command for k-1, for
  a bounded number of samples.

Both release samples in stamp order and bound what they keep; pure Python,
no ROS.
"""

from __future__ import annotations

import bisect
from collections import deque
from collections.abc import Sequence
from typing import Any


class Joiner:
    """Same-stamp join of ``exact`` inputs with zero-order-hold ``hold`` inputs."""

    def __init__(self, exact: Sequence[str], hold: Sequence[str] = (), max_pending: int = 5000):
        self._exact = tuple(exact)
        self._hold = {k: deque() for k in hold}  # key -> (stamp, value), increasing
        self._pending: dict[int, dict[str, Any]] = {}
        self._stamps: list[int] = []  # pending stamps, sorted
        self._max = max_pending
        self.dropped = 0  # samples given up: never completed, or before any hold value

    def add(self, key: str, stamp_ns: int, value: Any) -> list[tuple[int, dict[str, Any]]]:
        """Offer one message; returns the samples it completes, oldest first."""
        if key in self._hold:
            hist = self._hold[key]
            if hist and stamp_ns <= hist[-1][0]:
                return []  # out of order or repeated: the first one counts
            hist.append((stamp_ns, value))
        elif key in self._exact:
            slot = self._pending.get(stamp_ns)
            if slot is None:
                slot = self._pending[stamp_ns] = {}
                bisect.insort(self._stamps, stamp_ns)
                if len(self._stamps) > self._max:
                    self._pending.pop(self._stamps.pop(0))
                    self.dropped += 1
            slot.setdefault(key, value)
        else:
            raise KeyError(f'unknown input {key!r}')
        return self._release()

    def _hold_value(self, hist: deque, stamp_ns: int):
        while len(hist) > 1 and hist[1][0] <= stamp_ns:
            hist.popleft()  # older values can no longer be the latest for any sample
        if hist and hist[0][0] <= stamp_ns:
            return hist[0][1]
        return None

    def _release(self) -> list[tuple[int, dict[str, Any]]]:
        out = []
        while self._stamps:
            t = self._stamps[0]
            slot = self._pending[t]
            if len(slot) < len(self._exact):
                break
            if any(not h or h[-1][0] < t for h in self._hold.values()):
                break  # a hold input may still send a value stamped at or before t
            self._stamps.pop(0)
            del self._pending[t]
            values = {k: self._hold_value(h, t) for k, h in self._hold.items()}
            if any(v is None for v in values.values()):
                self.dropped += 1  # before the first hold value: as the replay, skip it
                continue
            slot.update(values)
            out.append((t, slot))
        return out


class LoopGate:
    """Release setpoint k once the measurement for command k-1 is in, or once ``max_wait``
    later setpoints queue behind it: then with the newest measurement there is.

    Waiting keeps the live loop in the replay's order; the bound keeps a loop
    that cannot keep up from falling further and further behind its inputs.
    ``late`` counts the setpoints released without their answer.
    """

    def __init__(self, max_wait: int, max_pending: int = 5000):
        self._max_wait = max_wait
        self._queue: deque = deque(maxlen=max_pending)
        self._waiting_for: int | None = None  # stamp of the command awaiting its answer
        self._measured_at: int | None = None  # stamp of the newest measurement
        self._measurement: Any = None
        self.late = 0

    def setpoint(self, stamp_ns: int, value: Any) -> list[tuple[int, Any, Any]]:
        """Offer a setpoint; returns (stamp, setpoint, measurement) to act on now, in order."""
        self._queue.append((stamp_ns, value))
        return self._release()

    def measurement(self, stamp_ns: int, value: Any) -> list[tuple[int, Any, Any]]:
        """Offer a measurement, stamped with the command it answers."""
        if self._measured_at is None or stamp_ns > self._measured_at:
            self._measured_at, self._measurement = stamp_ns, value
        if stamp_ns == self._waiting_for:
            self._waiting_for = None
        return self._release()

    def _release(self) -> list[tuple[int, Any, Any]]:
        out = []
        while self._queue and (self._waiting_for is None
                               or len(self._queue) > self._max_wait):
            self.late += self._waiting_for is not None
            stamp, value = self._queue.popleft()
            self._waiting_for = stamp
            out.append((stamp, value, self._measurement))
        return out
