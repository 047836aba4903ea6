"""Plug-ins with the wrong interface, for the checks that run before a trial."""

from __future__ import annotations

import numpy as np

from hit_sim.control.modules import Observation, TcpCommand
from hit_sim.systems import System


def not_a_class(*args: object, **kwargs: object) -> None:
    """A function where a class is expected."""


class NoStep(System):
    """A System subclass that forgets ``step``."""


class WrongShapeTracker:
    """``update`` returns three numbers for five goals."""

    def __init__(self, goal_centers: np.ndarray, goal_half_sizes: object = 0.02, *, rng: object = None,
                 **params: object) -> None:
        self.probabilities = np.full(len(goal_centers), 1.0 / len(goal_centers))

    def reset(self) -> None:
        pass

    def update(self, position: np.ndarray) -> np.ndarray:
        return np.full(3, 1.0 / 3.0)


class NaNTracker(WrongShapeTracker):
    """``update`` returns the right shape, but NaN."""

    def update(self, position: np.ndarray) -> np.ndarray:
        return np.full(len(self.probabilities), np.nan)


class NoUpdateTracker:
    """No ``update`` at all."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        pass

    def reset(self) -> None:
        pass


class NanSystem(System):
    """Commands a NaN TCP velocity after 0.5 s: the trial must end as diverged."""

    name = "nan_system"

    def step(self, obs: Observation, dt: float) -> TcpCommand:
        if obs.t < 0.5:
            return TcpCommand(velocity=np.zeros(3))
        return TcpCommand(velocity=np.full(3, np.nan))
