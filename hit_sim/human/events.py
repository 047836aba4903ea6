"""The human's event log: what the script did and when (for tests and analysis)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np

EventKind = Literal["pick", "place", "realign", "grip", "release", "give_up"]

__all__ = ["EventKind", "EventLog", "HumanEvent"]


@dataclass
class HumanEvent:
    t: float  # [s]
    kind: EventKind
    part: int | None = None  # 0-based
    error: np.ndarray | None = None  # place/realign: the drawn alignment error (2,) [m]


class EventLog:
    """The events in time order; iterable, indexable."""

    def __init__(self) -> None:
        self._events: list[HumanEvent] = []

    def record(self, t: float, kind: EventKind, part: int | None = None,
               error: np.ndarray | None = None) -> None:
        self._events.append(HumanEvent(t, kind, part, error))

    def of_kind(self, kind: EventKind) -> list[HumanEvent]:
        return [e for e in self._events if e.kind == kind]

    def __iter__(self) -> Iterator[HumanEvent]:
        return iter(self._events)

    def __len__(self) -> int:
        return len(self._events)

    def __getitem__(self, i: int) -> HumanEvent:
        return self._events[i]
