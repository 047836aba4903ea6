"""The interface every system implements, and what it is built from.

A system maps the robot's :class:`~hit_sim.control.modules.Observation` to a
TCP command every 30 Hz tick and says which module is active (``mode``: 0
coexistence, 1 cooperation). ``guidance`` tells the simulated human how it may
use the robot. A user's own system implements the same interface and is named
in a scenario by import path; :class:`hit_sim.systems.policy.SystemPolicy`
runs any of them as a policy on the environment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hit_sim.config import ControlConfig
from hit_sim.constants import COEXISTENCE_MODE, COOPERATION_MODE
from hit_sim.control.modules import (
    CoexistenceModule,
    CoexState,
    CooperationModule,
    Observation,
    TcpCommand,
)


@dataclass(frozen=True)
class SystemContext:
    """What a system is built from."""

    cfg: ControlConfig
    part_tops: np.ndarray  # (4, 3) aligned male tops [m]
    seated_tops_z: np.ndarray  # (4,) [m]
    home: np.ndarray  # (3,) TCP waiting pose [m]
    rng: np.random.Generator


class System:
    """Base interface: ``step`` per tick; ``end_push`` and ``mark_assembled`` when the environment reports them."""

    name = "base"
    guidance = "none"  # how the human may use the robot: none | recovery | always
    has_coexistence = True
    has_cooperation = False
    # Speed and separation monitoring sets the coexistence module's speed (hit_sim.safety.ssm), instead of
    # the fixed 30 % slider; a scenario's ssm.enabled turns it on for any system.
    speed_monitoring = False

    def __init__(self, ctx: SystemContext) -> None:
        self.ctx = ctx
        self.mode = COEXISTENCE_MODE
        self.coex: CoexistenceModule | None = None
        self.coop: CooperationModule | None = None

    def step(self, obs: Observation, dt: float) -> TcpCommand:
        raise NotImplementedError

    @property
    def busy(self) -> bool:
        """The robot moves on its own toward or on a part."""
        return self.coex is not None and self.mode == COEXISTENCE_MODE and self.coex.state != CoexState.IDLE

    def end_push(self, t: float, tcp_z: float, force_reached: bool = True) -> None:
        if self.coex is not None:
            self.coex.end_push(t, tcp_z, force_reached)

    def mark_assembled(self, part: int) -> None:
        if self.coex is not None:
            self.coex.mark_done(part)


def coexistence_module(ctx: SystemContext) -> CoexistenceModule:
    """The coexistence module a system composes, built from its context."""
    return CoexistenceModule(ctx.cfg, ctx.part_tops, ctx.seated_tops_z, ctx.home, ctx.rng)


__all__ = ["COEXISTENCE_MODE", "COOPERATION_MODE", "System", "SystemContext", "coexistence_module"]
