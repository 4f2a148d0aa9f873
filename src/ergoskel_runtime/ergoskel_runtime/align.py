"""Putting decoded topics on one clock: stamp order, and zero-order hold onto other stamps."""

from __future__ import annotations

import numpy as np


def in_stamp_order(cols: dict) -> dict:
    """A topic's columns sorted by ``stamp_ns``, repeated stamps dropped (the first kept)."""
    order = np.argsort(cols['stamp_ns'], kind='stable')
    t = cols['stamp_ns'][order]
    first = np.ones(t.size, dtype=bool)
    first[1:] = t[1:] != t[:-1]
    return {k: v[order[first]] for k, v in cols.items()}


def held_index(stamps_ns: np.ndarray, at_ns: np.ndarray) -> np.ndarray:
    """Per stamp of ``at_ns``, the index of the latest of ``stamps_ns`` (sorted) at or
    before it; -1 where there is none."""
    return np.searchsorted(stamps_ns, at_ns, side='right') - 1


def held(stamps_ns: np.ndarray, values: np.ndarray, at_ns: np.ndarray) -> np.ndarray:
    """``values`` at ``at_ns`` by zero-order hold; before the first stamp, the first value."""
    return values[np.maximum(held_index(stamps_ns, at_ns), 0)]
