"""The coexistence baseline with speed and separation monitoring instead of the fixed 30 % speed (docs/ssm.md)."""

from __future__ import annotations

from hit_sim.registry import SYSTEMS
from hit_sim.systems.coexistence import CoexistenceSystem


@SYSTEMS.register("coexistence_ssm")
class CoexistenceSsmSystem(CoexistenceSystem):
    """Coexistence baseline whose automated motion runs at the speed S_p allows (:mod:`hit_sim.safety.ssm`)."""

    name = "coexistence_ssm"
    speed_monitoring = True
