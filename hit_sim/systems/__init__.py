"""The three systems of the ablation study (paper §V), each a small composition of the shared modules.

One module per system (``coexistence``, ``cooperation``, ``hit``), the interface in
``base`` and :class:`SystemPolicy`, which runs any system on the environment.
Importing the package registers the three, and ``coexistence_ssm`` and ``hit_ssm``
(the same with speed and separation monitoring, :mod:`hit_sim.safety.ssm`), under their names in
``hit_sim.registry.SYSTEMS``.
"""

from hit_sim.constants import COEXISTENCE_MODE, COOPERATION_MODE
from hit_sim.systems.base import System, SystemContext
from hit_sim.systems.coexistence import CoexistenceSystem
from hit_sim.systems.coexistence_ssm import CoexistenceSsmSystem
from hit_sim.systems.cooperation import CooperationSystem
from hit_sim.systems.hit import GRAB_HOLD, GRAB_SETTLE, HitSystem
from hit_sim.systems.hit_ssm import HitSsmSystem
from hit_sim.systems.policy import SystemPolicy

__all__ = ["COEXISTENCE_MODE", "COOPERATION_MODE", "GRAB_HOLD", "GRAB_SETTLE", "CoexistenceSsmSystem",
           "CoexistenceSystem", "CooperationSystem", "HitSsmSystem", "HitSystem", "System", "SystemContext", "SystemPolicy"]
