"""The environments' reward: per-tick terms from the trial's own running metrics (RewardConfig)."""

from __future__ import annotations

from hit_sim import constants as C
from hit_sim.config import RewardConfig
from hit_sim.env.cell import CellEnv
from hit_sim.safety.monitors import separation


class RewardTracker:
    """Turns what one tick added to the metrics into the reward (see :class:`RewardConfig`)."""

    def __init__(self, cell: CellEnv, cfg: RewardConfig) -> None:
        self.cell = cell
        self.cfg = cfg
        self._last = self._totals()

    def _totals(self) -> tuple[int, float, float, int]:
        acc = self.cell.metrics_acc
        return acc.n_assembled, acc.force_integral, acc.energy, acc.unintended_contacts

    def step(self) -> float:
        """The reward of the tick just played."""
        cfg = self.cfg
        now = self._totals()
        d_pairs, d_impulse, d_energy, d_contacts = (a - b for a, b in zip(now, self._last, strict=True))
        self._last = now
        r = cfg.assembled * d_pairs - cfg.human_force * d_impulse - cfg.human_energy * d_energy \
            - cfg.unintended_contact * d_contacts
        w = self.cell.world
        if cfg.separation > 0.0 and cfg.separation_margin > 0.0 and w.human.gt_high != C.COOPERATION_MODE:
            gap = separation(w.model, w.data, w.index, cap=cfg.separation_margin)
            r -= cfg.separation * (cfg.separation_margin - gap)
        return float(r)


__all__ = ["RewardTracker"]
