"""The coexistence baseline (paper §V): low-level tracking, task queues, APF, force-controlled push."""

from __future__ import annotations

from hit_sim.control.modules import Observation, TcpCommand
from hit_sim.registry import SYSTEMS
from hit_sim.systems.base import System, SystemContext, coexistence_module


@SYSTEMS.register("coexistence")
class CoexistenceSystem(System):
    """Coexistence baseline: low-level tracking, task queues, APF, force-controlled push; no recovery."""

    name = "coexistence"
    guidance = "none"

    def __init__(self, ctx: SystemContext) -> None:
        super().__init__(ctx)
        self.coex = coexistence_module(ctx)

    def step(self, obs: Observation, dt: float) -> TcpCommand:
        assert self.coex is not None
        self.coex.update_queues(obs.t, obs.p_parts)
        return self.coex.command(obs)
