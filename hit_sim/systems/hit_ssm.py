"""HIT with speed and separation monitoring instead of the fixed 30 % speed (docs/ssm.md)."""

from __future__ import annotations

from hit_sim.registry import SYSTEMS
from hit_sim.systems.hit import HitSystem


@SYSTEMS.register("hit_ssm")
class HitSsmSystem(HitSystem):
    """HIT whose coexistence module runs at the speed S_p allows (:mod:`hit_sim.safety.ssm`); guidance unchanged."""

    name = "hit_ssm"
    speed_monitoring = True
