"""The environments' reward and safety cost, per tick, from the trial's own running state.

:class:`RewardTracker` turns what one tick added to the metrics into the reward
(:class:`hit_sim.config.RewardConfig`); :class:`CostTracker` gives the tick's safety cost, the
constrained-learning signal beside it (:class:`hit_sim.config.CostConfig`, ``info["cost"]``).
Neither changes the trial: they only read it.
"""

from __future__ import annotations

from hit_sim import constants as C
from hit_sim.cell.insertion import PartState
from hit_sim.config import CostConfig, RewardConfig
from hit_sim.env.cell import CellEnv
from hit_sim.safety.monitors import separation
from hit_sim.vec import norm

# Parts the person has put on their females and the robot has not pushed home: the dense reward's goal.
_WAITING = (PartState.PLACED, PartState.INSERTING)


def waiting_distance(cell: CellEnv) -> float:
    """The TCP's distance [m] to the nearest part waiting for the robot (aligned, not latched), to
    the TCP pose with the fingertips on its top; 0 where none waits."""
    w = cell.world
    tcp = w.data.site_xpos[w.index.tcp_site]
    d = [norm(w.part_tops[i] - tcp) for i, s in enumerate(w.insertion.state) if s in _WAITING]
    return min(d) if d else 0.0


class RewardTracker:
    """The reward of each tick (see :class:`RewardConfig`).

    The sparse terms pay for pairs latched and charge the cell's time while a pair is left, the
    pairs left when the person gives up, and the person's effort and closeness. The dense variant
    adds ``reach * (d_before - d_after)``, a potential-based term (Ng, Harada and Russell 1999,
    potential -reach * d): over an episode it adds up to ``reach * (d_0 - d_T)`` whatever the policy
    did, so it speeds learning without changing which policy is best.
    """

    def __init__(self, cell: CellEnv, cfg: RewardConfig) -> None:
        self.cell = cell
        self.cfg = cfg
        self.dense = cfg.variant == "dense"
        self._last = self._totals()
        self._time = float(cell.world.data.time)
        self._distance = waiting_distance(cell) if self.dense else 0.0
        self.shaping = 0.0  # the dense term's sum so far

    def _totals(self) -> tuple[int, float, float, int]:
        acc = self.cell.metrics_acc
        return acc.n_assembled, acc.force_integral, acc.energy, acc.unintended_contacts

    def step(self) -> float:
        """The reward of the tick just played."""
        cfg, cell = self.cfg, self.cell
        now = self._totals()
        left = C.NUM_PARTS - self._last[0]  # pairs left when the tick began
        d_pairs, d_impulse, d_energy, d_contacts = (a - b for a, b in zip(now, self._last, strict=True))
        self._last = now
        w = cell.world
        t = float(w.data.time)
        dt, self._time = t - self._time, t
        r = cfg.assembled * d_pairs - cfg.human_force * d_impulse - cfg.human_energy * d_energy \
            - cfg.unintended_contact * d_contacts
        if left > 0:
            r -= cfg.time * dt
        if cell.termination == "gave_up":
            r -= cfg.failure * (C.NUM_PARTS - now[0])
        if cfg.separation > 0.0 and cfg.separation_margin > 0.0 and w.human.gt_high != C.COOPERATION_MODE:
            gap = separation(w.model, w.data, w.index, cap=cfg.separation_margin)
            r -= cfg.separation * (cfg.separation_margin - gap)
        if self.dense:
            d = waiting_distance(cell)
            shaping = cfg.reach * (self._distance - d)
            self._distance = d
            self.shaping += shaping
            r += shaping
        return float(r)


COST_TERMS = ("contact", "separation", "part_force")


class CostTracker:
    """The safety cost of each tick (see :class:`CostConfig`) and its sums over the episode."""

    def __init__(self, cell: CellEnv, cfg: CostConfig, tool_force_limit: float) -> None:
        self.cell = cell
        self.cfg = cfg
        self.tool_force_limit = tool_force_limit
        self.totals = dict.fromkeys(COST_TERMS, 0.0)

    def step(self) -> tuple[float, dict[str, float]]:
        """The tick's cost and its terms (each its weight or 0)."""
        cfg, cell = self.cfg, self.cell
        contact = cell.contact
        terms = {"contact": cfg.contact * float(contact.human_share > 1.0),
                 "separation": cfg.separation * float(cell.separation_violated),
                 "part_force": cfg.part_force * float(contact.part_force > self.tool_force_limit)}
        for k, v in terms.items():
            self.totals[k] += v
        return float(sum(terms.values())), terms

    def episode(self) -> dict[str, float]:
        """The episode's cost so far and its terms (``cost``, ``cost_contact``, ...)."""
        return {"cost": float(sum(self.totals.values())), **{f"cost_{k}": v for k, v in self.totals.items()}}


__all__ = ["COST_TERMS", "CostTracker", "RewardTracker", "waiting_distance"]
