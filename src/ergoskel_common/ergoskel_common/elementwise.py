"""Elementwise operations on a float or on numpy arrays, so that a stage's formula is
written once for the node's one sample and for the replay's whole trial.

A node computes from the plain floats of one message; numpy on a float makes a
0-d array for every operation and costs 1-5 us each, where ``math`` and Python's
own operators cost tens of nanoseconds. Each helper here takes a float (numpy's
float64 scalars included) the ``math`` way and anything else the numpy way, with
numpy's semantics: NaN propagates through :func:`maximum` and :func:`clip` as
through ``np.maximum`` and ``np.clip``, comparisons with NaN are false. Selecting
and comparing compute nothing, so both ways give the same bits; ``+ - * /`` on
float64 are IEEE-rounded alike; :func:`sin` is libm's on a float and numpy's on
an array, which agree on the machines tested (the stages' tests hold them to
1e-15 relative).

A stage's four insole sensors are handled as *columns* (:func:`columns`): a
sequence of one value per sensor, each a float (one sample) or an array (a
trial), so a sum over the sensors is the same left-to-right sum both ways.
"""

from __future__ import annotations

import math

import numpy as np


def values(x):
    """``x`` as a float if it is one, else as a float64 array."""
    return x if isinstance(x, float) else np.asarray(x, dtype=float)


def is_sample(x) -> bool:
    """Whether ``x`` is one sample's per-sensor values: a list or tuple of plain values
    (floats, bools), not an array nor a sequence of rows."""
    return isinstance(x, (list, tuple)) and not isinstance(x[0], (list, tuple, np.ndarray))


def columns(x, dtype=float) -> list:
    """Per-sensor values: one sample's (:func:`is_sample`) as they are; else the last axis
    of ``x`` as an array of ``dtype``, split."""
    if is_sample(x):
        return list(x)
    x = np.asarray(x, dtype=dtype)
    return [x[..., i] for i in range(x.shape[-1])]


def add_all(cols: list):
    """Sum of the columns, left to right (``np.sum`` over a short last axis adds so too)."""
    total = cols[0]
    for c in cols[1:]:
        total = total + c
    return total


def where(cond, a, b):
    """``a`` where ``cond`` else ``b`` (both already computed: no division is guarded)."""
    if isinstance(cond, bool):
        return a if cond else b
    return np.where(cond, a, b)


def logical_not(cond):
    if isinstance(cond, bool):
        return not cond
    return ~np.asarray(cond, dtype=bool)


def not_finite(x):
    """True where ``x`` is NaN or infinite."""
    if isinstance(x, float):
        return not math.isfinite(x)
    return ~np.isfinite(x)


def maximum(a, b):
    """``np.maximum``: the larger, NaN if either is NaN."""
    if isinstance(a, float) and isinstance(b, float):
        return a if (a >= b or a != a) else b
    return np.maximum(a, b)


def clip(x, lo: float, hi: float):
    """``np.clip`` with float bounds: NaN stays NaN."""
    if isinstance(x, float):
        if x != x:
            return x
        x = x if x > lo else lo
        return x if x < hi else hi
    return np.clip(x, lo, hi)


def sin(x):
    """``np.sin``: NaN for an infinite angle too (where ``math.sin`` raises)."""
    if isinstance(x, float):
        return math.sin(x) if x - x == 0.0 else math.nan
    return np.sin(x)


def cos(x):
    """``np.cos``: NaN for an infinite angle too (where ``math.cos`` raises)."""
    if isinstance(x, float):
        return math.cos(x) if x - x == 0.0 else math.nan
    return np.cos(x)


def arctan2(y, x):
    """``np.arctan2``."""
    if isinstance(y, float) and isinstance(x, float):
        return math.atan2(y, x)
    return np.arctan2(y, x)


def hypot(a, b):
    """``np.hypot``."""
    if isinstance(a, float) and isinstance(b, float):
        return math.hypot(a, b)
    return np.hypot(a, b)
