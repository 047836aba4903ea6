"""The intention labels and their indices: the trackers' posteriors, the ground truth, trace ``mode``.

Low level (paper §IV-C, §IV-D): the four part regions, the preparation area and
failure recovery, in the order of ``p_low`` and ``gt_low``; high level: coexistence
(CE) and cooperation (CO), in the order of ``p_high`` and ``gt_high`` (and of the
system's ``mode``).
"""

from __future__ import annotations

LOW_LABELS: tuple[str, ...] = ("part_1", "part_2", "part_3", "part_4", "prep_area", "failure_recovery")
HIGH_LABELS: tuple[str, ...] = ("coexistence", "cooperation")
MIF_LABELS: tuple[str, ...] = LOW_LABELS[:5]  # the CE intentions the MIF tracks

PREP = LOW_LABELS.index("prep_area")  # 4
FAILURE_RECOVERY = LOW_LABELS.index("failure_recovery")  # 5
COEXISTENCE = HIGH_LABELS.index("coexistence")  # 0
COOPERATION = HIGH_LABELS.index("cooperation")  # 1

__all__ = ["COEXISTENCE", "COOPERATION", "FAILURE_RECOVERY", "HIGH_LABELS", "LOW_LABELS", "MIF_LABELS", "PREP"]
