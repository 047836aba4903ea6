"""The ``trace.npz`` contract: one row per 30 Hz tick, recorded by :class:`TraceRecorder`.

Its arrays: docs/outputs.md, "trace.npz", and docs/ssm.md, "Metrics and trace".
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np

from hit_sim.intention.two_level import HIGH_LABELS, LOW_LABELS

INT_COLUMNS = ("gt_low", "gt_high", "mode")


class TraceRecorder:
    """Collects rows; :meth:`arrays` stacks them. Callers pass arrays they will not change later."""

    def __init__(self) -> None:
        self._rows: dict[str, list[Any]] = defaultdict(list)

    def record(self, **columns: Any) -> None:
        """Append one value to each named column."""
        rows = self._rows
        for name, value in columns.items():
            rows[name].append(value)

    def __len__(self) -> int:
        return len(self._rows["t"])

    def arrays(self) -> dict[str, np.ndarray]:
        """The trace: each column stacked, the integer columns as int64, plus the label names."""
        trace: dict[str, np.ndarray] = {k: np.asarray(v) for k, v in self._rows.items()}
        for k in INT_COLUMNS:
            if k in trace:
                trace[k] = trace[k].astype(np.int64)
        trace["low_labels"] = np.array(LOW_LABELS)
        trace["high_labels"] = np.array(HIGH_LABELS)
        return trace


__all__ = ["TraceRecorder"]
