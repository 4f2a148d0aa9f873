"""Two recordings of the graph's outputs, sample by sample: the live graph against the replay."""

from __future__ import annotations

import dataclasses

import numpy as np

from . import topics as T
from .bagio import read_topics


@dataclasses.dataclass(frozen=True)
class TopicDiff:
    topic: str
    samples: int       # in the recording under test
    matched: int       # of those, stamped as a sample of the reference
    missing: int       # reference samples the recording lacks
    fields: dict         # signal -> its max |diff| at matched samples (NaN = NaN)

    @property
    def max_abs_diff(self) -> float:
        """Over every signal of the topic."""
        return max(self.fields.values(), default=0.0)

    def over(self, tolerance: float, tolerances: dict | None = None) -> list[str]:
        """The signals whose difference exceeds their tolerance: ``tolerances`` maps
        ``(topic, signal)`` to one, ``tolerance`` is for the rest."""
        tolerances = tolerances or {}
        return [sig for sig, d in self.fields.items()
                if not d <= tolerances.get((self.topic, sig), tolerance)]


def compare(recording, reference, topics=T.OUTPUT_TOPICS) -> list[TopicDiff]:
    """Per-topic differences of ``recording`` from ``reference`` (both bag folders)."""
    a = read_topics(recording, topics)
    b = read_topics(reference, topics)
    out = []
    for t in topics:
        ta, tb = a[t.name]['stamp_ns'], b[t.name]['stamp_ns']
        common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
        fields = {}
        for sig in t.fields:
            x, y = a[t.name][sig][ia], b[t.name][sig][ib]
            both_nan = np.isnan(x) & np.isnan(y)
            d = np.where(both_nan, 0.0, np.abs(x - y))
            fields[sig] = float(np.max(np.where(np.isnan(d), np.inf, d))) if d.size else 0.0
        out.append(TopicDiff(t.name, ta.size, common.size, tb.size - common.size, fields))
    return out


def format_table(diffs: list[TopicDiff]) -> str:
    rows = [f'{"topic":30} {"samples":>8} {"matched":>8} {"missing":>8} {"max |diff|":>11}']
    rows += [f'{d.topic:30} {d.samples:8d} {d.matched:8d} {d.missing:8d} {d.max_abs_diff:11.3g}'
             for d in diffs]
    return '\n'.join(rows)
